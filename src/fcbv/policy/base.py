"""The one interface every policy that runs in the simulator implements, and the seeded draws
that make a policy's randomness a function of its episode and observation alone."""

from __future__ import annotations

from typing import Protocol, Sequence

import numpy as np

from fcbv.policy.select import observation_rng
from fcbv.sim.camera import Observation
from fcbv.sim.env import GarmentEnv
from fcbv.vocabulary import Action


class Policy(Protocol):
    """``act(env, observations) -> list[Action]``, one action per environment of ``env``.

    ``name`` labels it in tables and datasets; ``source`` is what a transition it collects is
    labelled as (``annotated`` for the oracle, ``self_supervised`` otherwise). Only privileged
    policies (the oracle, UGM-PolicyTransfer's template) read ``env``; the learned ones act on
    the observations alone (:class:`fcbv.policy.torch_backend.ModelCollectPolicy`).
    """

    name: str
    source: str

    def act(self, env: GarmentEnv, observations: Sequence[Observation]) -> list[Action]: ...


def episode_rng(seed: int, salt: int, env: GarmentEnv, index: int, points: np.ndarray) -> np.random.Generator:
    """The generator of a random draw for environment ``index`` of ``env``, whose observation
    holds ``points``: :func:`fcbv.policy.select.observation_rng` under a seed that packs
    ``seed`` with the environment's crumple seed and step.

    A draw is then a function of its episode, step and observation alone, not of the draws
    before it in this process: a resumed collection, or one with other workers or batches,
    draws what an uninterrupted one does; and two identical observations (flat resets of a
    deformation pool, an action that moved nothing) still draw afresh.
    """
    return observation_rng(_packed(seed, env.seeds[index], env.steps[index]), salt, points)


def _packed(*values: int) -> int:
    """Integers packed into one non-negative integer, 64 bits each (an entropy for SeedSequence)."""
    return sum((int(v) % 2**64) << (64 * i) for i, v in enumerate(values))
