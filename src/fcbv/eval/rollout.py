"""Seeded rollouts: every policy starts from the same crumpled states.

Trial ``k`` of a condition is garment ``garments[k % len(garments)]`` crumpled with seed
``seed * 1000 + k``, so methods compared on one seed see identical starts. Trials run in
batches of environments; each stops on Done or after ``max_actions``. Besides coverage, a
rollout can log what every action did (:func:`rollout_with_log`).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from fcbv.eval.diagnostics import action_record
from fcbv.sim.env import GarmentEnv


def trial_starts(garment_ids: Sequence[int], trials: int, seed: int) -> list[tuple[int, int]]:
    """``(garment_id, crumple_seed)`` of each trial."""
    ids = list(garment_ids)
    if not ids:
        raise ValueError("no garments to evaluate on")
    return [(int(ids[k % len(ids)]), seed * 1000 + k) for k in range(trials)]


def rollout(env: GarmentEnv, policy, starts: Sequence[tuple], max_actions: int, batch_size: int = 8,
            on_trial=None) -> list[list[float]]:
    """Coverage trajectories (before the first action, then after each action until Done or
    ``max_actions``), one per start. ``policy.act(env, observations) -> list[Action]``;
    ``on_trial(k)`` is called as trials finish (progress bars). :func:`rollout_with_log` also
    returns what each action did."""
    return rollout_with_log(env, policy, starts, max_actions, batch_size, on_trial)[0]


def rollout_with_log(env: GarmentEnv, policy, starts: Sequence[tuple], max_actions: int, batch_size: int = 8,
                     on_trial=None) -> tuple[list[list[float]], list[list[dict]]]:
    """:func:`rollout`'s coverage trajectories and, per start, the records
    (:func:`fcbv.eval.diagnostics.action_record`) of the actions it executed, Done included:
    a trajectory holds one coverage more than its trial has non-Done records."""
    trajectories: list[list[float]] = []
    action_log: list[list[dict]] = []
    for first in range(0, len(starts), batch_size):
        chunk = starts[first : first + batch_size]
        observations = env.reset([g for g, _ in chunk], seed=[s for _, s in chunk])
        coverage = [[float(c)] for c in env.coverage]
        log: list[list[dict]] = [[] for _ in chunk]
        for _ in range(max_actions):
            if env.done.all():
                break
            active = ~env.done
            actions = policy.act(env, observations)
            observations, _, after, infos = env.step(actions)
            for b in np.flatnonzero(active):
                log[b].append(action_record(infos[b], float(after[b])))
            for b in np.flatnonzero(active & ~env.done):
                coverage[b].append(float(after[b]))
        trajectories += coverage
        action_log += log
        if on_trial is not None:
            on_trial(len(trajectories))
    return trajectories, action_log
