"""``fcbv zoo add``: put a trained FCBV-Net into the zoo, reproducibly, in one command.

From a Lightning checkpoint, the config that trained it and the ``results.json`` of
``fcbv evaluate`` that measured it, :func:`add_model` writes into
``<manifest folder>/NAME/VERSION/``:

- ``scores.onnx``, ``pair_value.onnx``, ``policy.json``: the ONNX export (:mod:`fcbv.policy.export`)
  that ``fcbv demo``, ``fcbv infer`` and ``fcbv.zoo.load(NAME, backend="onnx")`` run on;
- ``NAME.ckpt``: the checkpoint's weights and hyper-parameters (optimizer, scheduler and loop
  states are left out: they only resume training). It holds F_feat's weights and config too, so
  it loads without the F_feat export;
- ``config.yaml``: a copy of the training config;
- optionally the F_feat export itself (``--features``), for users who want the frozen features.

then adds the manifest entry (name, version, files with sha256 and size, config, metrics of the
evaluated method, the evaluation's settings) beside the name's earlier versions, which stay as
they are (re-adding an existing version replaces that version only). Files go into a staging
folder that is renamed once complete, and the manifest is rewritten atomically last, so the
manifest never names a missing or half-written file.
"""

from __future__ import annotations

import json
import re
import shutil
import tempfile
from pathlib import Path

from fcbv.io import atomic_write_bytes
from fcbv.zoo import ZooError, file_entry, manifest_path, read_manifest

#: Zoo names are folder and cache names: lower-case letters, digits, dots, dashes, underscores.
NAME_PATTERN = re.compile(r"[a-z0-9][a-z0-9._-]*")
#: Checkpoint keys a shipped checkpoint keeps (what FCBVNet.load_checkpoint and Lightning's
#: load_from_checkpoint read).
KEPT_CHECKPOINT_KEYS = ("state_dict", "hyper_parameters", "hparams_name", "pytorch-lightning_version", "epoch", "global_step")
#: Metrics copied per evaluated condition from fcbv evaluate's summary.
CONDITION_METRICS = ("steps80", "steps80_ci95", "never_reached_80", "final_cov_h5", "final_cov_h5_ci95", "trials")
#: Shipped files are readable by everyone (temporary files and folders are created private).
SHIPPED_FILE_MODE, SHIPPED_FOLDER_MODE = 0o644, 0o755
#: Decimals kept of each metric (our choice: the 95 % intervals are in the second decimal).
METRIC_DECIMALS = 4

#: The license of fcbv's code and of the models it ships (pyproject.toml, LICENSE).
LICENSE = "Apache-2.0"


def evaluated_method(results_path: str | Path, checkpoint: str | Path, method: str | None = None) -> tuple[str, dict, dict]:
    """``(method name, its per-condition results, the evaluation config)`` from ``fcbv evaluate``'s
    ``results.json``: the named method, else the one method that ran ``checkpoint`` (matched by
    file name)."""
    results_path = Path(results_path)
    try:
        results = json.loads(results_path.read_text())
        methods, config = results["methods"], results["config"]
    except FileNotFoundError:
        raise ZooError(f"{results_path}: no such results file (fcbv evaluate writes results.json)") from None
    except (json.JSONDecodeError, KeyError, TypeError) as error:
        raise ZooError(f"{results_path}: not a results.json of fcbv evaluate ({error})") from None
    if method is None:
        ran = [m["name"] for m in config.get("methods", []) if m.get("checkpoint") and Path(m["checkpoint"]).name == Path(checkpoint).name]
        if len(ran) != 1:
            raise ZooError(f"{results_path}: {len(ran)} methods ran {Path(checkpoint).name}; pick one with --method "
                           f"(methods: {', '.join(methods)})")
        method = ran[0]
    if method not in methods:
        raise ZooError(f"{results_path}: no method {method!r}; methods: {', '.join(methods)}")
    return method, methods[method], config


def entry_metrics(per_condition: dict) -> dict:
    """Flat metrics of a method: ``CONDITION_METRIC`` per evaluated condition, and ``drop80``."""
    out = {}
    for condition, summary in per_condition.items():
        if condition == "drop80":
            out["drop80"] = round(float(summary), METRIC_DECIMALS)
            continue
        for key in CONDITION_METRICS:
            if key in summary:
                value = summary[key]
                out[f"{condition}_{key}"] = int(value) if key in ("never_reached_80", "trials") else round(float(value), METRIC_DECIMALS)
    return out


def selection_changes(selection: dict) -> dict:
    """The fields of an evaluated method's ``selection`` that differ from ``PolicyConfig()``'s,
    less its seed and N (the evaluation's and the graphs' own): what a shipped model must
    select with to behave as it was measured."""
    from dataclasses import asdict

    from fcbv.policy.select import PolicyConfig

    defaults = asdict(PolicyConfig())
    plain = lambda v: list(v) if isinstance(v, (list, tuple)) else v  # noqa: E731  (YAML and JSON give lists)
    return {k: v for k, v in selection.items() if k not in ("seed", "num_points") and plain(v) != plain(defaults.get(k))}


def source_commit() -> str:
    """The git commit fcbv runs from (``+dirty`` when tracked files differ from it), or
    ``"unknown"`` outside a git checkout."""
    import subprocess

    from fcbv.config import REPO_ROOT

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(REPO_ROOT), *args], capture_output=True, text=True, check=True, timeout=30).stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        return commit + ("+dirty" if git("status", "--porcelain", "--untracked-files=no") else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _training_data(config: Path) -> list[str]:
    """The data roots a training config reads (``data.init_args.roots``), if it names them."""
    import yaml

    try:
        loaded = yaml.safe_load(config.read_text()) or {}
    except (OSError, yaml.YAMLError):
        return []
    data = loaded.get("data") or {}
    roots = (data.get("init_args") or data).get("roots") if isinstance(data, dict) else None
    return [str(r) for r in roots] if isinstance(roots, list) else []


def model_card(entry: dict, data_roots: list[str], license_: str) -> str:
    """``MODEL_CARD.md`` of a zoo entry: what it is, its data, config, commit and license, how
    it selects, and its metrics with 95 % intervals from the evaluation that measured them."""
    lines = [f"# {entry['name']} (version {entry['version']})", "", entry.get("description") or "FCBV-Net policy.", "",
             "| | |", "|---|---|",
             f"| license | {license_} |",
             f"| commit | `{entry['commit']}` |",
             f"| training config | `{entry['config']}` (shipped as `config.yaml`) |",
             f"| training data | {', '.join(f'`{r}`' for r in data_roots) or 'see the config'} |",
             f"| ONNX graphs | N = {entry['num_points']} points |",
             f"| selection | {', '.join(f'`{k}: {v}`' for k, v in entry.get('selection', {}).items()) or 'PolicyConfig defaults'} |", ""]
    evaluation = entry.get("evaluation") or {}
    if evaluation:
        lines += [f"Measured by `fcbv evaluate` (`{evaluation['results']}`, method \"{evaluation['method']}\"): "
                  f"{evaluation['trials']} trials per condition, at most {evaluation['max_actions']} actions, seed {evaluation['seed']}, "
                  f"{evaluation['observation_points']} observed points, garment edge {evaluation['edge_length']} m.", "",
                  "| condition | FinalCovH5 ↑ | Steps80 ↓ | never reached 80 % |", "|---|---:|---:|---:|"]
        metrics = entry.get("metrics", {})
        for condition in evaluation.get("conditions") or []:
            m = {k[len(condition) + 1:]: v for k, v in metrics.items() if k.startswith(condition + "_")}
            if m:
                lines.append(f"| {condition} | {m['final_cov_h5']:.3f} ± {m['final_cov_h5_ci95']:.3f} | "
                             f"{m['steps80']:.2f} ± {m['steps80_ci95']:.2f} | {m['never_reached_80']} of {m['trials']} |")
        lines += ["", "± is the 95 % confidence half-width (Student t) over the trials."]
    else:
        lines.append("No evaluation was given when it was added (`fcbv zoo add --metrics`).")
    return "\n".join(lines) + "\n"


def slim_checkpoint(source: str | Path, target: Path) -> Path:
    """The checkpoint's :data:`KEPT_CHECKPOINT_KEYS` into ``target`` (read and written with
    ``weights_only`` data only), atomically."""
    import torch

    checkpoint = torch.load(source, map_location="cpu", weights_only=True)
    missing = [k for k in ("state_dict", "hyper_parameters") if k not in checkpoint]
    if missing:
        raise ZooError(f"{source}: not a Lightning checkpoint (no {', '.join(missing)})")
    kept = {k: checkpoint[k] for k in KEPT_CHECKPOINT_KEYS if k in checkpoint}
    atomic_write_bytes(target, lambda f: torch.save(kept, f))
    return target


def add_model(checkpoint: str | Path, name: str, config: str | Path, metrics: str | Path | None = None, *,
              method: str | None = None, num_points: int | None = None, version: str | None = None,
              description: str = "", features: str | Path | None = None, manifest: str | Path | None = None,
              default: bool | None = None) -> dict:
    """Export, copy and register a model; returns the manifest entry written.

    Args:
        checkpoint: The FCBV-Net Lightning checkpoint.
        name: The zoo name (:data:`NAME_PATTERN`).
        config: The config that trained it (copied as ``config.yaml``; its path is recorded).
        metrics: ``results.json`` of ``fcbv evaluate`` with a method that ran this checkpoint.
        method: That method's name, when the checkpoint's file name does not identify it.
        num_points: N of the ONNX graphs; default: the evaluated method's ``selection.num_points``.
        version: Default: one more than the name's newest numbered version (``1`` for a new
            name); earlier versions are kept.
        description: One line for ``fcbv zoo list``.
        features: An F_feat export (``fcbv features export``) to ship beside it.
        manifest: Default: :func:`fcbv.zoo.manifest_path`.
        default: Make it the zoo's default model (``fcbv demo`` runs it); default: only if the
            manifest names none yet.
    """
    from dataclasses import asdict

    from fcbv.policy.export import export_onnx
    from fcbv.sim.camera import CameraConfig

    if not NAME_PATTERN.fullmatch(name):
        raise ZooError(f"zoo name {name!r}: use lower-case letters, digits, '.', '-', '_' (e.g. fcbv-cpu)")
    checkpoint, config = Path(checkpoint), Path(config)
    for label, path in (("checkpoint", checkpoint), ("config", config), ("features", features)):
        if path is not None and not Path(path).is_file():
            raise ZooError(f"{label} {path}: no such file")
    manifest = Path(manifest) if manifest is not None else manifest_path()
    data = _read_raw(manifest)
    entries = data.setdefault("models", [])
    if version is None:
        version = next_version([str(e.get("version")) for e in entries if e.get("name") == name])
    version = str(version)
    if not NAME_PATTERN.fullmatch(version):
        raise ZooError(f"version {version!r}: use lower-case letters, digits, '.', '-', '_'")
    previous = next((e for e in entries if e.get("name") == name and str(e.get("version")) == version), None)
    evaluation, entry_metrics_, selection = {}, {}, {}
    if metrics is not None:
        method_name, per_condition, eval_config = evaluated_method(metrics, checkpoint, method)
        entry_metrics_ = entry_metrics(per_condition)
        selection = next((m.get("selection") or {} for m in eval_config.get("methods", []) if m.get("name") == method_name), {})
        sim = eval_config.get("sim", {})
        evaluation = {"results": str(metrics), "method": method_name, "conditions": eval_config.get("conditions"),
                      "trials": eval_config.get("trials"), "max_actions": eval_config.get("max_actions"), "seed": eval_config.get("seed"),
                      "observation_points": sim.get("camera", {}).get("num_points"), "edge_length": sim.get("garments", {}).get("edge_length")}
        num_points = num_points or selection.get("num_points")
    if not num_points:
        raise ZooError("num_points: give --num_points (N of the ONNX graphs), or --metrics from a run whose method set selection.num_points")

    shipped_selection = selection_changes(selection)
    commit = source_commit()
    folder = manifest.parent / name
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / str(version)
    if target.exists() and previous is None:
        raise ZooError(f"{target} exists but the manifest does not name it; remove it or pick another --model_version")
    staging = Path(tempfile.mkdtemp(prefix=f".{version}.", suffix=".staging", dir=folder))
    try:
        export_onnx(checkpoint, staging, int(num_points), camera=asdict(CameraConfig()), selection=shipped_selection)
        slim_checkpoint(checkpoint, staging / f"{name}.ckpt")
        shutil.copyfile(config, staging / "config.yaml")
        if features is not None:
            shutil.copyfile(features, staging / Path(features).name)
        card_entry = {"name": name, "version": str(version), "description": description, "config": str(config),
                      "num_points": int(num_points), "commit": commit, "metrics": entry_metrics_, "evaluation": evaluation,
                      "selection": shipped_selection}
        (staging / "MODEL_CARD.md").write_text(model_card(card_entry, _training_data(config), LICENSE))
        for path in staging.iterdir():
            path.chmod(SHIPPED_FILE_MODE)
        staging.chmod(SHIPPED_FOLDER_MODE)
        files = [file_entry(p, url=f"{name}/{version}/{p.name}") for p in sorted(staging.iterdir())]
        entry = {"name": name, "version": str(version), "kind": "fcbv", "description": description, "config": str(config),
                 "license": LICENSE, "commit": commit, "num_points": int(num_points), "selection": shipped_selection,
                 "metrics": entry_metrics_, "evaluation": evaluation,
                 "source_checkpoint": checkpoint.name, "files": files}
        replaced = None
        if target.exists():  # the same version re-shipped: keep the old folder until the manifest is written
            replaced = target.with_name(f".{version}.replaced")
            shutil.rmtree(replaced, ignore_errors=True)
            target.rename(replaced)
        staging.rename(target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        if previous is None and not any(folder.iterdir()):
            folder.rmdir()
        raise
    data["models"] = [entry if e is previous else e for e in entries] if previous is not None else [*entries, entry]
    if default or (default is None and not data.get("default")):
        data["default"] = name
    try:
        atomic_write_bytes(manifest, lambda f: f.write((json.dumps(data, indent=1) + "\n").encode()))
        manifest.chmod(SHIPPED_FILE_MODE)
    except BaseException:
        shutil.rmtree(target, ignore_errors=True)
        if replaced is not None:
            replaced.rename(target)
        elif not any(folder.iterdir()):
            folder.rmdir()  # a new name leaves no empty folder behind
        raise
    if replaced is not None:
        shutil.rmtree(replaced, ignore_errors=True)
    return entry


def next_version(versions: list[str]) -> str:
    """One more than the newest numbered version (``"1"`` when none is a number)."""
    numbers = [int(v) for v in versions if v.isdigit()]
    return str(max(numbers) + 1) if numbers else "1"


def _read_raw(manifest: Path) -> dict:
    """The manifest's JSON, after :func:`fcbv.zoo.read_manifest` has checked every entry (names
    and versions that are folder names, no version listed twice); ``{"models": []}`` if none."""
    if not manifest.exists():
        return {"models": []}
    read_manifest(manifest, base_url=manifest.resolve().parent.as_uri() + "/")
    return json.loads(manifest.read_text())
