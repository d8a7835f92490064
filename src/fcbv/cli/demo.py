"""``fcbv demo``: crumple a garment and smooth it with the zoo's FCBV-Net on ONNX Runtime (or
the scripted baseline), step by step on the console, into ``strip.png``, ``demo.gif`` and
``summary.json``. Nothing here imports torch."""

from __future__ import annotations

import json
import time

from jsonargparse import ArgumentParser, Namespace

from fcbv.cli.common import UsageError, check_device
from fcbv.cli.onnx_model import onnx_model, onnx_policy
from fcbv.cli.sim_inputs import add_garment_arguments, add_sim_arguments, describe_garment, garment_spec

#: The demo's default simulator config, looked up in the working directory, then the checkout.
DEMO_CONFIG = "configs/sim/demo.yaml"

#: ``fcbv demo --policy`` choices: the zoo's FCBV-Net on ONNX Runtime, or the scripted baseline.
DEMO_POLICIES = ("fcbv", "scripted")


def demo_arguments(parser: ArgumentParser) -> None:
    add_garment_arguments(parser, default=460)
    parser.add_argument("--policy", type=str, default="fcbv", help=f"One of {', '.join(DEMO_POLICIES)}: the zoo model on ONNX Runtime, or the scripted baseline")
    parser.add_argument("--model", type=str | None, default=None,
                        help="--policy fcbv: a zoo model name or an export folder (fcbv export); default: the zoo's default model")
    parser.add_argument("--model_version", type=str | None, default=None, help="A zoo model's version (default: its newest)")
    parser.add_argument("--max_actions", type=int, default=8, help="Action budget (the paper evaluates with 8)")
    parser.add_argument("--out", type=str, default="outputs/demo", help="Folder for strip.png, demo.gif, summary.json")
    parser.add_argument("--video_every", type=int, default=4,
                        help="Simulated frames per frame of demo.gif, the rollout as it moves (our choice: 4, 15 per simulated "
                             "second at 60 fps); 0: demo.gif shows the decision frames only")
    add_sim_arguments(parser)


def run_demo(cfg: Namespace) -> int:
    """One episode of ``--max_actions`` actions at most (fewer if the policy says Done) on
    :func:`fcbv.policy.base.run_steps`: a line and a table row per step, then the strip of the
    decisions over their Q maps, the GIF of the rollout and the per-step coverages in
    ``summary.json``."""
    from rich.console import Console
    from rich.table import Table

    from fcbv.io import check_writable
    from fcbv.policy.base import run_steps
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
    check_device(cfg.device)
    sim_config = cfg.sim
    spec = garment_spec(cfg, sim_config)
    console = Console(soft_wrap=True)
    start = time.perf_counter()
    if cfg.policy == "fcbv":
        folder, model_label = onnx_model(cfg.model, cfg.model_version)
        policy = onnx_policy(folder)
        title = f"FCBV-Net ({model_label}, ONNX Runtime) smoothing"
    else:
        policy, model_label, title = ScriptedPolicy(), "scripted", "scripted smoothing"
    env = GarmentEnv(sim_config, device=cfg.device)
    console.print(f"[bold]fcbv demo[/]: garment {describe_garment(env, spec)}, seed {cfg.seed}, device {cfg.device}, policy {model_label}")
    with console.status("building the cloth model, compiling kernels (first run) and crumpling ..."):
        obs = env.reset(spec, seed=cfg.seed)
    coverage = float(env.coverage[0])
    table = Table(title=title, show_lines=False)
    for column in ("step", "action", "coverage", "reward", "sim s"):
        table.add_column(column, justify="right")
    table.add_row("0", "crumpled", f"{coverage:.3f}", "", f"{time.perf_counter() - start:.1f}")
    console.print(f"step 0  crumpled     coverage {coverage:.3f}")
    records = [{"step": 0, "action": None, "coverage": coverage}]
    video = show.VideoRecorder(cfg.video_every, sim_config.cloth.frame_dt)
    decisions = DemoDecisions(policy, console, video)
    try:
        for executed in run_steps(env, decisions, [obs], cfg.max_actions, on_frame=decisions.on_frame):
            seconds = decisions.simulated()
            step, action = executed.index + 1, executed.actions[0]
            label = action.primitive.value
            if label == "done":  # it moved nothing: the coverage and the observation stay
                table.add_row(str(step), "done", f"{coverage:.3f}", "", "")
                console.print(f"step {step}  done")
                records.append({"step": step, "action": action.to_dict(), "coverage": coverage})
                break
            obs, coverage = executed.next_observations[0], float(executed.coverage_after[0])
            reward, info = float(executed.rewards[0]), executed.infos[0]
            table.add_row(str(step), label, f"{coverage:.3f}", f"{reward:.3f}", f"{seconds:.1f}")
            console.print(f"step {step}  {label:<11s} coverage {coverage:.3f}  reward {reward:.3f}  ({seconds:.1f} s)")
            records.append({"step": step, "action": action.to_dict(), "coverage": coverage, "reward": reward,
                            "grasped": info["grasped"]})
    finally:
        decisions.simulated()
    frames = decisions.frames
    frames.append(show.caption(obs.rgb, f"final: cov {coverage:.2f}"))
    video.still(frames[-1])
    strip_path = show.save_image(show.grid([frames, decisions.heatmaps]), out / "strip.png")
    gif_path = video.save(out / "demo.gif")
    summary = {"garment": env.batch.garments[0].name, "seed": cfg.seed, "policy": model_label, "steps": records,
               "final_coverage": coverage, "wall_seconds": time.perf_counter() - start}
    show.atomic_write(out / "summary.json", lambda f: f.write(json.dumps(summary, indent=2).encode()))
    console.print(table)
    console.print(f"wrote {strip_path}, {gif_path} and {out / 'summary.json'} "
                  f"in {time.perf_counter() - start:.1f} s")
    return 0


class DemoDecisions:
    """The demo's :class:`~fcbv.policy.base.Policy` for :func:`~fcbv.policy.base.run_steps` (one
    environment): ``policy``'s action for each observation, shown before it is simulated: the
    observation captioned with the step, coverage and action (a panel of the strip and a still of
    the video), the chosen primitive's Q map (:attr:`heatmaps`), the video's frames captioned with
    the step (:meth:`on_frame`) and a spinner until :meth:`simulated`. The captions' coverage is
    read off the environment of :meth:`reset`; the decisions read the observation alone."""

    name, source = "demo", "self_supervised"

    def __init__(self, policy, console, video) -> None:
        self.policy, self.console, self.video = policy, console, video
        self.frames: list = []  # the captioned observation of each decision
        self.heatmaps: list = []
        self._hook = self._status = None
        self._tick = 0.0
        self.env = None

    def reset(self, env) -> None:
        """Caption with ``env``'s coverage and start the wrapped policy's episode afresh (the
        scripted policy forgets the areas it saw)."""
        self.env = env
        self.policy.reset()

    def act(self, observations) -> list:
        from fcbv.sim import show

        step, obs = len(self.frames) + 1, observations[0]
        action, heatmap = demo_decision(self.policy, obs)
        label = action.primitive.value
        self.frames.append(show.caption(obs.rgb, f"{step - 1}: cov {float(self.env.coverage[0]):.2f} -> {label}", action))
        if heatmap is not None:
            self.heatmaps.append(heatmap)
        self.video.still(self.frames[-1])
        self._hook = None
        self._tick = time.perf_counter()
        if label != "done":  # a Done simulates no frame
            self._hook = self.video.frame_hook(f"{step}: {label}")
            self._status = self.console.status(f"step {step}: {label} ...")
            self._status.start()
        return [action]

    def on_frame(self, env) -> None:
        """``env.step``'s hook: the video's frame of the step being simulated."""
        if self._hook is not None:
            self._hook(env)

    def simulated(self) -> float:
        """The spinner stopped; the seconds since the last action was chosen (its simulation)."""
        if self._status is not None:
            self._status.stop()
            self._status = None
        return time.perf_counter() - self._tick


def demo_decision(policy, obs):
    """The policy's action for ``obs`` and, where the policy scores locations (FCBV-Net), a
    frame with the Q map of the chosen primitive's first head and the chosen pair on it."""
    import numpy as np

    from fcbv.policy.select import decision_action
    from fcbv.sim import show

    if not hasattr(policy, "decide"):
        return policy.act(obs), None
    decision = policy.decide([obs], maps=True)[0]
    action = decision_action(decision, getattr(policy, "points", False))  # the action policy.act would return
    if action.primitive.value == "done":
        p = max(decision["probabilities"])
        return action, show.caption(np.full_like(obs.rgb, 40), f"done (p {p:.2f})")
    return action, show.decision_map(obs.rgb, decision, action)
