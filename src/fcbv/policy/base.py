"""The one interface every policy that runs in the simulator implements, and the seeded draws
that make a policy's randomness a function of its episode and observation alone."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator, Protocol, Sequence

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


@dataclass(frozen=True)
class Step:
    """One executed step of every environment of a batch (:func:`run_steps`).

    Attributes:
        index: The step's number, from 0.
        active: ``(B,)`` bool: environments that had not ended before this step (an ended one's
            action is ignored by ``env.step``).
        observations: What the policy acted on, one per environment.
        actions: The policy's actions.
        coverage_before, rewards, coverage_after: ``(B,)`` arrays.
        infos: ``env.step``'s per-environment info dicts.
        next_observations: What the environments show after the step.
    """

    index: int
    active: np.ndarray
    observations: Sequence[Observation]
    actions: Sequence[Action]
    coverage_before: np.ndarray
    rewards: np.ndarray
    coverage_after: np.ndarray
    infos: Sequence[dict]
    next_observations: Sequence[Observation]


def run_steps(env: GarmentEnv, policy: Policy, observations: Sequence[Observation], max_steps: int,
              on_frame: Callable[[GarmentEnv], None] | None = None) -> Iterator[Step]:
    """The one loop every rollout runs (collection, evaluation, deformation pools, the demo):
    ``policy`` acts on the observations of a reset ``env`` until every environment is done (an
    episode ends with its Done, which is a step too) or ``max_steps`` steps; one :class:`Step`
    per executed step. ``on_frame`` is ``env.step``'s hook, run after every simulated frame
    (the demo's video); without it ``env.step`` is called with the actions alone."""
    for index in range(max_steps):
        if env.done.all():
            return
        active = ~env.done
        actions = policy.act(env, observations)
        before = env.coverage.copy()
        next_observations, rewards, after, infos = env.step(actions) if on_frame is None else env.step(actions, on_frame=on_frame)
        yield Step(index, active, observations, actions, before, np.asarray(rewards), np.asarray(after), infos,
                   next_observations)
        observations = next_observations
