"""Reproducible crumpled initial states: random lift-and-drop and random twist, seeded.

FlingBot and Cloth Funnels start episodes the same way: pick the garment up by a random point,
drop it, and let it settle. A twist (two points lifted and turned about the vertical) adds the
rotated folds that a single drop rarely makes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from fcbv.config import check_ranges
from fcbv.sim import primitives as prim
from fcbv.sim.cloth import ClothSim


@dataclass
class CrumpleConfig:
    """Ranges of the random crumpling; every number is our choice (the paper's FleX scenes are
    not published). Tuned so the mean coverage over seeds lies in 0.3-0.65 (docs/simulator.md)."""

    drops: tuple[int, int] = (1, 2)  # number of lift-and-drops, inclusive range
    drop_height: tuple[float, float] = (0.25, 0.6)  # m, height of the lifted point
    drop_offset: float = 0.15  # m, lifted point moves up to this far in x and y
    twist_probability: float = 0.5  # chance of a twist after the drops
    twist_height: tuple[float, float] = (0.15, 0.35)  # m
    twist_angle: tuple[float, float] = (0.5 * np.pi, 1.5 * np.pi)  # rad, magnitude; sign random
    twist_steps: int = 6  # straight moves approximating the turn
    drop_wait: float = 0.6  # s the dropped garment falls before the next lift
    speed: float = 1.0  # m/s of the lifting gripper
    centre_offset: float = 0.1  # m; the settled garment is shifted to a random point this close to the origin

    def __post_init__(self) -> None:
        check_ranges(
            self,
            drops="range>=0",
            drop_height="range>0",
            drop_offset=">=0",
            twist_probability="0..1",
            twist_height="range>0",
            twist_angle="range>=0",
            twist_steps=">=1",
            drop_wait=">=0",
            speed=">0",
            centre_offset=">=0",
        )


def crumple_script(
    ctx: prim.ScriptContext, rng: np.random.Generator, cfg: CrumpleConfig
) -> prim.Script:
    """Gripper commands for one environment's crumple, drawn from ``rng``."""
    num_drops = int(rng.integers(cfg.drops[0], cfg.drops[1] + 1))
    for _ in range(num_drops):
        q = ctx.positions()
        point = q[rng.integers(len(q))]
        yield prim.Grasp(np.stack([point, point]), (True, False))
        target = ctx.grippers().copy()
        target[0, :2] = point[:2] + rng.uniform(-cfg.drop_offset, cfg.drop_offset, 2)
        target[0, 2] = rng.uniform(*cfg.drop_height)
        yield prim.Move(target, cfg.speed)
        yield prim.Release()
        yield prim.Wait(cfg.drop_wait)
    if rng.random() < cfg.twist_probability:
        q = ctx.positions()
        a, b = q[rng.integers(len(q))], q[rng.integers(len(q))]
        yield prim.Grasp(np.stack([a, b]), (True, True))
        grip = ctx.grippers().copy()
        height = rng.uniform(*cfg.twist_height)
        grip[:, 2] = height
        yield prim.Move(grip, cfg.speed)
        centre = grip.mean(axis=0)
        angle = rng.uniform(*cfg.twist_angle) * rng.choice([-1.0, 1.0])
        for k in range(1, cfg.twist_steps + 1):
            c, s = np.cos(angle * k / cfg.twist_steps), np.sin(angle * k / cfg.twist_steps)
            turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            yield prim.Move(((grip - centre) @ turn.T + centre).astype(np.float32), cfg.speed)
        yield prim.Release()


def crumple(
    sim: ClothSim,
    rngs: Sequence[np.random.Generator],
    cfg: CrumpleConfig,
    primitive_cfg: prim.PrimitiveConfig,
) -> None:
    """Crumple every environment of ``sim`` from its current state, one generator each.

    Each garment is first turned about z by a random angle, then lifted and dropped, maybe
    twisted, settled, and finally shifted (a rigid, physically neutral move) so that it lies near
    the workspace centre, in view of the camera.
    """
    if len(rngs) != sim.num_envs:
        raise ValueError(f"need one random generator per environment ({sim.num_envs}), got {len(rngs)}")
    q = sim.positions()
    for env, rng in enumerate(rngs):
        sl = sim.batch.env_slice(env)
        angle = rng.uniform(-np.pi, np.pi)
        c, s = np.cos(angle), np.sin(angle)
        centre = q[sl].mean(axis=0)
        xy = (q[sl, :2] - centre[:2]) @ np.array([[c, s], [-s, c]])
        q[sl, :2] = xy
    sim.reset(q)
    scripts = [crumple_script(prim.ScriptContext(sim, env), rng, cfg) for env, rng in enumerate(rngs)]
    prim.execute(sim, scripts, primitive_cfg)
    q = sim.positions()
    for env, rng in enumerate(rngs):
        sl = sim.batch.env_slice(env)
        shift = rng.uniform(-cfg.centre_offset, cfg.centre_offset, 2) - q[sl, :2].mean(axis=0)
        q[sl, :2] += shift
    sim.reset(q)
