"""``fcbv evaluate``: the paper's results table for several methods on seen and unseen garments.

Every method runs the same seeded crumpled starts per condition (seen: training garments,
unseen: the held-out ones), at most ``max_actions`` actions, stopping on Done. Written under
``out``: ``table.md``, ``results.csv``, ``results.json`` (with each condition's action log and
``diagnostics``, see :mod:`fcbv.eval.diagnostics`), ``diagnostics.md`` and ``coverage.png``
(mean +- std per action, one panel per condition, one line per method).

``fcbv evaluate`` then logs them to W&B (:func:`log_evaluation`; offline by default, nothing
with ``WANDB_MODE=disabled``, see :mod:`fcbv.wandb_run`).

A killed or extended evaluation resumes: each method's rows are kept under ``out/methods/`` as
soon as they are done, with a fingerprint of everything that decides them (the method's
settings, the content of the files it loads, the evaluation's settings, fcbv's code); a run of the same
config, or of one with methods added, evaluates only the methods without matching rows. The
outputs equal those of one uninterrupted run.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from fcbv.config import check_ranges
from fcbv.io import atomic_write_bytes, check_writable, file_fingerprint, one_line, settings_fingerprint, sha256_of
from fcbv.eval.diagnostics import DIAGNOSTICS_HEAD, diagnostics_rows, format_diagnostics, summarise_actions
from fcbv.eval.metrics import drop80, pad_trajectory, paired_comparison, summarise
from fcbv.eval.rollout import CrumpledStarts, crumpled_starts, rollout_with_log, trial_starts
from fcbv.policy.oracle import OracleConfig
from fcbv.policy.select import PolicyConfig
from fcbv.sim.env import GarmentEnv, SimConfig
from fcbv.wandb_run import artifact_name, folder_name, log_run


@dataclass
class MethodConfig:
    name: str
    policy: str  # a name of fcbv.policy.factory: fcbv | sim_sf | ugm | oracle | random | mixture
    checkpoint: str | None = None  # fcbv: the FCBV-Net checkpoint; sim_sf: the SimSF checkpoint
    selection: PolicyConfig = field(default_factory=PolicyConfig)
    features: str | None = None  # ugm: the frozen F_feat export, a file or a zoo features entry (zoo:NAME[@VERSION])
    template_garment: int = 0  # ugm: the flat template garment (a training garment)
    ensemble: list[str] = field(default_factory=list)  # fcbv: more checkpoints whose scores are averaged with checkpoint's (our choice; the paper decides with one network)
    oracle_place: str | None = None  # oracle: None (where a flap belongs) | point | mirror (confined to a place head over the cloud, see OraclePolicy)
    oracle: OracleConfig = field(default_factory=OracleConfig)  # oracle: the annotator's thresholds (defaults: those that labelled the CPU data)


@dataclass
class EvalConfig:
    methods: list[MethodConfig] = field(default_factory=lambda: [MethodConfig("Oracle", "oracle"), MethodConfig("Random", "random")])
    conditions: list[str] = field(default_factory=lambda: ["seen", "unseen"])
    trials: int = 20  # paper: 20 per condition
    max_actions: int = 8  # paper: at most 8
    threshold: float = 0.8  # paper: Steps80
    redraw_smooth_starts: bool = True  # a start that crumples to coverage >= threshold is crumpled again with another seed (counted in results.json)
    max_redraws: int = 10  # our choice: crumples tried per start before its garment is refused
    final_actions: int = 5  # paper: FinalCovH5
    seed: int = 0
    batch_size: int = 8
    workers: int = 1  # our choice: processes evaluating methods side by side (spawned; a CPU gives each a core); 1: this process
    out: str = "runs/eval"
    device: str = "cpu"
    model_device: str = "cpu"
    meshes: str | None = None  # a folder of garment meshes (.obj/.ply), evaluated as a third condition
    meshes_up_axis: str | None = None  # their hem-to-collar axis ("y" for CLOTH3D), see fcbv.sim.garments.load_garment
    meshes_scale: float | None = None  # metres per unit of their files (None: a file's header units, else detected from its size)
    sim: SimConfig = field(default_factory=SimConfig)
    # methods every other method is compared with, trial by trial on the identical starts
    # (paired differences of FinalCovH5 and Steps80); names missing from methods are skipped
    paired_with: list[str] = field(default_factory=lambda: ["Random"])

    def __post_init__(self) -> None:
        from fcbv.policy.factory import canonical_name

        self.methods = [m if isinstance(m, MethodConfig) else MethodConfig(**m) for m in self.methods]
        for m in self.methods:
            canonical_name(m.policy, f"method {m.name!r}")  # an unknown policy fails here, before any simulation
        bad = [c for c in self.conditions if c not in ("seen", "unseen")]
        if bad:
            raise ValueError(f"unknown condition(s) {bad}; expected seen and/or unseen")
        if self.meshes is not None and "meshes" not in self.conditions:
            self.conditions = [*self.conditions, "meshes"]
        if not self.methods:
            raise ValueError("no methods to evaluate")
        check_ranges(self, trials=">=1", max_actions=">=1", threshold="0..1", final_actions=">=1", batch_size=">=1", workers=">=1",
                     max_redraws=">=0")
        if self.final_actions > self.max_actions:
            raise ValueError(f"EvalConfig.final_actions ({self.final_actions}) must be <= max_actions ({self.max_actions}): "
                             f"FinalCovH{self.final_actions} needs {self.final_actions} actions")


def make_method(method: MethodConfig, config: EvalConfig):
    """The :class:`~fcbv.policy.base.Policy` of a method
    (:func:`fcbv.policy.factory.make_policy`, no random actions mixed in)."""
    from fcbv.policy.factory import make_policy

    return make_policy(method.policy, checkpoint=method.checkpoint, features=method.features, selection=method.selection,
                       oracle=method.oracle, oracle_place=method.oracle_place, seed=config.seed, device=config.model_device,
                       template_garment=method.template_garment, ensemble=method.ensemble, what=f"method {method.name!r}")


#: Mesh files a ``meshes`` folder contributes (by suffix, any case).
MESH_SUFFIXES = (".obj", ".ply", ".off", ".stl", ".glb")
#: The optional per-file loader settings of a ``meshes`` folder: ``{file name: {scale, up_axis}}``.
MESH_SETTINGS = "meshes.yaml"
#: The keys a file's entry in :data:`MESH_SETTINGS` may set (arguments of ``load_garment``).
MESH_SETTING_KEYS = ("scale", "up_axis")


def mesh_files(folder: Path) -> list[Path]:
    """The mesh files of a ``meshes`` folder (by suffix), sorted (none if it is not a folder)."""
    return sorted(f for f in folder.glob("*") if f.suffix.lower() in MESH_SUFFIXES) if folder.is_dir() else []


def _check_mesh_setting(source: Path, name: str, key: str, value) -> None:
    """Type checks of one :data:`MESH_SETTINGS` value (``load_garment`` checks the rest)."""
    from fcbv.sim.garments import GarmentError

    if value is None:
        return
    if key == "scale" and (isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0):
        raise GarmentError(f"{source}: {name}: scale must be a positive number of metres per unit, got {value!r}")
    if key == "up_axis" and not isinstance(value, (str, list)):
        raise GarmentError(f"{source}: {name}: up_axis must be an axis name (y, -z, ...) or a 3-vector, got {value!r}")


def mesh_settings(folder: Path, names: list[str]) -> dict[str, dict]:
    """The per-file settings of ``folder/meshes.yaml`` (``{}`` without one): file name ->
    ``{"scale": metres per unit, "up_axis": axis}``, each key optional, ``null`` for the
    loader's default.

    Raises:
        GarmentError: naming the YAML and the key, for invalid YAML, a name not in ``names``
            (the folder's mesh files), a key not in :data:`MESH_SETTING_KEYS` or a bad value.
    """
    import yaml

    from fcbv.sim.garments import GarmentError

    source = folder / MESH_SETTINGS
    if not source.is_file():
        return {}
    try:
        settings = yaml.safe_load(source.read_text()) or {}
    except yaml.YAMLError as error:
        raise GarmentError(f"{source}: not valid YAML ({one_line(error)})") from None
    if not isinstance(settings, dict):
        raise GarmentError(f"{source}: expected a mapping of mesh file name -> {{scale, up_axis}}, got {type(settings).__name__}")
    for name, entry in settings.items():
        if name not in names:
            raise GarmentError(f"{source}: {name!r} is not a mesh file of {folder} (its meshes: {', '.join(names)})")
        if not isinstance(entry, dict):
            raise GarmentError(f"{source}: {name}: expected a mapping with scale and/or up_axis, got {entry!r}")
        for key, value in entry.items():
            if key not in MESH_SETTING_KEYS:
                raise GarmentError(f"{source}: {name}: unknown key {key!r}; expected {' and/or '.join(MESH_SETTING_KEYS)}")
            _check_mesh_setting(source, name, key, value)
    return settings


def condition_garments(env: GarmentEnv, condition: str, config: EvalConfig) -> list:
    """Registry ids (seen, unseen) or loaded garments (meshes) of a condition. A mesh is loaded
    with the folder-wide ``meshes_scale`` / ``meshes_up_axis``, overridden key by key by its
    entry in the folder's :data:`MESH_SETTINGS`."""
    from fcbv.sim.garments import GarmentScaleError, load_garment

    if condition != "meshes":
        return list(env.registry.train_ids if condition == "seen" else env.registry.unseen_ids)
    folder = Path(config.meshes)
    files = mesh_files(folder)
    if not files:
        raise ValueError(f"--meshes {folder}: no .obj/.ply meshes there")
    per_file = mesh_settings(folder, [f.name for f in files])
    defaults = {"scale": config.meshes_scale, "up_axis": config.meshes_up_axis}
    garments = []
    for path in files:
        settings = {**defaults, **per_file.get(path.name, {})}
        try:
            garments.append(load_garment(path, env.config.garments, **settings))
        except GarmentScaleError as error:
            raise GarmentScaleError(f"{error}; in an evaluation, set scale: for {path.name} in {folder / MESH_SETTINGS} "
                                    "or --evaluate.meshes_scale for the whole folder") from None
    return garments


def evaluate(config: EvalConfig, progress: bool = True) -> dict:
    """Every method on every condition's seeded starts; writes the outputs under ``config.out``
    and returns the results. With ``config.workers > 1`` methods run side by side in spawned
    processes (one method per process at a time, each with its own environment): every method
    sees the same starts and a fresh policy either way, so the results equal one process's.
    Methods whose rows ``out/methods/`` already holds for the same fingerprint
    (:func:`method_fingerprint`) are read from there, not run again."""
    check_method_files(config.methods)
    out = prepare_output(Path(config.out))
    results: dict = {"config": asdict(config), "methods": {}}
    shared = evaluation_settings(config)  # of the code and files as the run starts
    fingerprints = {m.name: method_fingerprint(m, config, shared) for m in config.methods}
    per_method = {m.name: kept for m in config.methods if (kept := read_kept_rows(out, m, fingerprints[m.name])) is not None}
    pending = [m for m in config.methods if m.name not in per_method]
    total = len(config.methods) * len(config.conditions) * config.trials
    bar = _progress(total) if progress else None
    done = len(per_method) * len(config.conditions) * config.trials

    def advance(count: int, name: str = "") -> None:
        if bar is not None:
            bar[0].update(bar[1], completed=done + count, description=name)

    def finished(method: MethodConfig, per: dict) -> None:
        nonlocal done
        per_method[method.name] = keep_rows(out, method, fingerprints[method.name], per)
        done += len(config.conditions) * config.trials
        advance(0, method.name)

    env = GarmentEnv(config.sim, device=config.device) if pending else None
    states = condition_states(env, config) if pending else {}  # every method starts from these
    check_method_landmarks(pending, states)
    if config.workers <= 1 or len(pending) <= 1:
        for method in pending:
            finished(method, evaluate_method(env, method, config, lambda count, _name=method.name: advance(count, _name), states))
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(min(config.workers, len(pending)), mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = {pool.submit(_evaluate_method_alone, method, config, states): method for method in pending}
            for future in as_completed(futures):
                finished(futures[future], future.result())
    if bar is not None:
        bar[0].stop()
    results["methods"] = {m.name: per_method[m.name] for m in config.methods}  # the config's order
    results["paired"] = paired_results(results, config)
    write_outputs(results, config)
    return results


def interrupted_message(config: EvalConfig) -> str:
    """What an interrupted evaluation kept, and how to resume it."""
    folder = Path(config.out) / "methods"
    kept = sorted(json.loads(p.read_text()).get("method", p.stem) for p in folder.glob("*.json")) if folder.is_dir() else []
    done = ", ".join(repr(name) for name in kept if name in {m.name for m in config.methods}) or "none"
    return (f"fcbv evaluate: interrupted; methods finished and kept in {folder}: {done}; "
            f"run the same command again to evaluate the rest")


def check_method_files(methods: list[MethodConfig]) -> None:
    """A ``ValueError`` naming every method whose checkpoint or features file is missing, before
    any rollout runs (with workers, a late method would otherwise fail after the others ran)."""
    from fcbv.zoo.hub import checkpoint_reference

    missing = [f"{m.name!r}: {key} {path}" for m in methods
               for key, path in (("checkpoint", m.checkpoint), ("features", m.features), *(("ensemble", c) for c in m.ensemble))
               if path and not (key == "features" and checkpoint_reference(path)) and not Path(path).is_file()]
    if missing:
        raise ValueError("no such file for method " + "; ".join(missing))


def check_method_landmarks(methods: list[MethodConfig], states: dict[str, CrumpledStarts]) -> None:
    """Before any rollout: a :class:`~fcbv.sim.garments.GarmentError` naming the method, the mesh
    and the landmarks, when a method that reads landmarks (the oracle,
    :func:`fcbv.policy.factory.needed_landmarks`) would act on a loaded mesh that lacks them."""
    from fcbv.policy.factory import needed_landmarks
    from fcbv.sim.garments import Garment, GarmentError

    garments = {id(g): g for starts in states.values() for g, _ in starts.starts if isinstance(g, Garment)}
    for method in methods:
        needed = needed_landmarks(method.policy)
        for garment in garments.values():
            missing = garment.missing_labels(*needed)
            if missing:
                raise GarmentError(
                    f"method {method.name!r} (policy {method.policy}) needs the landmarks {', '.join(missing)}, which mesh "
                    f"{garment.name!r} lacks: the loader could not read them off its openings (docs/garments.md). "
                    "Evaluate the meshes without that method; every other policy needs no landmarks"
                )


def prepare_output(out: Path) -> Path:
    """``out`` created and checked to take files, before any rollout runs (an unwritable
    folder is an :class:`OSError` naming it now, not after the evaluation)."""
    check_writable(out, "--evaluate.out {folder}: cannot write results there ({reason})")
    (out / "methods").mkdir(exist_ok=True)
    return out


#: Evaluation settings that do not change a method's rows (everything else is fingerprinted).
UNFINGERPRINTED = ("methods", "out", "workers", "paired_with")


def code_fingerprint() -> str:
    """sha256 of the fcbv package's Python sources (relative paths and contents): rows kept by
    other code are evaluated again."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def evaluation_settings(config: EvalConfig) -> dict:
    """What decides every method's rows alike: the evaluation's settings (starts, limits,
    simulator, devices, batch size) but :data:`UNFINGERPRINTED`, the sha256 of a meshes
    folder's files, and the package's code (:func:`code_fingerprint`)."""
    settings = {"code": code_fingerprint(), "evaluation": {k: v for k, v in asdict(config).items() if k not in UNFINGERPRINTED}}
    if config.meshes is not None:
        folder = Path(config.meshes)
        decisive = [*mesh_files(folder), *[f for f in [folder / MESH_SETTINGS] if f.is_file()]]
        settings["mesh_files"] = {f.name: sha256_of(f) for f in decisive}
    return settings


def method_fingerprint(method: MethodConfig, config: EvalConfig, shared: dict | None = None) -> str:
    """sha256 of what decides a method's rows: its settings but its name, the sha256 of the
    checkpoint and features files it loads, and :func:`evaluation_settings` (``shared``: those,
    computed once for all methods of a run)."""
    settings = asdict(method)
    settings.pop("name")
    from fcbv.zoo.hub import features_fingerprint

    settings["checkpoint"] = file_fingerprint(settings["checkpoint"]) if settings.get("checkpoint") else None
    settings["features"] = features_fingerprint(settings["features"]) if settings.get("features") else None
    if settings["ensemble"]:
        settings["ensemble"] = [file_fingerprint(path) for path in settings["ensemble"]]
    else:  # one network: the settings say so as they did before ensembles existed
        del settings["ensemble"]
    settings.update(evaluation_settings(config) if shared is None else shared)
    return settings_fingerprint(settings)


def _kept_path(out: Path, method: MethodConfig) -> Path:
    slug = "".join(c if c.isalnum() or c in "-_" else "-" for c in method.name)[:60]
    return out / "methods" / f"{slug}-{hashlib.sha256(method.name.encode()).hexdigest()[:8]}.json"


def keep_rows(out: Path, method: MethodConfig, fingerprint: str, per: dict) -> dict:
    """Write a method's finished rows with their fingerprint (atomically); returns them as
    stored (JSON types), so kept and fresh rows are the same data."""
    text = json.dumps({"method": method.name, "fingerprint": fingerprint, "rows": per}, default=str)
    atomic_write_bytes(_kept_path(out, method), lambda f: f.write(text.encode()))
    return json.loads(text)["rows"]


def read_kept_rows(out: Path, method: MethodConfig, fingerprint: str) -> dict | None:
    """A method's kept rows if ``out/methods/`` has them for ``fingerprint``
    (:func:`method_fingerprint`)."""
    path = _kept_path(out, method)
    try:
        kept = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return kept["rows"] if isinstance(kept, dict) and kept.get("fingerprint") == fingerprint else None


def condition_starts(env: GarmentEnv, condition: str, config: EvalConfig) -> list[tuple]:
    """The ``(garment, crumple seed)`` of each trial of a condition: ``config.trials`` of its
    garments in a seeded order (:func:`fcbv.eval.rollout.trial_starts`)."""
    garments = condition_garments(env, condition, config)
    order = np.random.default_rng([config.seed, ("seen", "unseen", "meshes").index(condition)]).permutation(len(garments))
    return [(garments[int(k)], s) for k, s in trial_starts(order, config.trials, config.seed)]


def condition_states(env: GarmentEnv, config: EvalConfig) -> dict[str, CrumpledStarts]:
    """Each condition's crumpled starts, made once for every method
    (:func:`fcbv.eval.rollout.crumpled_starts`; starts that crumple smooth are re-drawn)."""
    return {c: crumpled_start_states(env, c, config) for c in config.conditions}


def crumpled_start_states(env: GarmentEnv, condition: str, config: EvalConfig) -> CrumpledStarts:
    below = config.threshold if config.redraw_smooth_starts else None
    return crumpled_starts(env, condition_starts(env, condition, config), config.batch_size, below, config.max_redraws)


def evaluate_method(env: GarmentEnv, method: MethodConfig, config: EvalConfig, on_trial=None,
                    states: dict[str, CrumpledStarts] | None = None) -> dict:
    """One method's summary per condition (:func:`fcbv.eval.metrics.summarise` plus its starts,
    trajectories, action log and diagnostics), and ``drop80`` when both seen and unseen ran.
    One fresh policy runs the conditions in order; ``on_trial(count)`` counts trials done.
    ``states`` (:func:`condition_states`) are the crumpled starts every method shares; without
    them the method crumples its own (identical on a CPU only)."""
    policy = make_method(method, config)
    per: dict = {}
    finished = 0
    for condition in config.conditions:
        crumpled = states[condition] if states is not None else crumpled_start_states(env, condition, config)
        starts = crumpled.starts
        progress = None if on_trial is None else (lambda count, _base=finished: on_trial(_base + count))
        trajectories, action_log = rollout_with_log(env, policy, starts, config.max_actions, config.batch_size, progress,
                                                    crumpled.positions)
        padded = np.stack([pad_trajectory(t, config.max_actions) for t in trajectories])
        summary = summarise(padded, config.threshold, config.final_actions)
        summary["starts"] = [[g if isinstance(g, (int, np.integer)) else g.name, s] for g, s in starts]
        summary["redrawn_starts"] = crumpled.redrawn
        summary["trajectories"] = trajectories
        summary["diagnostics"] = summarise_actions(action_log)
        summary["action_log"] = action_log
        per[condition] = summary
        finished += config.trials
    if "seen" in per and "unseen" in per:
        per["drop80"] = drop80(per["seen"]["steps80"], per["unseen"]["steps80"])
    return per


def _evaluate_method_alone(method: MethodConfig, config: EvalConfig, states: dict[str, CrumpledStarts]) -> dict:
    """:func:`evaluate_method` in a worker process: its own environment, one torch thread (the
    processes share the cores)."""
    import sys

    from fcbv.policy.factory import NEEDS, canonical_name

    env = GarmentEnv(config.sim, device=config.device)
    if canonical_name(method.policy) in NEEDS or "torch" in sys.modules:  # the learned policies import torch anyway
        import torch

        torch.set_num_threads(1)
    return evaluate_method(env, method, config, states=states)


def paired_results(results: dict, config: EvalConfig) -> dict:
    """``{reference: {condition: {method: paired_comparison}}}`` for each reference of
    ``config.paired_with`` that was evaluated, every other method against it (none below two
    trials, where a paired spread does not exist)."""
    out: dict = {}
    if config.trials < 2:
        return out
    for reference in config.paired_with:
        if reference not in results["methods"]:
            continue
        out[reference] = {}
        for condition in config.conditions:
            base = np.stack([pad_trajectory(t, config.max_actions) for t in results["methods"][reference][condition]["trajectories"]])
            out[reference][condition] = {}
            for name, per in results["methods"].items():
                if name == reference:
                    continue
                padded = np.stack([pad_trajectory(t, config.max_actions) for t in per[condition]["trajectories"]])
                out[reference][condition][name] = paired_comparison(padded, base, config.threshold, config.final_actions)
    return out


def format_paired(results: dict, config: EvalConfig) -> str:
    """One Markdown table per reference and condition: each method's mean paired difference
    (± 95 % half-width), paired t and trials above / equal / below, for FinalCovH5 and Steps80."""
    blocks = []
    for reference, per_condition in results.get("paired", {}).items():
        for condition, rows in per_condition.items():
            lines = [f"Paired against {reference}, {condition} garments ({config.trials} identical starts):", "",
                     "| method | ΔFinalCovH5 ↑ | t | above/equal/below | ΔSteps80 ↓ | t |", "|---|---:|---:|---:|---:|---:|"]
            for name, c in rows.items():
                f, s = c["final_cov_h5"], c["steps80"]
                lines.append(f"| {name} | {f['mean']:+.3f} ± {f['ci95']:.3f} | {f['t']:.2f} | {f['above']}/{f['equal']}/{f['below']} | "
                             f"{s['mean']:+.2f} ± {s['ci95']:.2f} | {s['t']:.2f} |")
            blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + ("\n" if blocks else "")


def _progress(total: int):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    p = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("trials"), TimeRemainingColumn())
    p.start()
    return p, p.add_task("evaluate", total=total)


def format_table(results: dict, config: EvalConfig) -> str:
    conds = config.conditions
    head = ["method"] + [f"Steps80 {c} ↓ (never)" for c in conds] + [f"FinalCovH5 {c} ↑" for c in conds]
    if {"seen", "unseen"} <= set(conds):
        head.append("Drop80 ↓")
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for name, per in results["methods"].items():
        cells = [name]
        cells += [f"{per[c]['steps80']:.2f} ± {per[c]['steps80_ci95']:.2f} ({per[c]['never_reached_80']})" for c in conds]
        cells += [f"{per[c]['final_cov_h5']:.3f} ± {per[c]['final_cov_h5_ci95']:.3f}" for c in conds]
        if "drop80" in per:
            cells.append(f"{100 * per['drop80']:+.1f} %")
        lines.append("| " + " | ".join(cells) + " |")
    first = next(iter(results["methods"].values()), {})
    redrawn = {c: first.get(c, {}).get("redrawn_starts", 0) for c in conds}
    if any(redrawn.values()):
        lines.append("")
        lines.append("Starts crumpled again because their first crumple left coverage at or above "
                     f"{config.threshold:g}: " + ", ".join(f"{c} {n}" for c, n in redrawn.items()) + ".")
    return "\n".join(lines) + "\n"


#: The files :func:`write_outputs` writes under ``out``.
RESULT_FILES = ("table.md", "diagnostics.md", "results.csv", "results.json", "coverage.png")
#: The columns of ``results.csv``: a method on a condition, its metrics and their 95 % half-widths.
RESULT_COLUMNS = ("method", "condition", "trials", "steps80", "steps80_ci95", "never_reached_80", "final_cov_h5", "final_cov_h5_ci95",
                  "drop80")
#: The columns of :func:`paired_rows`: a method against a reference on a condition, per metric the
#: mean paired difference, its 95 % half-width, the paired t and the trials above/equal/below.
PAIRED_COLUMNS = ("reference", "condition", "method", "trials",
                  *(f"{metric}_{key}" for metric in ("final_cov_h5", "steps80") for key in ("mean", "ci95", "t", "above", "equal", "below")))


def result_rows(results: dict, config: EvalConfig) -> list[list]:
    """The rows of ``results.csv`` (:data:`RESULT_COLUMNS`): one per method and condition, the
    numbers of ``table.md``'s first table; ``drop80`` ``None`` without seen and unseen."""
    return [[name, c, per[c]["trials"], per[c]["steps80"], per[c]["steps80_ci95"], per[c]["never_reached_80"], per[c]["final_cov_h5"],
             per[c]["final_cov_h5_ci95"], per.get("drop80")]
            for name, per in results["methods"].items() for c in config.conditions]


def paired_rows(results: dict) -> list[list]:
    """``results["paired"]`` flat (:data:`PAIRED_COLUMNS`): one row per reference, condition and
    method, the numbers of ``table.md``'s paired tables."""
    return [[reference, condition, name, c["final_cov_h5"]["trials"],
             *(c[metric][key] for metric in ("final_cov_h5", "steps80") for key in ("mean", "ci95", "t", "above", "equal", "below"))]
            for reference, per_condition in results.get("paired", {}).items()
            for condition, rows in per_condition.items() for name, c in rows.items()]


def write_outputs(results: dict, config: EvalConfig) -> None:
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    table = format_table(results, config)
    paired = format_paired(results, config)
    if paired:
        table += "\n" + paired
    results["table"] = table
    atomic_write_bytes(out / "table.md", lambda f: f.write(table.encode()))
    diagnostics = format_diagnostics(results, config.conditions)
    results["diagnostics_table"] = diagnostics
    atomic_write_bytes(out / "diagnostics.md", lambda f: f.write(diagnostics.encode()))
    atomic_write_bytes(out / "results.json", lambda f: f.write(json.dumps(results, indent=1, default=str).encode()))
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(RESULT_COLUMNS)
    writer.writerows(result_rows(results, config))  # a missing drop80 (None) is an empty cell
    atomic_write_bytes(out / "results.csv", lambda f: f.write(buffer.getvalue().encode()))
    atomic_write_bytes(out / "coverage.png", lambda f: f.write(coverage_figure(results, config)))


def coverage_figure(results: dict, config: EvalConfig) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(config.conditions), figsize=(5 * len(config.conditions), 3.6), sharey=True, squeeze=False)
    steps = np.arange(config.max_actions + 1)
    for ax, condition in zip(axes[0], config.conditions):
        for name, per in results["methods"].items():
            m, s = np.asarray(per[condition]["coverage_mean"]), np.asarray(per[condition]["coverage_std"])
            ax.plot(steps, m, marker="o", ms=3, label=name)
            ax.fill_between(steps, m - s, m + s, alpha=0.15)
        ax.axhline(config.threshold, color="grey", lw=0.8, ls="--")
        ax.set_title(f"{condition} garments ({config.trials} trials)")
        ax.set_xlabel("actions")
        ax.set_ylim(0, 1.05)
    axes[0][0].set_ylabel("coverage")
    axes[0][-1].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return buffer.getvalue()


def log_evaluation(results: dict, config: EvalConfig) -> bool:
    """An evaluation's results as a W&B run (:func:`fcbv.wandb_run.log_run`: offline by default,
    nothing with ``WANDB_MODE=disabled``; a W&B error is one warning line), once
    :func:`write_outputs` wrote them; returns whether it was logged. The run is named after
    ``out``'s last part, in group ``evaluate`` (job type ``evaluate``), with the evaluation's
    config as its config; its files go under ``out/wandb/`` (``WANDB_DIR`` if set). Logged: the
    tables ``results`` (:func:`result_rows`), ``paired`` (:func:`paired_rows`) and
    ``diagnostics`` (:func:`fcbv.eval.diagnostics.diagnostics_rows`), the image ``coverage``
    (``coverage.png``), :func:`summary_metrics` in the run's summary, and the files
    :data:`RESULT_FILES` as an artifact of type ``evaluation``. Neither ``results`` nor the
    files are changed."""
    out = Path(config.out)
    name = folder_name(out)

    def log(wandb, run) -> None:
        run.config.update(json.loads(json.dumps(results["config"], default=str)))  # a copy, in JSON types
        rows = result_rows(results, config)
        run.log({"results": wandb.Table(columns=list(RESULT_COLUMNS), data=rows),
                 "paired": wandb.Table(columns=list(PAIRED_COLUMNS), data=paired_rows(results)),
                 "diagnostics": wandb.Table(columns=list(DIAGNOSTICS_HEAD), data=diagnostics_rows(results, config.conditions)),
                 "coverage": wandb.Image(str(out / "coverage.png"))})
        run.summary.update(summary_metrics(rows))
        artifact = wandb.Artifact(artifact_name("evaluation", name), type="evaluation",
                                  metadata={"methods": list(results["methods"]), "conditions": list(config.conditions),
                                            "trials": config.trials, "max_actions": config.max_actions, "seed": config.seed})
        for file in RESULT_FILES:
            artifact.add_file(str(out / file))
        run.log_artifact(artifact)

    return log_run(f"evaluation {out}", log, name=name, group="evaluate", job_type="evaluate", folder=out)


def summary_metrics(rows: list[list]) -> dict:
    """:func:`result_rows` as W&B summary values: ``METHOD/CONDITION/METRIC``, and
    ``METHOD/drop80`` (one per method)."""
    summary = {}
    for name, condition, *values in rows:
        summary.update({f"{name}/{condition}/{column}": value for column, value in zip(RESULT_COLUMNS[2:-1], values[:-1])})
        if values[-1] is not None:
            summary[f"{name}/drop80"] = values[-1]
    return summary
