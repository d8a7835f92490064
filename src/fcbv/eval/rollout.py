"""Seeded rollouts: every policy starts from the same crumpled states.

Trial ``k`` of a condition is garment ``garments[k % len(garments)]`` crumpled with seed
``seed * 1000 + k``, so methods compared on one seed see identical starts. Trials run in
batches of environments; each stops on Done or after ``max_actions``.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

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
    ``on_trial(k)`` is called as trials finish (progress bars)."""
    out: list[list[float]] = []
    for first in range(0, len(starts), batch_size):
        chunk = starts[first : first + batch_size]
        observations = env.reset([g for g, _ in chunk], seed=[s for _, s in chunk])
        coverage = [[float(c)] for c in env.coverage]
        for _ in range(max_actions):
            if env.done.all():
                break
            active = ~env.done
            actions = policy.act(env, observations)
            observations, _, after, _ = env.step(actions)
            for b in np.flatnonzero(active & ~env.done):
                coverage[b].append(float(after[b]))
        out += coverage
        if on_trial is not None:
            on_trial(len(out))
    return out
