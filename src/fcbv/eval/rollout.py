"""Seeded rollouts: every policy starts from the same crumpled states.

Trial ``k`` of a condition is garment ``garments[k % len(garments)]`` crumpled with seed
``seed * 1000 + k``. An evaluation crumples each start once (:func:`start_positions`) and every
method starts from those very states: on a CPU a seeded crumple is reproducible, but on a GPU
the simulator's parallel sums add in a varying order and two crumples of one seed differ (by
up to 0.19 coverage at the CPU-scale settings on an H100), so methods that crumpled their own starts would not be compared on
identical ones. Trials run in batches of environments; each stops on Done or after
``max_actions``. Besides coverage, a rollout can log what every action did
(:func:`rollout_with_log`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from fcbv.eval.diagnostics import action_record
from fcbv.policy.base import run_steps
from fcbv.sim.env import GarmentEnv


def trial_starts(garment_ids: Sequence[int], trials: int, seed: int) -> list[tuple[int, int]]:
    """``(garment_id, crumple_seed)`` of each trial."""
    ids = list(garment_ids)
    if not ids:
        raise ValueError("no garments to evaluate on")
    return [(int(ids[k % len(ids)]), seed * 1000 + k) for k in range(trials)]


def _crumple(env: GarmentEnv, starts: Sequence[tuple], batch_size: int) -> tuple[list[np.ndarray], np.ndarray]:
    """Each ``(garment, seed)`` start crumpled, ``batch_size`` at a time: its particle positions
    ``(n, 3)`` (what :meth:`GarmentEnv.reset` takes as ``positions``) and its coverage."""
    positions: list[np.ndarray] = []
    coverage: list[float] = []
    for first in range(0, len(starts), batch_size):
        chunk = starts[first : first + batch_size]
        env.reset([g for g, _ in chunk], seed=[s for _, s in chunk])
        positions += env.garment_positions()
        coverage += [float(c) for c in env.coverage]
    return positions, np.asarray(coverage)


#: A re-drawn start's crumple seed: the start's seed plus this times the attempt.
REDRAW_SEED_STRIDE = 1_000_003


@dataclass
class CrumpledStarts:
    """A condition's starts as every method plays them: ``starts`` ``(garment, crumple seed)``,
    their crumpled ``positions`` and ``coverage``, and how many were ``redrawn``."""

    starts: list[tuple]
    positions: list[np.ndarray]
    coverage: np.ndarray
    redrawn: int = 0


def crumpled_starts(env: GarmentEnv, starts: Sequence[tuple], batch_size: int = 8, below: float | None = None,
                    max_redraws: int = 10) -> CrumpledStarts:
    """The crumpled state of each start; with ``below``, a start whose crumple leaves coverage
    at or above it (a trial that would begin already smooth, which measures nothing) is crumpled
    again with the seed ``seed + k * REDRAW_SEED_STRIDE``, ``k = 1, 2, ...``, up to
    ``max_redraws`` times; a garment that never crumples below it is a :class:`ValueError`
    naming it."""
    starts = [tuple(s) for s in starts]
    positions, coverage = _crumple(env, starts, batch_size)
    redrawn = 0
    for attempt in range(1, max_redraws + 1):
        high = [] if below is None else [i for i, c in enumerate(coverage) if c >= below]
        if not high:
            break
        redrawn += len(high)
        retry = [(starts[i][0], starts[i][1] + attempt * REDRAW_SEED_STRIDE) for i in high]
        new_positions, new_coverage = _crumple(env, retry, batch_size)
        for i, start, p, c in zip(high, retry, new_positions, new_coverage):
            starts[i], positions[i], coverage[i] = start, p, c
    else:
        if below is not None and (coverage >= below).any():
            name = starts[int(np.argmax(coverage >= below))][0]
            raise ValueError(f"garment {getattr(name, 'name', name)}: {max_redraws + 1} crumples all left coverage at or above "
                             f"{below}; a trial from there would start smooth (check the garment: an open front, a tiny mesh)")
    return CrumpledStarts(starts, positions, coverage, redrawn)


def rollout(env: GarmentEnv, policy, starts: Sequence[tuple], max_actions: int, batch_size: int = 8,
            on_trial=None, positions: Sequence[np.ndarray] | None = None) -> list[list[float]]:
    """Coverage trajectories (before the first action, then after each action until Done or
    ``max_actions``), one per start. ``policy`` is a :class:`fcbv.policy.base.Policy`
    (``reset(env)``, ``act(observations) -> list[Action]``);
    ``on_trial(k)`` is called as trials finish (progress bars); ``positions`` (one per start,
    :func:`start_positions`) start the trials from those states instead of crumpling them.
    :func:`rollout_with_log` also returns what each action did."""
    return rollout_with_log(env, policy, starts, max_actions, batch_size, on_trial, positions)[0]


def rollout_with_log(env: GarmentEnv, policy, starts: Sequence[tuple], max_actions: int, batch_size: int = 8,
                     on_trial=None, positions: Sequence[np.ndarray] | None = None) -> tuple[list[list[float]], list[list[dict]]]:
    """:func:`rollout`'s coverage trajectories and, per start, the records
    (:func:`fcbv.eval.diagnostics.action_record`) of the actions it executed, Done included:
    a trajectory holds one coverage more than its trial has non-Done records."""
    if positions is not None and len(positions) != len(starts):
        raise ValueError(f"got {len(starts)} starts but {len(positions)} start states")
    trajectories: list[list[float]] = []
    action_log: list[list[dict]] = []
    for first in range(0, len(starts), batch_size):
        chunk = starts[first : first + batch_size]
        given = None if positions is None else positions[first : first + batch_size]
        observations = env.reset([g for g, _ in chunk], seed=[s for _, s in chunk], positions=given)
        coverage = [[float(c)] for c in env.coverage]
        log: list[list[dict]] = [[] for _ in chunk]
        for step in run_steps(env, policy, observations, max_actions):
            for b in np.flatnonzero(step.active):
                log[b].append(action_record(step.infos[b], float(step.coverage_after[b])))
            for b in np.flatnonzero(step.active & ~env.done):
                coverage[b].append(float(step.coverage_after[b]))
        trajectories += coverage
        action_log += log
        if on_trial is not None:
            on_trial(len(trajectories))
    return trajectories, action_log
