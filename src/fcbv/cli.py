"""The ``fcbv`` command line.

``main()`` is a dispatcher: LightningCLI subcommands (``fit``, ``validate``, ``test``,
``predict``; :mod:`fcbv.trainer`) are routed before jsonargparse sees the arguments; every
other subcommand is an entry of :data:`SUBCOMMANDS` (a space in its name makes a group:
``"sim show"`` is ``fcbv sim show``) with a function that adds its arguments to its own
jsonargparse parser and a handler that gets the instantiated namespace.

Simulator settings: ``--config FILE`` loads a :class:`~fcbv.sim.env.SimConfig` YAML whose
top-level keys are its sections (``garments``, ``cloth``, ``camera``, ``coverage``,
``primitives``, ``crumple``; ``configs/sim/default.yaml`` lists every field), and dotted flags
override single fields, later flags winning: ``--sim.cloth.substeps 8``.

Exit codes: 0 success, 1 the simulation itself failed, 2 bad input (arguments, config, garment
id, mesh file, output folder), with one ``fcbv: error: ...`` line on stderr and no traceback.
"""

from __future__ import annotations

import json
import sys
import time
from argparse import ArgumentError
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from jsonargparse import ArgumentParser, Namespace

#: Subcommands that LightningCLI owns (fcbv.trainer).
LIGHTNING_SUBCOMMANDS = ("fit", "validate", "test", "predict")

#: The demo's default simulator config, looked up in the working directory, then the checkout.
DEMO_CONFIG = "configs/sim/demo.yaml"

ACTIONS = ("fling", "pick_place", "drag", "done", "scripted")


class UsageError(Exception):
    """Bad user input; the message names the fault and ``main`` exits with code 2."""


@dataclass(frozen=True)
class Subcommand:
    help: str
    add_arguments: Callable[[ArgumentParser], None]
    run: Callable[[Namespace], int]
    config_group: str | None = "sim"  # the dataclass group that --config FILE loads (None: --config is the subcommand's own)


# ----------------------------------------------------------------------------- arguments
def _add_sim_arguments(parser: ArgumentParser) -> None:
    from fcbv.sim.env import SimConfig

    parser.add_class_arguments(SimConfig, "sim", help="Simulator settings (--config FILE loads them from YAML)")
    parser.add_argument("--device", type=str, default="cpu", help="Warp device: cpu or cuda:0")


def _add_garment_arguments(parser: ArgumentParser, default: int) -> None:
    parser.add_argument("--garment", type=int, default=default, help="Registry id 0-498 (450-498 are unseen)")
    parser.add_argument("--mesh", type=str | None, default=None, help="A garment mesh file (.obj/.ply) instead of --garment")
    parser.add_argument("--up_axis", type=str | None, default=None, help="The mesh's hem-to-collar axis (y for CLOTH3D)")
    parser.add_argument("--scale", type=float | None, default=None,
                        help="Metres per unit of the --mesh file (0.01 for centimetres); default: its header's units, else detected from its size")
    parser.add_argument("--seed", type=int, default=0, help="Crumpling seed")


#: ``fcbv demo --policy`` choices: the zoo's FCBV-Net on ONNX Runtime, or the scripted baseline.
DEMO_POLICIES = ("fcbv", "scripted")


def _demo_arguments(parser: ArgumentParser) -> None:
    _add_garment_arguments(parser, default=460)
    parser.add_argument("--policy", type=str, default="fcbv", help=f"One of {', '.join(DEMO_POLICIES)}: the zoo model on ONNX Runtime, or the scripted baseline")
    parser.add_argument("--model", type=str | None, default=None,
                        help="--policy fcbv: a zoo model name or an export folder (fcbv export); default: the zoo's default model")
    parser.add_argument("--model_version", type=str | None, default=None, help="A zoo model's version (default: its newest)")
    parser.add_argument("--max_actions", type=int, default=8, help="Action budget (the paper evaluates with 8)")
    parser.add_argument("--out", type=str, default="outputs/demo", help="Folder for strip.png, demo.gif, summary.json")
    parser.add_argument("--video_every", type=int, default=4,
                        help="Simulated frames per frame of demo.gif, the rollout as it moves (our choice: 4, 15 per simulated "
                             "second at 60 fps); 0: demo.gif shows the decision frames only")
    _add_sim_arguments(parser)


def _show_arguments(parser: ArgumentParser) -> None:
    _add_garment_arguments(parser, default=460)
    parser.add_argument("--out", type=str, default="sim_show.png", help="PNG file to write")
    parser.add_argument(
        "--action", type=str, default="fling",
        help=f"One of {', '.join(ACTIONS)}; pixels are the scripted policy's choice for that primitive",
    )
    _add_sim_arguments(parser)


# ------------------------------------------------------------------------------ helpers
def _check_device(device: str) -> None:
    import warp as wp

    try:
        wp.get_device(device)
    except Exception as error:  # warp raises RuntimeError / ValueError for unknown devices
        raise UsageError(f"--device {device!r} is not available ({error})") from None


def _garment(cfg: Namespace, sim_config):
    """A registry id or a loaded mesh, validated before any simulation; the units the loader
    chose for a mesh are one ``fcbv: warning:`` line on stderr."""
    import warnings

    from fcbv.sim.garments import GarmentScaleWarning, load_garment, split_of_id

    if cfg.seed < 0:  # numpy seeds are non-negative
        raise UsageError(f"--seed must be >= 0, got {cfg.seed}")
    if cfg.mesh is not None:
        with warnings.catch_warnings():
            warnings.simplefilter("always", GarmentScaleWarning)
            warnings.showwarning = lambda message, *_: print(f"fcbv: warning: {_one_line(message)}", file=sys.stderr)
            return load_garment(cfg.mesh, sim_config.garments, scale=cfg.scale, up_axis=cfg.up_axis)
    if cfg.scale is not None:
        raise UsageError("--scale is the metres per unit of a --mesh file; it needs --mesh")
    split_of_id(cfg.garment, sim_config.garments)  # raises GarmentError naming the valid range
    return cfg.garment


def _describe(env, spec) -> str:
    g = env.registry[spec] if isinstance(spec, int) else spec
    return f"{g.name} ({g.split}, {g.style}, {g.num_vertices} vertices)"


def _scripted_action(primitive: str, obs, policy_config=None):
    from fcbv.vocabulary import Action
    from fcbv.sim.scripted import ScriptedPolicy, ScriptedPolicyConfig, fling_pixels, pick_place_pixels

    c = policy_config or ScriptedPolicyConfig()
    if primitive == "scripted":
        return ScriptedPolicy(c).act(obs)
    if primitive == "done":
        return Action("done")
    if primitive == "pick_place":
        return Action("pick_place", *pick_place_pixels(obs.mask, c.inset_px, c.place_distance_px, 0.0, c.sector_deg))
    return Action(primitive, *fling_pixels(obs.mask, c.inset_px, c.min_grasp_separation_px))


def _onnx_model(model: str | None, version: str | None = None) -> tuple[Path, str]:
    """An export folder and its label from a folder path, a zoo name or ``None`` (the zoo's
    default model), downloaded and verified once; ``version`` a zoo version (default: the newest)."""
    from fcbv.zoo import ZooError, default_model, onnx_folder

    if model is not None and Path(model).is_dir():
        if version is not None:
            raise UsageError(f"--model_version {version}: --model {model} is an export folder, not a zoo name")
        return Path(model), str(model)
    try:
        name = model or default_model()
        return onnx_folder(name, version=version), name if version is None else f"{name} v{version}"
    except ZooError as error:
        raise UsageError(f"--model {model}: not an export folder, and {error}" if model else str(error)) from None


def _onnx_policy(folder: Path):
    from fcbv.policy.onnx import onnx_policy

    try:
        return onnx_policy(folder)
    except (FileNotFoundError, ValueError) as error:
        raise UsageError(str(error)) from None


# ----------------------------------------------------------------------------- handlers
def run_demo(cfg: Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from fcbv.io import check_writable
    from fcbv.sim import show
    from fcbv.sim.env import GarmentEnv
    from fcbv.sim.scripted import ScriptedPolicy

    if cfg.max_actions < 0:
        raise UsageError(f"--max_actions must be >= 0, got {cfg.max_actions}")
    if cfg.video_every < 0:
        raise UsageError(f"--video_every must be >= 0 (0: no video), got {cfg.video_every}")
    if cfg.policy not in DEMO_POLICIES:
        raise UsageError(f"--policy {cfg.policy!r} is not one of {', '.join(DEMO_POLICIES)}")
    out = check_writable(cfg.out)
    _check_device(cfg.device)
    sim_config = cfg.sim
    spec = _garment(cfg, sim_config)
    console = Console(soft_wrap=True)
    start = time.perf_counter()
    if cfg.policy == "fcbv":
        folder, model_label = _onnx_model(cfg.model, cfg.model_version)
        policy = _onnx_policy(folder)
        title = f"FCBV-Net ({model_label}, ONNX Runtime) smoothing"
    else:
        policy, model_label, title = ScriptedPolicy(), "scripted", "scripted smoothing"
    env = GarmentEnv(sim_config, device=cfg.device)
    console.print(f"[bold]fcbv demo[/]: garment {_describe(env, spec)}, seed {cfg.seed}, device {cfg.device}, policy {model_label}")
    with console.status("building the cloth model, compiling kernels (first run) and crumpling ..."):
        obs = env.reset(spec, seed=cfg.seed)
    coverage = float(env.coverage[0])
    table = Table(title=title, show_lines=False)
    for column in ("step", "action", "coverage", "reward", "sim s"):
        table.add_column(column, justify="right")
    table.add_row("0", "crumpled", f"{coverage:.3f}", "", f"{time.perf_counter() - start:.1f}")
    console.print(f"step 0  crumpled     coverage {coverage:.3f}")
    frames, heatmaps, records = [], [], [{"step": 0, "action": None, "coverage": coverage}]
    video = show.VideoRecorder(cfg.video_every, sim_config.cloth.frame_dt)
    for step in range(1, cfg.max_actions + 1):
        action, heatmap = _demo_decision(policy, obs)
        label = action.primitive.value
        frames.append(show.caption(obs.rgb, f"{step - 1}: cov {coverage:.2f} -> {label}", action))
        if heatmap is not None:
            heatmaps.append(heatmap)
        video.still(frames[-1])
        if label == "done":
            table.add_row(str(step), "done", f"{coverage:.3f}", "", "")
            console.print(f"step {step}  done")
            records.append({"step": step, "action": action.to_dict(), "coverage": coverage})
            break
        tick = time.perf_counter()
        with console.status(f"step {step}: {label} ..."):
            obs, reward, coverage, info = env.step(action, on_frame=video.frame_hook(f"{step}: {label}"))
        seconds = time.perf_counter() - tick
        table.add_row(str(step), label, f"{coverage:.3f}", f"{reward:.3f}", f"{seconds:.1f}")
        console.print(f"step {step}  {label:<11s} coverage {coverage:.3f}  reward {reward:.3f}  ({seconds:.1f} s)")
        records.append({"step": step, "action": action.to_dict(), "coverage": coverage, "reward": reward,
                        "grasped": info["grasped"]})
    frames.append(show.caption(obs.rgb, f"final: cov {coverage:.2f}"))
    video.still(frames[-1])
    strip_path = show.save_image(show.grid([frames, heatmaps]), out / "strip.png")
    gif_path = video.save(out / "demo.gif")
    summary = {"garment": env.batch.garments[0].name, "seed": cfg.seed, "policy": model_label, "steps": records,
               "final_coverage": coverage, "wall_seconds": time.perf_counter() - start}
    show.atomic_write(out / "summary.json", lambda f: f.write(json.dumps(summary, indent=2).encode()))
    console.print(table)
    console.print(f"wrote {strip_path}, {gif_path} and {out / 'summary.json'} "
                  f"in {time.perf_counter() - start:.1f} s")
    return 0


def _demo_decision(policy, obs):
    """The policy's action for ``obs`` and, where the policy scores locations (FCBV-Net), a
    frame with the Q map of the chosen primitive's first head and the chosen pair on it."""
    import numpy as np

    from fcbv.sim import show
    from fcbv.vocabulary import Action

    if not hasattr(policy, "decide"):
        return policy.act(obs), None
    decision = policy.decide([obs], maps=True)[0]
    action = Action(decision["primitive"], decision["p1"], decision["p2"])
    if action.primitive.value == "done":
        p = max(decision["probabilities"])
        return action, show.caption(np.full_like(obs.rgb, 40), f"done (p {p:.2f})")
    return action, show.decision_map(obs.rgb, decision, action)


def run_sim_show(cfg: Namespace) -> int:
    from fcbv.io import check_writable
    from fcbv.sim import show
    from fcbv.sim.env import GarmentEnv

    if cfg.action not in ACTIONS:
        raise UsageError(f"--action {cfg.action!r} is not one of {', '.join(ACTIONS)}")
    out = Path(cfg.out)
    check_writable(out.parent if str(out.parent) else Path("."))
    _check_device(cfg.device)
    spec = _garment(cfg, cfg.sim)
    env = GarmentEnv(cfg.sim, device=cfg.device)
    flat = env.reset(spec, seed=cfg.seed, crumpled=False)
    flat_cov = float(env.coverage[0])
    crumpled = env.reset(spec, seed=cfg.seed)
    crumpled_cov = float(env.coverage[0])
    action = _scripted_action(cfg.action, crumpled)
    after, _, after_cov, _ = env.step(action)
    frames = [
        show.caption(flat.rgb, f"flat  cov {flat_cov:.2f}"),
        show.caption(crumpled.rgb, f"crumpled  cov {crumpled_cov:.2f}", action),
        show.caption(after.rgb, f"after {action.primitive.value}  cov {after_cov:.2f}"),
    ]
    path = show.save_image(show.strip(frames), out)
    garment = env.batch.garments[0]
    if "remeshed" in garment.params:  # a loaded mesh: say what the loader did with its triangles
        file_vertices = int(garment.params["file_vertices"])
        print(f"{garment.name}: re-triangulated at {cfg.sim.garments.edge_length:g} m edges, {file_vertices} file vertices -> "
              f"{garment.num_vertices}" if garment.params["remeshed"] else f"{garment.name}: kept the file's triangles ({file_vertices} vertices)")
    print(f"{garment.name} ({garment.size:.2f} m across): flat {flat_cov:.3f}, crumpled {crumpled_cov:.3f}, "
          f"after {action.primitive.value} {after_cov:.3f} -> {path}")
    return 0


def _class_arguments(module: str, name: str, group: str, what: str) -> Callable[[ArgumentParser], None]:
    """An ``add_arguments`` that adds dataclass ``module.name`` as group ``group`` (imported
    only when the subcommand runs)."""
    def add(parser: ArgumentParser) -> None:
        import importlib

        cls = getattr(importlib.import_module(module), name)
        parser.add_class_arguments(cls, group, help=f"{what} settings (--config FILE loads them from YAML)")

    return add


_collect_arguments = _class_arguments("fcbv.data.collect", "CollectConfig", "collect", "Collection")


def _data_job(config, job):
    """Run a data job (collect, relabel, pools) on its validated device; bad settings and bad
    datasets become one clear error line."""
    from fcbv.data.shards import ShardError

    _check_device(config.device)
    try:
        return job(config)
    except (ShardError, ValueError, FileNotFoundError) as error:
        raise UsageError(str(error)) from None


def _interruptible_data_job(config, job, interrupted_message):
    """:func:`_data_job`, Ctrl-C turned into the job's one line of what is stored and how to
    resume (``interrupted_message(config)``); ``None`` then, and the caller exits 130."""
    try:
        return _data_job(config, job)
    except KeyboardInterrupt:
        print(interrupted_message(config), file=sys.stderr)
        return None


def run_collect(cfg: Namespace) -> int:
    """Collect; each repair of the folder is one warning line, and Ctrl-C (exit 130) says what
    is stored and that the same command resumes."""
    import warnings

    from fcbv.data.collect import collect, interrupted_message
    from fcbv.data.shards import ShardWarning

    with warnings.catch_warnings():
        warnings.simplefilter("always", ShardWarning)
        warnings.showwarning = lambda message, *_: print(f"fcbv: warning: {_one_line(message)}", file=sys.stderr)
        writer = _interruptible_data_job(cfg.collect, collect, interrupted_message)
    if writer is None:
        return 130
    print(f"{cfg.collect.out}: {writer.count} transitions in {len(writer.shards)} shards")
    return 0


def _data_info_arguments(parser: ArgumentParser) -> None:
    from fcbv.data.labels import CLASS_REWARD_THRESHOLD

    parser.add_argument("path", type=str, help="A dataset folder written by fcbv collect")
    parser.add_argument("--class_reward_threshold", type=float, default=CLASS_REWARD_THRESHOLD,
                        help="r_c: count labels with reward above it (and annotated Done) as the class loss uses them (paper: 0.3)")


def run_data_info(cfg: Namespace) -> int:
    from fcbv.data.info import dataset_summary, format_summary
    from fcbv.data.shards import ShardError

    try:
        summary = dataset_summary(cfg.path, cfg.class_reward_threshold)
    except ShardError as error:
        raise UsageError(str(error)) from None
    print(format_summary(summary))
    return 0


_relabel_arguments = _class_arguments("fcbv.data.collect", "RelabelConfig", "relabel", "Re-labelling")


def run_relabel(cfg: Namespace) -> int:
    """Re-label; Ctrl-C (exit 130) says what is stored and that the same command resumes."""
    from fcbv.data.collect import relabel, relabel_interrupted_message

    writer = _interruptible_data_job(cfg.relabel, relabel, relabel_interrupted_message)
    if writer is None:
        return 130
    print(f"{cfg.relabel.out}: {writer.count} oracle re-labels of states from {cfg.relabel.source}")
    return 0


_pools_arguments = _class_arguments("fcbv.data.pools", "PoolConfig", "pools", "Deformation-pool")


def run_pools(cfg: Namespace) -> int:
    """Build pools; Ctrl-C (exit 130) says what is stored and that the same command resumes."""
    from fcbv.data.pools import build_pools, interrupted_message

    manifest = _interruptible_data_job(cfg.pools, build_pools, interrupted_message)
    if manifest is None:
        return 130
    print(f"{cfg.pools.out}: {len(manifest['garments'])} garments, {cfg.pools.states} states each")
    return 0


_features_eval_arguments = _class_arguments("fcbv.eval.correspondence", "CorrespondenceConfig", "features", "Evaluation")


def run_features_eval(cfg: Namespace) -> int:
    from fcbv.eval.correspondence import evaluate_correspondence

    _check_device(cfg.features.device)
    try:
        results = evaluate_correspondence(cfg.features)
    except (FileNotFoundError, ValueError) as error:
        raise UsageError(str(error)) from None
    print(results["table"], end="")
    print(f"-> {cfg.features.out}/table.md, results.json, features-pca.png")
    return 0


def _features_export_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("--ckpt", type=str, required=True,
                        help="A FeaturePretrainer checkpoint (.ckpt) written by fcbv fit, or an FCBVNet one (its frozen F_feat)")
    parser.add_argument("--out", type=str, required=True, help="Where to write F_feat alone (.pt)")


def run_features_export(cfg: Namespace) -> int:
    """F_feat alone, from a pre-training checkpoint or from the FCBV-Net checkpoint that froze it
    (so another model, or the UGM baseline, can use the very features a shipped model was
    trained with)."""
    from fcbv.models.features import export_features, load_frozen_features, load_pretrainer, read_lightning_checkpoint

    try:
        hparams, _ = read_lightning_checkpoint(cfg.ckpt, "FeaturePretrainer or FCBVNet")
        if "net" in hparams:  # an FCBVNet: the frozen F_feat inside it
            from fcbv.models.fcbv_net import FCBVNet

            if hparams.get("input_features", "f_feat") == "xyz":
                raise ValueError(f"{cfg.ckpt}: this FCBVNet takes xyz input and holds no F_feat")
            source = FCBVNet.load_checkpoint(cfg.ckpt).features.extractor
        else:
            source = load_pretrainer(cfg.ckpt)
        path = export_features(source, cfg.out)
        frozen = load_frozen_features(path)
    except (FileNotFoundError, ValueError) as error:
        raise UsageError(str(error)) from None
    print(f"{path}: F_feat, D = {frozen.dim}, {sum(p.numel() for p in frozen.parameters()):,} parameters, frozen on load")
    return 0


def _evaluate_arguments(parser: ArgumentParser) -> None:
    from fcbv.eval.evaluate import EvalConfig

    parser.add_class_arguments(EvalConfig, "evaluate", help="Evaluation settings (--config FILE loads them from YAML)")


def run_evaluate(cfg: Namespace) -> int:
    """Evaluate, then log the results to W&B (offline unless ``WANDB_MODE`` says otherwise);
    Ctrl-C (exit 130) says which methods are kept and that the same command resumes."""
    from fcbv.eval.evaluate import RESULT_FILES, evaluate, interrupted_message, log_evaluation

    try:
        results = _data_job(cfg.evaluate, evaluate)
    except KeyboardInterrupt:
        print(interrupted_message(cfg.evaluate), file=sys.stderr)
        return 130
    print(results["table"], end="")
    print(f"-> {cfg.evaluate.out}/{', '.join(RESULT_FILES)}")
    log_evaluation(results, cfg.evaluate)
    return 0


def _zoo_list_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("--manifest", type=str | None, default=None,
                        help="A zoo manifest (default: checkpoints/manifest.json or $FCBV_ZOO_MANIFEST)")
    parser.add_argument("--base_url", type=str | None, default=None,
                        help="Where the manifest's relative file URLs point: an https:// address or a folder "
                             "(default: $FCBV_ZOO_URL, else the manifest's base_url, else its folder)")


def _model_version_argument(parser: ArgumentParser, help: str) -> None:
    parser.add_argument("--model_version", type=str | None, default=None, help=help)


def run_zoo_list(cfg: Namespace) -> int:
    from fcbv.zoo import ZooError, base_url, cache_dir, default_model, is_cached, is_offline, list_models, manifest_path

    try:
        entries = list_models(cfg.manifest, cfg.base_url)
        default = default_model(cfg.manifest) if entries else None
        source, offline = base_url(cfg.manifest, cfg.base_url), is_offline()
    except ZooError as error:
        raise UsageError(str(error)) from None
    print(f"zoo {cfg.manifest or manifest_path()}: files from {source}, cached in {cache_dir()}"
          + ("; offline (FCBV_OFFLINE): cached and local files only" if offline else ""))
    if not entries:
        print("the zoo lists no models yet")
    shown = set()  # names listed already: entries come newest version first
    for e in entries:
        size = sum(f.size for f in e.files) / 1e6
        metrics = ", ".join(f"{k} {v}" for k, v in e.metrics.items())
        marks = []
        if e.name == default and e.name not in shown:
            marks.append("default")  # what fcbv demo runs: the default name's newest version
        if all(is_cached(e, f, verify=False) for f in e.files):
            marks.append("cached")
        shown.add(e.name)
        mark = f"  ({', '.join(marks)})" if marks else ""
        print(f"{e.name}  v{e.version}{mark}  {size:.1f} MB  {e.description}" + (f"  [{metrics}]" if metrics else ""))
    return 0


def _zoo_download_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("name", type=str, help="A model name from fcbv zoo list")
    _model_version_argument(parser, "The version to download (default: the newest; fcbv zoo list shows them)")
    _zoo_list_arguments(parser)


def run_zoo_download(cfg: Namespace) -> int:
    from fcbv.zoo import ZooError, download

    try:
        files = download(cfg.name, cfg.manifest, progress=True, version=cfg.model_version, base_url=cfg.base_url)
    except ZooError as error:
        raise UsageError(str(error)) from None
    for name, path in files.items():
        print(f"{name}: {path} (sha256 verified)")
    return 0


def _zoo_clear_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("name", type=str | None, nargs="?", default=None, help="A model name (default: every model)")
    _model_version_argument(parser, "Only this version of NAME (default: all its versions)")


def run_zoo_clear(cfg: Namespace) -> int:
    from fcbv.zoo import ZooError, cache_dir, clear

    try:
        removed, freed = clear(cfg.name, cfg.model_version)
    except ZooError as error:
        raise UsageError(str(error)) from None
    what = cfg.name if cfg.model_version is None else f"{cfg.name} v{cfg.model_version}"
    if not removed:
        print(f"nothing cached for {what or 'the zoo'} in {cache_dir()}")
    for path in removed:
        print(f"removed {path}")
    if removed:
        print(f"{freed / 1e6:.1f} MB freed")
    return 0


def _zoo_add_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("--ckpt", type=str, required=True, help="The FCBV-Net checkpoint (.ckpt) to ship")
    parser.add_argument("--name", type=str, required=True, help="Zoo name (lower-case, e.g. fcbv-cpu)")
    parser.add_argument("--config", type=str, required=True, help="The config that trained it (copied as config.yaml)")
    parser.add_argument("--metrics", type=str | None, default=None, help="results.json of fcbv evaluate with a method that ran this checkpoint")
    parser.add_argument("--method", type=str | None, default=None, help="That method's name, if the checkpoint's file name does not identify it")
    parser.add_argument("--num_points", type=int | None, default=None, help="N of the ONNX graphs (default: the evaluated method's selection.num_points)")
    _model_version_argument(parser, "The version to write (default: the newest numbered version + 1; 1 for a new name); "
                                    "earlier versions are kept")
    parser.add_argument("--description", type=str, default="", help="One line for fcbv zoo list")
    parser.add_argument("--features", type=str | None, default=None, help="An F_feat export to ship beside it (the checkpoint already holds F_feat)")
    parser.add_argument("--default", type=bool | None, default=None, help="Make it the default model (fcbv demo); default: if the zoo has none")
    _zoo_list_arguments(parser)


def run_zoo_add(cfg: Namespace) -> int:
    """Ship a model, then log its zoo folder to W&B as a model artifact named after it, with the
    manifest entry (version, metrics, evaluation, selection) in its metadata."""
    from fcbv.policy.export import log_export
    from fcbv.zoo import ZooError, manifest_path
    from fcbv.zoo.ship import add_model

    try:
        entry = add_model(cfg.ckpt, cfg.name, cfg.config, cfg.metrics, method=cfg.method, num_points=cfg.num_points, version=cfg.model_version,
                          description=cfg.description, features=cfg.features, manifest=cfg.manifest, default=cfg.default)
    except (ZooError, FileNotFoundError, ValueError) as error:
        raise UsageError(str(error)) from None
    size = sum(f["size"] for f in entry["files"]) / 1e6
    print(f"{entry['name']} v{entry['version']}: {len(entry['files'])} files, {size:.1f} MB -> "
          f"{', '.join(f['url'] for f in entry['files'])}; manifest updated")
    folder = Path(cfg.manifest or manifest_path()).parent / entry["name"] / entry["version"]
    log_export(folder, cfg.ckpt, name=entry["name"], job_type="zoo-add",
               metadata={"zoo": {k: v for k, v in entry.items() if k != "files"}})
    return 0


def _export_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("--ckpt", type=str, required=True, help="An FCBV-Net checkpoint (.ckpt) written by fcbv fit")
    parser.add_argument("--out", type=str, required=True, help="Folder for scores.onnx, pair_value.onnx and policy.json")
    parser.add_argument("--num_points", type=int, default=10_000, help="N the graphs take (paper: 10,000)")


def run_export(cfg: Namespace) -> int:
    """Export, then log the folder to W&B as a model artifact (offline unless ``WANDB_MODE`` says
    otherwise)."""
    from dataclasses import asdict

    from fcbv.policy.export import export_onnx, log_export
    from fcbv.sim.camera import CameraConfig

    try:
        out = export_onnx(cfg.ckpt, cfg.out, cfg.num_points, camera=asdict(CameraConfig()))
    except (FileNotFoundError, ValueError) as error:
        raise UsageError(str(error)) from None
    print(f"{out}: scores.onnx, pair_value.onnx, policy.json (N = {cfg.num_points}, checked with onnx.checker)")
    log_export(out, cfg.ckpt)
    return 0


def _infer_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("cloud", type=str, help="A point cloud in the table frame (.ply, .obj, or .npz with points and optional "
                        "colors), or a depth view (.npz with depth, K, table_from_camera and optional rgb, mask, depth_scale)")
    parser.add_argument("--model", type=str, required=True, help="An export folder (fcbv export) or a zoo model name")
    parser.add_argument("--model_version", type=str | None, default=None, help="A zoo model's version (default: its newest)")
    parser.add_argument("--seed", type=int, default=0, help="Seeds the points drawn from a depth view (as the policy's camera draws "
                        "them) or a cloud's resampling to the model's N")
    parser.add_argument("--plot", type=str | None, default=None,
                        help="Also write a PNG of the decision: the cloud as the policy's camera sees it with the chosen "
                             "points, beside the chosen primitive's Q map")


#: The version of ``fcbv infer``'s JSON: a key's meaning never changes within one version.
INFER_SCHEMA = 1


def run_infer(cfg: Namespace) -> int:
    import numpy as np

    from fcbv.policy.cloud import CloudError, check_cloud_in_view, cloud_observation, load_cloud
    from fcbv.policy.depth import DepthViewError, garment_cloud, in_camera_frame, is_depth_view, load_depth_view, view_observation
    from fcbv.policy.onnx import onnx_policy
    from fcbv.sim.camera import Camera, CameraConfig

    folder, _ = _onnx_model(cfg.model, cfg.model_version)
    frame = None  # the caller's camera: (table_from_camera, K or None)
    try:
        policy = onnx_policy(folder)
        camera = Camera(CameraConfig(**policy.backend.spec.get("camera", {})))
        if is_depth_view(cfg.cloud):
            view = load_depth_view(cfg.cloud)
            check_cloud_in_view(garment_cloud(view)[0], camera, Path(cfg.cloud).name)
            obs = view_observation(view, camera, np.random.default_rng(cfg.seed))  # as the policy's camera would see it
            frame = (view.table_from_camera, view.K)
        else:
            points, colors = load_cloud(cfg.cloud)
            obs = cloud_observation(points, colors, policy.backend.num_points, camera, cfg.seed, Path(cfg.cloud).name)
        decision = policy.decide([obs], maps=cfg.plot is not None)[0]
    except (CloudError, DepthViewError, FileNotFoundError, ValueError) as error:
        raise UsageError(str(error)) from None
    if cfg.plot is not None:
        _plot_decision(decision, obs, camera.config.image_size, cfg.plot)
    out = {"schema": INFER_SCHEMA, **{k: decision[k] for k in ("primitive", "p1", "p2", "p1_xyz", "p2_xyz", "value", "probabilities")}}
    if frame is not None:
        out["camera"] = in_camera_frame(decision, *frame)
    print(json.dumps(out, indent=1))
    return 0


def _plot_decision(decision: dict, obs, size: int, path: str) -> Path:
    """``fcbv infer --plot``: the cloud splatted on the policy camera's image with the chosen
    points, beside the chosen primitive's Q map (Done: the cloud alone)."""
    from fcbv.io import check_writable
    from fcbv.sim import show
    from fcbv.vocabulary import Action

    check_writable(Path(path).parent if Path(path).parent != Path("") else Path("."))
    action = Action(decision["primitive"], decision["p1"], decision["p2"])
    cloud = show.splat(obs.pixels, obs.colors, size)
    panels = [show.caption(cloud, f"{action.primitive.value}, p {max(decision['probabilities']):.2f}", action)]
    if action.primitive.value != "done":
        panels.append(show.decision_map(cloud, decision, action))
    return show.save_image(show.strip(panels), path)


SUBCOMMANDS: dict[str, Subcommand] = {
    "demo": Subcommand("Crumple an unseen garment and smooth it with the zoo's FCBV-Net on ONNX Runtime (or --policy scripted)", _demo_arguments, run_demo),
    "sim show": Subcommand("Render flat, crumpled and after-one-action images side by side", _show_arguments, run_sim_show),
    "collect": Subcommand("Run a policy in batched environments and record transitions as shards", _collect_arguments, run_collect, "collect"),
    "data relabel": Subcommand("Oracle re-labels of a share of a self-supervised dataset's states", _relabel_arguments, run_relabel, "relabel"),
    "data pools": Subcommand("Simulate and store deformation pools (states per garment) for feature pre-training", _pools_arguments, run_pools, "pools"),
    "evaluate": Subcommand("Steps80, FinalCovH5 and Drop80 of several methods on seen and unseen garments, with the coverage figure", _evaluate_arguments, run_evaluate, "evaluate"),
    "export": Subcommand("ONNX graphs of an FCBV-Net checkpoint for torch-free inference", _export_arguments, run_export),
    "infer": Subcommand("The action for a point cloud or a depth camera's image from an ONNX export or zoo model, as JSON", _infer_arguments, run_infer),
    "zoo list": Subcommand("Pretrained models of the zoo, every version, with their metrics and what is cached", _zoo_list_arguments,
                           run_zoo_list),
    "zoo add": Subcommand("Export a checkpoint and register it in the zoo manifest with its config and evaluated metrics", _zoo_add_arguments, run_zoo_add, None),
    "zoo download": Subcommand("Download a zoo model (newest version, or --model_version) into the cache, verified by sha256",
                               _zoo_download_arguments, run_zoo_download),
    "zoo clear": Subcommand("Remove downloaded zoo models from the cache (all, one name, or one --model_version)", _zoo_clear_arguments,
                            run_zoo_clear, None),
    "features export": Subcommand("Write F_feat alone from a pre-training checkpoint, to be loaded frozen", _features_export_arguments, run_features_export),
    "features eval": Subcommand("Correspondence accuracy of F_feat on a deformation pool, against references, and the PCA figure", _features_eval_arguments, run_features_eval, "features"),
    "data info": Subcommand("Counts per primitive and source, reward histogram, garments covered", _data_info_arguments, run_data_info),
}


# ---------------------------------------------------------------------------- dispatcher
def build_parser(name: str) -> ArgumentParser:
    """The jsonargparse parser of subcommand ``name`` (a key of :data:`SUBCOMMANDS`).

    Each subcommand gets its own parser rather than one parser with nested jsonargparse
    subcommands: jsonargparse 4.54 turns an unknown key inside a nested subcommand's config file
    into a bare ``KeyError: 'sim'`` instead of naming the key.
    """
    sub = SUBCOMMANDS[name]
    parser = ArgumentParser(
        prog=f"fcbv {name}",
        description=sub.help + (". --config FILE loads a SimConfig YAML (same as --sim FILE); dotted "
                                "flags such as --sim.cloth.substeps 8 override single fields, later flags winning."
                                if sub.config_group is not None else "."),
        exit_on_error=False,
    )
    sub.add_arguments(parser)
    return parser


def parse_subcommand(name: str, args: Sequence[str]) -> Namespace:
    """Subcommand ``name``'s settings from its flags (``--config FILE`` included), dataclasses
    instantiated, so their range checks have run."""
    parser = build_parser(name)
    cfg = parser.parse_args(_rewrite_config_flags(name, list(args)))
    instantiate = getattr(parser, "instantiate", None) or parser.instantiate_classes
    return instantiate(cfg)


def _split_command(args: list[str]) -> tuple[str | None, list[str]]:
    """The longest leading words of ``args`` that name a subcommand, and the rest."""
    for n in range(min(len(args), max(len(k.split()) for k in SUBCOMMANDS)), 0, -1):
        name = " ".join(args[:n])
        if name in SUBCOMMANDS:
            return name, args[n:]
    return None, args


def usage(prefix: str = "") -> str:
    names = [n for n in SUBCOMMANDS if n.startswith(prefix)]
    width = max(len(n) for n in names)
    lines = [f"usage: fcbv {prefix + ' ' if prefix else ''}SUBCOMMAND [options]   (fcbv SUBCOMMAND --help for its options)",
             "", "subcommands:"]
    lines += [f"  {n:<{width}}  {SUBCOMMANDS[n].help}" for n in names]
    if not prefix:
        lines.append(f"  {'/'.join(LIGHTNING_SUBCOMMANDS)}  LightningCLI training and evaluation (fcbv fit --config configs/<x>.yaml)")
    return "\n".join(lines)


def _rewrite_config_flags(name: str, args: list[str]) -> list[str]:
    """``--config FILE`` is an alias of ``--<group> FILE`` (the config loader of the subcommand's
    dataclass group, ``--sim`` for most); the demo gets ``--sim configs/sim/demo.yaml`` first
    unless a config is given."""
    group = SUBCOMMANDS[name].config_group
    if group is None:
        return list(args)
    out = []
    for arg in args:
        if arg == "--config":
            out.append(f"--{group}")
        elif arg.startswith("--config="):
            out.append(f"--{group}=" + arg.split("=", 1)[1])
        else:
            out.append(arg)
    if name == "demo" and not any(a == "--sim" or a.startswith("--sim=") for a in out):
        from fcbv.config import find_config

        found = find_config(DEMO_CONFIG)
        if found is None:
            print(f"fcbv: warning: {DEMO_CONFIG} not found; using the full-resolution SimConfig defaults "
                  "(slow on CPU)", file=sys.stderr)
        else:
            out[0:0] = ["--sim", str(found)]
    return out


def _one_line(message: str) -> str:
    return " ".join(part.strip() for part in str(message).splitlines() if part.strip())


def _lightning_main(args: list[str]) -> int:
    from fcbv.trainer import run

    return run(args)


#: Top-level modules of the ``train`` extra (pyproject.toml): the default install runs the
#: simulator, the demo and the ONNX Runtime policy without them.
TRAIN_MODULES = ("torch", "lightning", "torch_geometric", "torchvision", "wandb", "onnxscript")


def missing_extra_message(error: ImportError, command: str) -> str | None:
    """The one line telling how to install what ``command`` lacks, when ``error`` is a missing
    module of the ``train`` extra; else ``None``."""
    root = (error.name or "").split(".")[0]
    if root not in TRAIN_MODULES:
        return None
    return f"fcbv: error: `{command}` needs {root}, one of the training extras: pip install 'fcbv[train]'"


def main(args: Sequence[str] | None = None) -> int:
    """Run the ``fcbv`` command line with ``args`` (default ``sys.argv[1:]``); returns the exit code.
    A command that needs the ``train`` extra in an install without it is one line and exit 2."""
    args = list(sys.argv[1:] if args is None else args)
    try:
        return _main(args)
    except ImportError as error:
        name, _ = _split_command(args)
        message = missing_extra_message(error, f"fcbv {name or (args[0] if args else '')}")
        if message is None:
            raise
        print(message, file=sys.stderr)
        return 2


def _main(args: list[str]) -> int:
    if args[:1] in (["--version"], ["-V"]):
        from fcbv import __version__

        print(f"fcbv {__version__}")
        return 0
    if args and args[0] in LIGHTNING_SUBCOMMANDS:
        return _lightning_main(args)
    from fcbv.sim.cloth import SimulationError
    from fcbv.sim.garments import GarmentError

    import warp as wp

    # the CLI reports progress itself; Warp's per-module "load ... (compiled)" lines are noise here
    wp.config.log_level = getattr(wp, "LOG_WARNING", 30)
    if not args or args[0] in ("-h", "--help"):
        print(usage())
        return 0 if args else 2
    name, rest = _split_command(args)
    if name is None:
        group = [n for n in SUBCOMMANDS if n.split()[0] == args[0]]
        if group and (len(args) == 1 or args[1] in ("-h", "--help")):
            print(usage(args[0]))
            return 0 if len(args) > 1 else 2
        print(f"fcbv: error: unknown subcommand {' '.join(args[:2] if group else args[:1])!r}; "
              f"expected one of: {', '.join(list(SUBCOMMANDS) + list(LIGHTNING_SUBCOMMANDS))}", file=sys.stderr)
        return 2
    subcommand = SUBCOMMANDS[name]
    try:
        sub_cfg = parse_subcommand(name, rest)
    except SystemExit as exit_:  # --help (0), or an argparse error that still exits (2)
        return exit_.code if isinstance(exit_.code, int) else 0 if exit_.code is None else 2
    except (ArgumentError, ValueError, TypeError) as error:  # unknown key, wrong type, bad value
        print(f"fcbv: error: {_one_line(error)}", file=sys.stderr)
        return 2
    try:
        return subcommand.run(sub_cfg)
    except SimulationError as error:
        print(f"fcbv: simulation failed: {_one_line(error)}", file=sys.stderr)
        return 1
    except (UsageError, GarmentError, OSError) as error:
        print(f"fcbv: error: {_one_line(error)}", file=sys.stderr)
        return 2

if __name__ == "__main__":
    sys.exit(main())
