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

``fcbv zoo add-features`` (:func:`add_features`) ships an F_feat pre-training stretch the same
way, as a ``features`` entry: the Lightning checkpoint whole (``NAME.ckpt``, which
``fcbv fit --ckpt_path zoo:NAME`` resumes from), its F_feat export (``NAME.pt``), the config and
a card with the metrics the run logged.
"""

from __future__ import annotations

import json
import re
import shutil
import tempfile
from pathlib import Path

from fcbv.io import atomic_write_bytes, one_line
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


def _provenance_rows(entry: dict, data_roots: list[str], license_: str) -> list[str]:
    """The rows both kinds of ``MODEL_CARD.md`` share: license, commit, training config and data."""
    return [f"| license | {license_} |",
            f"| commit | `{entry['commit']}` |",
            f"| training config | `{entry['config']}` (shipped as `config.yaml`) |",
            f"| training data | {', '.join(f'`{r}`' for r in data_roots) or 'see the config'} |"]


def model_card(entry: dict, data_roots: list[str], license_: str) -> str:
    """``MODEL_CARD.md`` of a zoo entry: what it is, its data, config, commit and license, how
    it selects, and its metrics with 95 % intervals from the evaluation that measured them."""
    lines = [f"# {entry['name']} (version {entry['version']})", "", entry.get("description") or "FCBV-Net policy.", "",
             "| | |", "|---|---|",
             *_provenance_rows(entry, data_roots, license_),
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
    version, previous = _new_version(data, name, version, "fcbv")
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

    def write(staging: Path) -> None:
        export_onnx(checkpoint, staging, int(num_points), camera=asdict(CameraConfig()), selection=shipped_selection)
        slim_checkpoint(checkpoint, staging / f"{name}.ckpt")
        shutil.copyfile(config, staging / "config.yaml")
        if features is not None:
            shutil.copyfile(features, staging / Path(features).name)
        card_entry = {"name": name, "version": str(version), "description": description, "config": str(config),
                      "num_points": int(num_points), "commit": commit, "metrics": entry_metrics_, "evaluation": evaluation,
                      "selection": shipped_selection}
        (staging / "MODEL_CARD.md").write_text(model_card(card_entry, _training_data(config), LICENSE))

    def entry_of(files: list[dict]) -> dict:
        return {"name": name, "version": str(version), "kind": "fcbv", "description": description, "config": str(config),
                "license": LICENSE, "commit": commit, "num_points": int(num_points), "selection": shipped_selection,
                "metrics": entry_metrics_, "evaluation": evaluation,
                "source_checkpoint": checkpoint.name, "files": files}

    return _install(manifest, data, previous, name, version, write, entry_of, default)


def _install(manifest: Path, data: dict, previous: dict | None, name: str, version: str, write, entry_of, default: bool | None) -> dict:
    """Write a version's files and its manifest entry, all or nothing: ``write(staging)`` fills
    a private staging folder beside ``NAME/VERSION/``, which is renamed into place once complete,
    ``entry_of(files)`` makes the entry from the files' manifest items, and the manifest
    (``data``, with ``previous``, the entry of the same name and version, replaced) is rewritten
    atomically last. A failure at any step leaves the files and the manifest as they were.
    ``default``: make ``name`` the zoo's default model (``None``: only if there is none yet;
    ``False``: never)."""
    entries = data.setdefault("models", [])
    folder = manifest.parent / name
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / str(version)
    if target.exists() and previous is None:
        raise ZooError(f"{target} exists but the manifest does not name it; remove it or pick another --model_version")
    staging = Path(tempfile.mkdtemp(prefix=f".{version}.", suffix=".staging", dir=folder))
    try:
        write(staging)
        for path in staging.iterdir():
            path.chmod(SHIPPED_FILE_MODE)
        staging.chmod(SHIPPED_FOLDER_MODE)
        files = [file_entry(p, url=f"{name}/{version}/{p.name}") for p in sorted(staging.iterdir())]
        entry = entry_of(files)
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


def _new_version(data: dict, name: str, version: str | None, kind: str) -> tuple[str, dict | None]:
    """The version to write (default: :func:`next_version` of the name's versions) and the
    entry it replaces (``None``: a new version), after checking that the name holds entries of
    this ``kind`` only."""
    entries = data.setdefault("models", [])
    same = [e for e in entries if e.get("name") == name]
    other = sorted({e.get("kind", "fcbv") for e in same} - {kind})
    if other:
        raise ZooError(f"{name!r} names {other[0]!r} entries in the zoo, not {kind!r} ones; pick another --name")
    if version is None:
        version = next_version([str(e.get("version")) for e in same])
    version = str(version)
    if not NAME_PATTERN.fullmatch(version):
        raise ZooError(f"version {version!r}: use lower-case letters, digits, '.', '-', '_'")
    return version, next((e for e in same if str(e.get("version")) == version), None)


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


# ------------------------------------------------------------------ F_feat training checkpoints
#: The LightningModule whose training checkpoints ``fcbv zoo add-features`` ships.
PRETRAINER_CLASS = "fcbv.models.features.FeaturePretrainer"
#: What a Lightning checkpoint holds to resume training where it stopped (all of it is shipped).
TRAINING_STATE_KEYS = ("state_dict", "hyper_parameters", "optimizer_states", "lr_schedulers", "loops", "epoch", "global_step")
#: The logged scalars a features entry keeps as its metrics (``/`` becomes ``_``), in card order.
FEATURE_METRICS = ("val/loss", "val/lcd", "val/lco", "val/acc_same", "val/acc_cross", "val/stand_ins", "train/loss")


class NotImproved(ZooError):
    """``add_features(if_improved=True)`` shipped nothing: the stretch's validation loss is not
    below the newest version's."""


def training_checkpoint_state(path: str | Path) -> dict:
    """An F_feat pre-trainer's training checkpoint, read with ``weights_only``, after checking
    that it is one (:data:`PRETRAINER_CLASS`) and holds every :data:`TRAINING_STATE_KEYS`."""
    import torch

    path = Path(path)
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise ZooError(f"checkpoint {path}: no such file") from None
    except Exception as error:  # pickle/zip errors differ by torch version
        raise ZooError(f"{path}: not a readable Lightning checkpoint ({error})") from None
    if not isinstance(checkpoint, dict) or not {"state_dict", "hyper_parameters"} <= set(checkpoint):
        raise ZooError(f"{path}: not a Lightning checkpoint (no state_dict and hyper_parameters)")
    hparams = checkpoint["hyper_parameters"]
    module = hparams.get("_class_path") or (PRETRAINER_CLASS if "anchors" in hparams and "network" in hparams else None)
    if module != PRETRAINER_CLASS:
        raise ZooError(f"{path}: a checkpoint of {module or 'another LightningModule'}, not of the F_feat pre-trainer "
                       f"({PRETRAINER_CLASS}); FCBV-Net checkpoints go into the zoo with fcbv zoo add")
    missing = [k for k in TRAINING_STATE_KEYS if k not in checkpoint]
    if missing:
        raise ZooError(f"{path}: no training state to resume from (missing {', '.join(missing)}); ship the checkpoint "
                       f"fcbv fit wrote (last.ckpt), not a slimmed or exported one")
    return checkpoint


def training_metrics(checkpoint: dict) -> dict:
    """A features entry's metrics: :data:`FEATURE_METRICS` as the run logged them when the
    checkpoint was written (kept in it by the pre-trainer; for an older checkpoint, the scores
    its ``ModelCheckpoint`` callbacks monitored), with its ``epoch`` and ``global_step``."""
    from fcbv.models.features import LOGGED_METRICS_KEY

    logged = dict(checkpoint.get(LOGGED_METRICS_KEY) or {})
    if not logged:
        for state in (checkpoint.get("callbacks") or {}).values():
            if isinstance(state, dict) and state.get("monitor") and state.get("current_score") is not None:
                logged[state["monitor"]] = float(state["current_score"])
    out = {k.replace("/", "_"): round(float(logged[k]), METRIC_DECIMALS) for k in FEATURE_METRICS if k in logged}
    return out | {"epoch": int(checkpoint["epoch"]), "global_step": int(checkpoint["global_step"])}


def shipped_config(config: Path) -> tuple[bytes, str | None]:
    """The bytes of ``config.yaml`` for a features entry, and the checkpoint its run resumed
    from: a config that Lightning saved for a resumed run names it (``ckpt_path``), which the
    shipped copy clears (a stretch is resumed with ``--ckpt_path zoo:NAME``, not by its config);
    any other config is copied as it is."""
    import yaml

    raw = config.read_bytes()
    try:
        loaded = yaml.safe_load(raw)
    except yaml.YAMLError as error:
        raise ZooError(f"config {config}: not valid YAML ({one_line(error)})") from None
    if not isinstance(loaded, dict) or not loaded.get("ckpt_path"):
        return raw, None
    resumed_from = str(loaded["ckpt_path"])
    loaded["ckpt_path"] = None
    return yaml.safe_dump(loaded, sort_keys=False).encode(), resumed_from


def features_card(entry: dict, data_roots: list[str], sizes: dict[str, int], license_: str) -> str:
    """``MODEL_CARD.md`` of a features entry: what it is, which file is which (the frozen export
    and the training checkpoint, with their sizes), where training stands, the metrics the run
    logged, and the command that resumes it."""
    training, metrics = entry["training"], entry["metrics"]
    ref = f"zoo:{entry['name']}@{entry['version']}"
    resumed = f"`{training['resumed_from']}`" if training.get("resumed_from") else "a fresh start"
    lines = [f"# {entry['name']} (version {entry['version']})", "",
             entry.get("description") or "F_feat, the dense geometric features, with the pre-training checkpoint to train it on.", "",
             "| | |", "|---|---|",
             "| kind | features: F_feat and its resumable pre-training |",
             *_provenance_rows(entry, data_roots, license_),
             f"| F_feat | D = {training['feature_dim']}, {training['parameters']:,} parameters |",
             f"| training | epoch {training['epoch']} (counted from 0), global step {training['global_step']} |",
             f"| resumed from | {resumed} |", "",
             "| file | what | size |", "|---|---|---:|",
             f"| `{training['export']}` | F_feat alone, loaded frozen (`fcbv.zoo.load(\"{entry['name']}\")`) | "
             f"{sizes[training['export']] / 1e6:.2f} MB |",
             f"| `{training['checkpoint']}` | the Lightning training checkpoint: weights, optimiser, scheduler, loop and callback "
             f"states | {sizes[training['checkpoint']] / 1e6:.2f} MB |", ""]
    logged = [(k, metrics[k.replace("/", "_")]) for k in FEATURE_METRICS if k.replace("/", "_") in metrics]
    if logged:
        lines += ["Logged by the run when the checkpoint was written (`val/acc_*`: share of matches within "
                  "`accuracy_distance` of the true correspondence, on the validation pairs):", "",
                  "| metric | value |", "|---|---:|"]
        lines += [f"| `{k}` | {v:.4f} |" for k, v in logged]
    else:
        lines.append("The checkpoint holds no logged metrics.")
    lines += ["", "Train on from here, on any machine (the config's `trainer.max_epochs` says where the stretch ends):", "",
              "```bash", f"fcbv fit --config config.yaml --ckpt_path {ref}", "```"]
    return "\n".join(lines) + "\n"


def add_features(checkpoint: str | Path, name: str, config: str | Path, *, version: str | None = None, description: str = "",
                 manifest: str | Path | None = None, if_improved: bool = False) -> dict:
    """Register an F_feat pre-training checkpoint as a ``features`` entry that a later run
    resumes from (``fcbv fit --ckpt_path zoo:NAME``); returns the manifest entry written.

    The entry's folder ``NAME/VERSION/`` holds ``NAME.ckpt`` (the Lightning checkpoint as
    written, byte for byte: weights, optimiser, LR-scheduler, loop and callback states),
    ``NAME.pt`` (its F_feat exported alone, what :func:`fcbv.zoo.load` loads frozen),
    ``config.yaml`` (:func:`shipped_config`) and ``MODEL_CARD.md`` (:func:`features_card`); the
    entry records the metrics (:func:`training_metrics`) and, under ``training``, which file is
    which, the epoch and global step. Written as :func:`add_model` writes, all or nothing.

    Args:
        checkpoint: A :class:`~fcbv.models.features.FeaturePretrainer` checkpoint written by
            ``fcbv fit`` (``last.ckpt``).
        name: The zoo name (:data:`NAME_PATTERN`); a name holds entries of one kind.
        config: The config that trained it.
        version: Default: one more than the name's newest numbered version.
        description: One line for ``fcbv zoo list``.
        manifest: Default: :func:`fcbv.zoo.manifest_path`.
        if_improved: Ship only if the validation loss is below the newest version's; else
            :class:`NotImproved` and nothing is written.
    """
    from fcbv.models.features import export_features, load_pretrainer
    from fcbv.zoo import version_key

    if not NAME_PATTERN.fullmatch(name):
        raise ZooError(f"zoo name {name!r}: use lower-case letters, digits, '.', '-', '_' (e.g. f-feat-tops)")
    checkpoint, config = Path(checkpoint), Path(config)
    for label, path in (("checkpoint", checkpoint), ("config", config)):
        if not path.is_file():
            raise ZooError(f"{label} {path}: no such file")
    manifest = Path(manifest) if manifest is not None else manifest_path()
    data = _read_raw(manifest)
    state = training_checkpoint_state(checkpoint)
    metrics = training_metrics(state)
    if if_improved:
        same = sorted((e for e in data.get("models", []) if e.get("name") == name), key=lambda e: version_key(str(e.get("version"))))
        if same:
            newest = same[-1]
            before, now = (newest.get("metrics") or {}).get("val_loss"), metrics.get("val_loss")
            if before is None or now is None:
                raise ZooError(f"--if_improved: no val/loss to compare ({name} v{newest.get('version')}: {before}, {checkpoint}: {now})")
            if not now < before:
                raise NotImproved(f"not shipped: val/loss {now} of {checkpoint} is not below {before} of {name} v{newest.get('version')}")
    version, previous = _new_version(data, name, version, "features")
    config_bytes, resumed_from = shipped_config(config)
    try:
        model = load_pretrainer(checkpoint)
    except (ValueError, TypeError, RuntimeError) as error:
        raise ZooError(f"{checkpoint}: its F_feat does not load ({one_line(error)})") from None
    commit = source_commit()
    training = {"model_class": PRETRAINER_CLASS, "checkpoint": f"{name}.ckpt", "export": f"{name}.pt",
                "epoch": metrics["epoch"], "global_step": metrics["global_step"], "feature_dim": model.features.dim,
                "parameters": sum(p.numel() for p in model.features.parameters()), "resumed_from": resumed_from}
    entry_base = {"name": name, "version": version, "kind": "features", "description": description, "config": str(config),
                  "license": LICENSE, "commit": commit, "metrics": metrics, "training": training, "source_checkpoint": checkpoint.name}

    def write(staging: Path) -> None:
        shutil.copyfile(checkpoint, staging / training["checkpoint"])
        export_features(model, staging / training["export"])
        (staging / "config.yaml").write_bytes(config_bytes)
        sizes = {p.name: p.stat().st_size for p in staging.iterdir()}
        (staging / "MODEL_CARD.md").write_text(features_card(entry_base, _training_data(config), sizes, LICENSE))

    return _install(manifest, data, previous, name, version, write, lambda files: {**entry_base, "files": files}, default=False)
