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


def start_positions(env: GarmentEnv, starts: Sequence[tuple], batch_size: int = 8) -> list[np.ndarray]:
    """The crumpled state of each ``(garment, seed)`` start: its particle positions ``(n, 3)``,
    what :meth:`GarmentEnv.reset` takes as ``positions``. Crumpled ``batch_size`` at a time."""
    positions: list[np.ndarray] = []
    for first in range(0, len(starts), batch_size):
        chunk = starts[first : first + batch_size]
        env.reset([g for g, _ in chunk], seed=[s for _, s in chunk])
        positions += env.garment_positions()
    return positions


def rollout(env: GarmentEnv, policy, starts: Sequence[tuple], max_actions: int, batch_size: int = 8,
            on_trial=None, positions: Sequence[np.ndarray] | None = None) -> list[list[float]]:
    """Coverage trajectories (before the first action, then after each action until Done or
    ``max_actions``), one per start. ``policy.act(env, observations) -> list[Action]``;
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
