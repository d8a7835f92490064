"""The one interface every policy that runs in the simulator implements, the one rollout loop
that runs it, and the seeded draws that make a policy's randomness a function of its episode
and observation alone.

A :class:`Policy` acts on a batch of ``B`` environments:

>>> policy.reset(env)                        # the batch's episodes (re)start: after env.reset
>>> actions = policy.act(observations)       # B observations -> B actions
>>> for step in run_steps(env, policy, env.reset(garments, seed=seeds), max_steps): ...

:func:`run_steps` calls ``reset(env)`` before a rollout's first action and ``act(observations)``
at every step; collection, evaluation, deformation pools, the online training source and
``fcbv demo`` all roll out through it.

Why the environment comes with ``reset`` and not with every ``act``: most policies decide from
the observations alone (FCBV-Net and Sim-SF through :class:`~fcbv.policy.select.SelectingPolicy`,
whose ``reset`` forgets nothing), so ``act`` takes only what a robot would see. The environment
is handed over once per rollout, and only the policies that read it keep it
(:class:`PrivilegedPolicy`): the oracle (simulator state, landmarks, coverage), UGM-PolicyTransfer
(the environment's settings, for its flat template) and random actions and ε-mixtures, whose
seeded draws (:func:`episode_rng`) read the environment's crumple seeds ``env.seeds`` ``(B,)``
and step counts ``env.steps`` ``(B,)`` at every call. Reading those from the kept environment,
rather than counting steps in the policy, keeps every draw a function of the environment's own
state: a rollout continued without a reset (a chained deformation pool) or an episode replayed
before a re-label draws what the environment's step count says.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator, Protocol, Sequence

import numpy as np

from fcbv.policy.select import observation_rng
from fcbv.sim.camera import Observation
from fcbv.sim.env import GarmentEnv
from fcbv.vocabulary import Action


class Policy(Protocol):
    """A policy over the ``B`` environments of a batch.

    Attributes:
        name: Labels it in tables and datasets.
        source: What a transition it collects is labelled as (``annotated`` for the oracle,
            ``self_supervised`` otherwise).

    ``reset(env)`` is called once the batch's episodes start, before the first ``act``
    (:func:`run_steps` does): a policy that reads the environment keeps it
    (:class:`PrivilegedPolicy`), one with episode memory forgets it, the others ignore it.
    ``act(observations)`` returns one :class:`~fcbv.vocabulary.Action` per observation, in the
    environments' order.
    """

    name: str
    source: str

    def reset(self, env: GarmentEnv) -> None: ...

    def act(self, observations: Sequence[Observation]) -> list[Action]: ...


class PrivilegedPolicy:
    """Base of a policy that reads the environment it acts in: :meth:`reset` keeps it as
    :attr:`env` (the oracle, UGM-PolicyTransfer, random actions and ε-mixtures).

    The kept environment is not pickled: a policy sent to a worker process acts in that
    worker's environment once reset there.
    """

    name: str
    source: str
    _env: GarmentEnv | None = None

    def reset(self, env: GarmentEnv) -> None:
        """Act in ``env`` from now on (its episodes have just been reset)."""
        self._env = env

    @property
    def env(self) -> GarmentEnv:
        """The environment of the last :meth:`reset`."""
        if self._env is None:
            raise RuntimeError(f"{type(self).__name__} reads the environment it acts in: call reset(env) before act "
                               "(run_steps does)")
        return self._env

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_env", None)
        return state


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
    """The one loop every rollout runs (collection, evaluation, deformation pools, the online
    training source, the demo): ``policy.reset(env)``, then ``policy.act(observations)`` on the
    observations of a reset ``env`` until every environment is done (an episode ends with its
    Done, which is a step too) or ``max_steps`` steps; one :class:`Step` per executed step.
    ``on_frame`` is ``env.step``'s hook, run after every simulated frame (the demo's video);
    without it ``env.step`` is called with the actions alone."""
    policy.reset(env)
    for index in range(max_steps):
        if env.done.all():
            return
        active = ~env.done
        actions = policy.act(observations)
        before = env.coverage.copy()
        next_observations, rewards, after, infos = env.step(actions) if on_frame is None else env.step(actions, on_frame=on_frame)
        yield Step(index, active, observations, actions, before, np.asarray(rewards), np.asarray(after), infos,
                   next_observations)
        observations = next_observations
