"""Bimanual action primitives (Fling, Drag, PickPlace, Done) as gripper scripts.

A primitive is a Python generator of gripper commands (:class:`Grasp`, :class:`Move`,
:class:`Release`, :class:`Wait`). :func:`execute` runs one script per environment in lock-step on
a batched :class:`~fcbv.sim.cloth.ClothSim`, so B environments may execute different primitives
in the same frames. Scripts may read the simulator state between commands (adaptive primitives:
the fling measures how the garment hangs before it flings).

World frame: metres, z up, the workspace centre at the origin; "forward" (away from the robot)
is -y, so a garment flung forward lands with its grasped edge towards +y (the top of the image).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Generator, Iterable, Sequence, Union

import numpy as np

from fcbv.config import check_ranges
from fcbv.sim.cloth import GRIPPERS_PER_ENV, ClothSim
from fcbv.vocabulary import Primitive


@dataclass
class FlingConfig:
    """FlingBot-style fling (Ha & Song 2021), as Cloth Funnels executes it."""

    lift_height: float = 0.75  # m; our choice: most tops (0.5-0.85 m) hang clear of the table
    lift_speed: float = 1.0  # m/s; our choice, a UR5-like arm speed
    min_width: float = 0.15  # m; our choice: grippers never closer (collision margin)
    max_width: float = 0.9  # m; our choice: reach of two arms side by side
    stretch_ratio: float = 0.9  # our choice: separation = this x rest distance of the grasp points
    stretch_speed: float = 0.5  # m/s; our choice
    forward_distance: float = 0.35  # m; our choice, FlingBot's fling stroke
    fling_speed: float = 1.6  # m/s; our choice, FlingBot's fast stroke
    lay_height: float = 0.03  # m; our choice: release height above the table
    lay_speed: float = 1.0  # m/s; our choice: pull back and down while the garment floats
    max_back_distance: float = 0.5  # m; our choice: bound on the pull-back

    def __post_init__(self) -> None:
        check_ranges(
            self,
            lift_height=">0",
            lift_speed=">0",
            min_width=">=0",
            max_width=">0",
            stretch_ratio=">0",
            stretch_speed=">0",
            forward_distance=">=0",
            fling_speed=">0",
            lay_height=">=0",
            lay_speed=">0",
            max_back_distance=">=0",
        )
        if self.min_width > self.max_width:
            raise ValueError(
                f"FlingConfig.min_width must be <= max_width ({self.max_width!r}), got {self.min_width!r}"
            )


@dataclass
class DragConfig:
    """Two-arm drag across the table away from the garment's centre (SpeedFolding's drag)."""

    height: float = 0.03  # m; our choice: the grasped edge slides just above the table
    distance: float = 0.2  # m; our choice
    speed: float = 0.3  # m/s; our choice

    def __post_init__(self) -> None:
        check_ranges(self, height=">=0", distance=">=0", speed=">0")


@dataclass
class PickPlaceConfig:
    """Single-arm pick and place: pick p1, carry above, place at the table point under p2."""

    height: float = 0.15  # m; our choice: carry height
    place_height: float = 0.02  # m; our choice: release height above the table
    speed: float = 0.5  # m/s; our choice

    def __post_init__(self) -> None:
        check_ranges(self, height=">=0", place_height=">=0", speed=">0")


@dataclass
class PrimitiveConfig:
    grasp_radius: float = 0.025  # m; our choice: a two-finger gripper pinches about this much cloth
    grasp_patch_ratio: float = 2.0  # our choice: it pinches one patch of cloth, up to this x radius along the cloth
    approach_speed: float = 1.0  # m/s; our choice: free moves between commands
    settle_time: float = 1.0  # s; our choice: simulated after the script before the next observation
    settle_speed: float = 0.02  # m/s; our choice: settling ends early once every particle is slower
    settle_check_interval: float = 0.25  # s; our choice: how often settling checks speeds
    fling: FlingConfig = field(default_factory=FlingConfig)
    drag: DragConfig = field(default_factory=DragConfig)
    pick_place: PickPlaceConfig = field(default_factory=PickPlaceConfig)

    def __post_init__(self) -> None:
        check_ranges(
            self,
            grasp_radius=">0",
            grasp_patch_ratio=">0",
            approach_speed=">0",
            settle_time=">=0",
            settle_speed=">=0",
            settle_check_interval=">0",
        )


# ----------------------------------------------------------------- commands
@dataclass(frozen=True)
class Grasp:
    points: np.ndarray  # (2, 3) grasp points
    active: tuple[bool, bool]


@dataclass(frozen=True)
class Move:
    targets: np.ndarray  # (2, 3) gripper targets, reached in a straight line
    speed: float  # m/s of the faster gripper


@dataclass(frozen=True)
class Release:
    which: tuple[bool, bool] = (True, True)


@dataclass(frozen=True)
class Wait:
    seconds: float


Command = Union[Grasp, Move, Release, Wait]
Script = Generator[Command, None, None]


class ScriptContext:
    """What a running script may read about its environment."""

    def __init__(self, sim: ClothSim, env: int) -> None:
        self.sim, self.env = sim, env

    def positions(self) -> np.ndarray:
        return self.sim.positions()[self.sim.batch.env_slice(self.env)]

    def grippers(self) -> np.ndarray:
        return self.sim.gripper_positions[self.env]

    def held(self) -> np.ndarray:
        """Particles held per gripper, ``(2,)``."""
        return self.sim.held_counts()[self.env]

    def held_indices(self, arm: int) -> np.ndarray:
        return self.sim.held_indices(self.env, arm)

    def rest_positions(self) -> np.ndarray:
        return self.sim.batch.rest_positions[self.sim.batch.env_slice(self.env)]


# ------------------------------------------------------------------ scripts
def grasp_or_give_up(ctx: ScriptContext, points: np.ndarray, active: tuple[bool, bool]) -> Generator[Command, None, bool]:
    """Close the active grippers; if one of them holds nothing, open both and report failure
    (the script then ends: a missed grasp makes the action a no-op)."""
    yield Grasp(points, active)
    if np.any(ctx.held()[list(active)] == 0):
        yield Release()
        return False
    return True


def fling_script(ctx: ScriptContext, p1: np.ndarray, p2: np.ndarray, cfg: PrimitiveConfig) -> Script:
    """Grasp two points, lift, stretch, fling forward, pull back while laying down, release."""
    f = cfg.fling
    if not (yield from grasp_or_give_up(ctx, np.stack([p1, p2]), (True, True))):
        return
    left_first = p1[0] <= p2[0]  # keep the arms uncrossed: the left gripper goes to -x
    side = np.array([-1.0, 1.0]) if left_first else np.array([1.0, -1.0])
    width = float(np.clip(np.linalg.norm((p1 - p2)[:2]), f.min_width, f.max_width))
    yield Move(_pair(side, width, 0.0, f.lift_height), f.lift_speed)
    rest = ctx.rest_positions()
    grasp_rest = [rest[ctx.held_indices(a)].mean(axis=0) for a in range(GRIPPERS_PER_ENV)]
    width = float(np.clip(f.stretch_ratio * np.linalg.norm(grasp_rest[0] - grasp_rest[1]), f.min_width, f.max_width))
    yield Move(_pair(side, width, 0.0, f.lift_height), f.stretch_speed)
    hang = float(f.lift_height - ctx.positions()[:, 2].min())
    yield Move(_pair(side, width, -f.forward_distance, f.lift_height), f.fling_speed)
    # the garment lands forward of the grippers' final line: centre it on the workspace
    back = float(np.clip(0.5 * hang, 0.0, f.max_back_distance))
    yield Move(_pair(side, width, back, f.lay_height), f.lay_speed)
    yield Release()


def drag_script(
    ctx: ScriptContext, p1: np.ndarray, p2: np.ndarray, cfg: PrimitiveConfig
) -> Script:
    """Grasp two points and drag them across the table away from the garment's centre."""
    d = cfg.drag
    if not (yield from grasp_or_give_up(ctx, np.stack([p1, p2]), (True, True))):
        return
    centre = ctx.positions().mean(axis=0)
    direction = 0.5 * (p1 + p2) - centre
    direction[2] = 0.0
    norm = np.linalg.norm(direction)
    direction = direction / norm if norm > 1e-6 else np.array([0.0, 1.0, 0.0])
    grip = ctx.grippers().copy()
    grip[:, 2] = d.height
    yield Move(grip, cfg.approach_speed)
    yield Move(grip + d.distance * direction, d.speed)
    yield Release()


def pick_place_script(
    ctx: ScriptContext, p1: np.ndarray, p2: np.ndarray, cfg: PrimitiveConfig
) -> Script:
    """Pick ``p1`` with one gripper, carry it at a height and place it over ``p2``."""
    c = cfg.pick_place
    if not (yield from grasp_or_give_up(ctx, np.stack([p1, p1]), (True, False))):
        return
    grip = ctx.grippers().copy()
    grip[0, 2] = c.height
    yield Move(grip, c.speed)
    grip[0, :2] = p2[:2]
    yield Move(grip, c.speed)
    grip[0, 2] = c.place_height
    yield Move(grip, c.speed)
    yield Release()


def _pair(side: np.ndarray, width: float, y: float, z: float) -> np.ndarray:
    """Gripper targets ``(2, 3)`` side by side along x, centred at x = 0."""
    return np.array([[s * 0.5 * width, y, z] for s in side], dtype=np.float32)


# ---------------------------------------------------------------- executor
def execute(
    sim: ClothSim,
    scripts: Sequence[Iterable[Command] | None],
    cfg: PrimitiveConfig,
    settle: bool = True,
    on_frame: Callable[[ClothSim], None] | None = None,
) -> dict[str, np.ndarray]:
    """Run one script per environment in lock-step, let each garment settle, then freeze it.

    An environment whose script ends settles for up to ``cfg.settle_time`` (stopping early once
    all its particles are slower than ``cfg.settle_speed``, checked every
    ``cfg.settle_check_interval``) and is then frozen until every environment is done, so its
    result does not depend on the other environments of the batch. Environments without a
    script (``None``), and scripts that never hold any cloth (a missed grasp), leave their
    garment exactly as it was.

    Args:
        sim: The batched simulator.
        scripts: One command iterable per environment.
        cfg: Primitive parameters (grasping, speeds, settling).
        settle: Settle after the script (else freeze right away).
        on_frame: Called after every frame (rendering a video, say).

    Returns:
        ``{"grasped": (B, 2) particles held at each arm's last grasp, "frames": (B,) frames each
        environment moved (script and settling)}``.
    """
    if len(scripts) != sim.num_envs:
        raise ValueError(f"need one script per environment ({sim.num_envs}), got {len(scripts)}")
    runner = _LockStep(sim, scripts, cfg, settle)
    try:
        while not sim.frozen.all():
            runner.run_instant_commands()
            if sim.frozen.all():
                break
            sim.step(runner.frame_targets())
            if on_frame is not None:
                on_frame(sim)
            runner.after_frame()
        sim.check()
    finally:
        sim.unfreeze()
    return {"grasped": runner.grasped, "frames": runner.frames}


class _LockStep:
    """Book-keeping of :func:`execute`, vectorised over environments: the per-frame host work
    must stay small next to a batched GPU frame of well under a millisecond."""

    NONE, MOVE, WAIT, INSTANT = 0, 1, 2, 3

    def __init__(self, sim: ClothSim, scripts, cfg: PrimitiveConfig, settle: bool) -> None:
        B = sim.num_envs
        self.sim, self.cfg = sim, cfg
        self.iters = [iter(s) if s is not None else None for s in scripts]
        self.current: list[Command | None] = [None] * B
        self.kind = np.zeros(B, dtype=np.int8)
        self.move_target = np.zeros((B, GRIPPERS_PER_ENV, 3), dtype=np.float32)
        self.move_speed = np.zeros(B)
        self.wait_left = np.zeros(B)
        self.settling = np.zeros(B, dtype=bool)
        self.settle_frames = np.zeros(B, dtype=np.int64)
        self.grasped = np.zeros((B, GRIPPERS_PER_ENV), dtype=np.int64)
        self.touched = np.zeros(B, dtype=bool)  # a gripper held cloth at some point
        self.frames = np.zeros(B, dtype=np.int64)
        fps = sim.config.fps
        self.settle_total = max(1, round(cfg.settle_time * fps)) if settle else 0
        self.check_every = max(1, round(cfg.settle_check_interval * fps))
        self.to_freeze = np.array([it is None for it in self.iters])
        for env in np.nonzero(~self.to_freeze)[0]:
            self.advance(env)
        self.freeze_due()

    def advance(self, env: int) -> None:
        cmd = next(self.iters[env], None) if self.iters[env] is not None else None
        self.current[env] = cmd
        if isinstance(cmd, Move):
            self.kind[env] = self.MOVE
            self.move_target[env], self.move_speed[env] = cmd.targets, cmd.speed
        elif isinstance(cmd, Wait):
            self.kind[env] = self.WAIT
            self.wait_left[env] = cmd.seconds
        elif isinstance(cmd, (Grasp, Release)):
            self.kind[env] = self.INSTANT
        else:
            self.kind[env] = self.NONE
            self.iters[env] = None
            # a script that never held cloth moved nothing: the state stays exactly as it was
            if self.settle_total > 0 and self.touched[env]:
                self.settling[env] = True
            else:
                self.to_freeze[env] = True

    def freeze_due(self) -> None:
        if self.to_freeze.any():
            self.sim.freeze(self.to_freeze)
            self.to_freeze[:] = False

    def run_instant_commands(self) -> None:
        """Execute pending Grasps and Releases (batched over environments) until every
        environment waits on a Move or Wait, so a grasp and the move after it share a frame."""
        B = self.sim.num_envs
        while True:
            pending = np.nonzero(self.kind == self.INSTANT)[0]
            if len(pending) == 0:
                break
            grasp_points = np.zeros((B, GRIPPERS_PER_ENV, 3), dtype=np.float32)
            grasp_active = np.zeros((B, GRIPPERS_PER_ENV), dtype=bool)
            release = np.zeros((B, GRIPPERS_PER_ENV), dtype=bool)
            for env in pending:
                cmd = self.current[env]
                if isinstance(cmd, Grasp):
                    grasp_points[env], grasp_active[env] = cmd.points, cmd.active
                else:
                    release[env] = cmd.which
            if grasp_active.any():
                counts = self.sim.grasp(grasp_points, grasp_active, self.cfg.grasp_radius, self.cfg.grasp_patch_ratio)
                self.grasped = np.where(grasp_active, counts, self.grasped)
                self.touched |= counts.sum(axis=1) > 0
            if release.any():
                self.sim.release(release)
            for env in pending:
                self.advance(env)
        self.freeze_due()

    def frame_targets(self) -> np.ndarray:
        """Gripper targets ``(B, 2, 3)`` of the next frame: each Move advances at its speed."""
        grippers = self.sim.gripper_positions
        moving = self.kind == self.MOVE
        step = self.move_target - grippers
        dist = np.linalg.norm(step, axis=2).max(axis=1)
        reach = self.move_speed * self.sim.config.frame_dt
        fraction = np.where(dist <= reach, 1.0, reach / np.maximum(dist, 1e-12))
        return np.where(moving[:, None, None], grippers + step * fraction[:, None, None], grippers).astype(np.float32)

    def after_frame(self) -> None:
        dt = self.sim.config.frame_dt
        active = ~self.sim.frozen
        self.frames += active
        scripted = active & ~self.settling
        reached = np.abs(self.sim.gripper_positions - self.move_target).max(axis=(1, 2)) <= 1e-6
        self.wait_left -= np.where(scripted & (self.kind == self.WAIT), dt, 0.0)
        finished = scripted & (
            ((self.kind == self.MOVE) & reached) | ((self.kind == self.WAIT) & (self.wait_left <= 1e-9))
        )
        for env in np.nonzero(finished)[0]:
            self.advance(env)
        settling = active & self.settling
        self.settle_frames += settling
        due = settling & ((self.settle_frames % self.check_every == 0) | (self.settle_frames >= self.settle_total))
        if due.any():
            env_speed = self.sim.max_speed()
            self.to_freeze |= due & ((env_speed < self.cfg.settle_speed) | (self.settle_frames >= self.settle_total))
        self.freeze_due()


SCRIPTS = {
    Primitive.FLING: fling_script,
    Primitive.DRAG: drag_script,
    Primitive.PICK_PLACE: pick_place_script,
}
