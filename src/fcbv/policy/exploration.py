"""Exploration: random valid actions, and a policy mixed with them (ε-greedy), both drawn
from :func:`fcbv.policy.base.episode_rng` so a resumed or parallel collection draws the same."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from fcbv.policy.base import Policy, PrivilegedPolicy, episode_rng
from fcbv.policy.select import farthest_pair
from fcbv.sim.camera import Observation
from fcbv.sim.env import GarmentEnv
from fcbv.vocabulary import Action, Primitive


@dataclass
class RandomPolicyConfig:
    """Random valid actions; our choices."""

    primitive_weights: tuple[float, float, float, float] = (0.4, 0.3, 0.3, 0.0)  # fling, drag, pick_place, done


class RandomPolicy(PrivilegedPolicy):
    """A random primitive with two random pixels of the garment mask (PickPlace places at a
    random pixel of the image), drawn from :func:`episode_rng`: it keeps the environment of
    :meth:`reset` for its crumple seeds and step counts, and reads nothing else of it."""

    name = "random"
    source = "self_supervised"
    salt = 7

    def __init__(self, seed: int = 0, config: RandomPolicyConfig | None = None) -> None:
        self.seed, self.config = seed, config or RandomPolicyConfig()

    def act(self, observations: Sequence[Observation]) -> list[Action]:
        return [self.action(b, obs) for b, obs in enumerate(observations)]

    def action(self, index: int, obs: Observation) -> Action:
        """The random action of environment ``index``, whose observation is ``obs``."""
        rng = episode_rng(self.seed, self.salt, self.env, index, obs.points)
        weights = np.asarray(self.config.primitive_weights, dtype=np.float64)
        rows, cols = np.nonzero(obs.mask)
        pick = rng.integers(len(rows), size=2)
        p1, p2 = [(cols[i] + rng.random(), rows[i] + rng.random()) for i in pick]
        primitive = list(Primitive)[rng.choice(len(weights), p=weights / weights.sum())]
        if primitive is Primitive.PICK_PLACE:
            p2 = tuple(rng.uniform(0.0, obs.mask.shape[1] - 1e-3, 2))
        return Action(primitive, p1, p2)


class EpsilonMixture(PrivilegedPolicy):
    """With probability ``epsilon`` per environment a random action, else the base policy's;
    the coin is drawn from :func:`episode_rng`, like the random action. :meth:`reset` resets
    the base policy and the random one with it."""

    source = "self_supervised"
    salt = 11

    def __init__(self, base: Policy, epsilon: float, seed: int = 0) -> None:
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"epsilon must lie in [0, 1], got {epsilon}")
        self.base, self.epsilon, self.seed = base, epsilon, seed
        self.random = RandomPolicy(seed)
        self.name = f"{base.name}+eps{epsilon:g}"

    def reset(self, env: GarmentEnv) -> None:
        super().reset(env)
        self.base.reset(env)
        self.random.reset(env)

    def act(self, observations: Sequence[Observation]) -> list[Action]:
        base = self.base.act(observations)
        return [self.random.action(b, obs) if self._explores(b, obs) else action
                for b, (action, obs) in enumerate(zip(base, observations))]

    def _explores(self, index: int, obs: Observation) -> bool:
        return bool(episode_rng(self.seed, self.salt, self.env, index, obs.points).random() < self.epsilon)


def alternative_actions(obs: Observation, action: Action, count: int, rng: np.random.Generator,
                        min_width: float = 0.0) -> list[Action]:
    """``count`` other actions of ``action``'s primitive in the state of ``obs``: the
    counterfactuals a branching collection simulates beside the action it takes.

    A Fling or Drag takes a uniform observed point and a uniform one of the points at least
    ``min_width`` metres from it in 3D (the observation's two farthest-apart points where the
    first has no such partner), a PickPlace picks an observed point and places at a uniform pixel of the
    image (as :class:`RandomPolicy`). Done has no alternatives (an empty list).

    Args:
        obs: The observation of the state (its ``points`` ``(N, 3)`` and their ``pixels`` ``(N, 2)``).
        action: The action taken there.
        count: How many alternatives.
        rng: Draws them.
        min_width: Metres between the two grippers of a Fling or Drag.
    """
    if count < 0:
        raise ValueError(f"count must be >= 0, got {count}")
    primitive = Primitive(action.primitive)
    if primitive is Primitive.DONE or count == 0:
        return []
    points, pixels = np.asarray(obs.points, np.float64), np.asarray(obs.pixels, np.float64)
    if len(points) < 2:
        raise ValueError(f"an alternative {primitive.value} needs two observed points, the observation has {len(points)}")
    size = np.asarray(obs.mask).shape[-1] if primitive is Primitive.PICK_PLACE else None
    out = []
    for _ in range(count):
        if primitive is Primitive.PICK_PLACE:
            pick = pixels[rng.integers(len(points))]
            out.append(Action(primitive, tuple(map(float, pick)), tuple(map(float, rng.uniform(0.0, size - 1e-3, 2)))))
            continue
        first = int(rng.integers(len(points)))
        far = np.flatnonzero(np.square(points - points[first]).sum(axis=1) >= min_width * min_width)
        far = far[far != first]
        if len(far) == 0:
            a, b = farthest_pair(points)
            out.append(Action(primitive, tuple(map(float, pixels[a])), tuple(map(float, pixels[b]))))
            continue
        second = int(far[rng.integers(len(far))])
        out.append(Action(primitive, tuple(map(float, pixels[first])), tuple(map(float, pixels[second]))))
    return out
