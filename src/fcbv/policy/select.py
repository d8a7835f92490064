"""Candidate sampling, pair scoring and the argmax, in numpy only (no torch import), shared by
the torch and ONNX Runtime policies."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np

#: Primitive names in logit order, and which heads (Fling, Pick, Place, Drag) score p1 and p2.
PRIMITIVE_NAMES: tuple[str, ...] = ("fling", "drag", "pick_place", "done")
HEAD_NAMES: tuple[str, ...] = ("fling", "pick", "place", "drag")
PAIR_HEADS: dict[str, tuple[int, int]] = {"fling": (0, 0), "drag": (3, 3), "pick_place": (1, 2)}


@dataclass
class PolicyConfig:
    """Our choices (the paper says candidates come from the Q maps and the best pair is taken)."""

    candidates: int = 32  # points per head taken from its Q map
    sampling: str = "topk"  # topk | stochastic (sample candidates by softmax(Q / temperature))
    temperature: float = 1.0  # stochastic sampling only
    min_separation: float = 10.0  # pixels between the two points of a same-head pair (two grippers)
    num_points: int | None = None  # resample clouds to this many points (None: as observed)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.sampling not in ("topk", "stochastic"):
            raise ValueError(f"sampling must be 'topk' or 'stochastic', got {self.sampling!r}")
        if self.candidates < 1:
            raise ValueError(f"candidates must be >= 1, got {self.candidates}")


def resample_points(count: int | None, rng: np.random.Generator, *arrays: np.ndarray | None) -> tuple:
    """The per-point ``arrays`` (the first decides the length; ``None`` passes through) at
    ``count`` random points: without replacement when there are enough, else with it; unchanged
    when ``count`` is ``None`` or already met."""
    size = len(arrays[0])
    if count is None or size == count:
        return arrays
    keep = rng.choice(size, count, replace=size < count)
    return tuple(None if a is None else a[keep] for a in arrays)


class ScoringBackend(Protocol):
    """What a back end computes for a batch of clouds of equal size."""

    def scores(self, points: np.ndarray, colors: np.ndarray, pixels: np.ndarray) -> dict[str, np.ndarray]:
        """``(B, N, 3)``, ``(B, N, 3)``, ``(B, N, 2)`` -> ``logits (B, 4)``, ``q (B, 4, N)``,
        ``descriptors (B, 4, N, 11)``."""

    def pair_values(self, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        """Descriptor pairs ``(P, 11)``, ``(P, 11)`` -> NN_Q values ``(P,)``."""


def choose_candidates(q: np.ndarray, config: PolicyConfig, rng: np.random.Generator) -> np.ndarray:
    """Indices of candidate points from a Q map ``(N,)``: the top-k, or k sampled without
    replacement with probabilities softmax(Q / temperature)."""
    k = min(config.candidates, len(q))
    if config.sampling == "topk":
        return np.argsort(-q, kind="stable")[:k]
    logits = (q - q.max()) / config.temperature
    p = np.exp(logits)
    return rng.choice(len(q), size=k, replace=False, p=p / p.sum())


def best_pair(first: np.ndarray, second: np.ndarray, descriptors: np.ndarray, pixels: np.ndarray, heads: tuple[int, int],
              backend: ScoringBackend, min_separation: float) -> tuple[int, int, float]:
    """Score every (first, second) candidate pair with NN_Q; the argmax ``(i, j, value)``.
    Pairs of one head closer than ``min_separation`` pixels (or of one point) are left out."""
    i, j = np.meshgrid(first, second, indexing="ij")
    i, j = i.ravel(), j.ravel()
    values = np.asarray(backend.pair_values(descriptors[heads[0], i], descriptors[heads[1], j]), dtype=np.float64)
    if heads[0] == heads[1]:
        apart = np.linalg.norm(pixels[i] - pixels[j], axis=-1) >= min_separation
        if apart.any():
            values = np.where(apart, values, -np.inf)
    best = int(np.argmax(values))
    return int(i[best]), int(j[best]), float(values[best])


class SelectingPolicy:
    """``act(observation) -> Action`` over any :class:`ScoringBackend`.

    Args:
        backend: Scores clouds (torch model, ONNX Runtime session).
        config: Candidate and pair settings.
    """

    name = "fcbv"
    source = "self_supervised"

    def __init__(self, backend: ScoringBackend, config: PolicyConfig | None = None) -> None:
        self.backend, self.config = backend, config or PolicyConfig()
        self.rng = np.random.default_rng([self.config.seed, 13])

    def decide(self, observations: Sequence) -> list[dict]:
        """Per observation: ``primitive``, ``p1``/``p2`` pixels, ``p1_xyz``/``p2_xyz`` their
        points, ``index`` their point indices, ``value`` (NN_Q logit of the pair; ``None`` for
        Done) and the primitive ``probabilities``."""
        points, colors, pixels = self._inputs(observations)
        scores = self.backend.scores(points, colors, pixels)
        out = []
        for b in range(len(points)):
            logits = np.asarray(scores["logits"][b], dtype=np.float64)
            probabilities = np.exp(logits - logits.max())
            probabilities /= probabilities.sum()
            primitive = PRIMITIVE_NAMES[int(np.argmax(logits))]
            decision = {"primitive": primitive, "probabilities": probabilities.tolist(), "value": None,
                        "p1": (0.0, 0.0), "p2": (0.0, 0.0), "p1_xyz": None, "p2_xyz": None, "index": (-1, -1)}
            if primitive != "done":
                heads = PAIR_HEADS[primitive]
                q, d = scores["q"][b], scores["descriptors"][b]
                first = choose_candidates(q[heads[0]], self.config, self.rng)
                second = choose_candidates(q[heads[1]], self.config, self.rng)
                i, j, value = best_pair(first, second, d, pixels[b], heads, self.backend, self.config.min_separation)
                decision.update(p1=tuple(map(float, pixels[b][i])), p2=tuple(map(float, pixels[b][j])), index=(i, j), value=value,
                                p1_xyz=tuple(map(float, points[b][i])), p2_xyz=tuple(map(float, points[b][j])))
            out.append(decision)
        return out

    def act(self, observation):
        """The action for one observation."""
        return self.act_batch([observation])[0]

    def act_batch(self, observations: Sequence) -> list:
        from fcbv.sim.env import Action

        return [Action(d["primitive"], d["p1"], d["p2"]) for d in self.decide(observations)]

    def _inputs(self, observations: Sequence) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = self.config.num_points
        points, colors, pixels = [], [], []
        for obs in observations:
            p, c, px = (np.asarray(a, np.float32) for a in (obs.points, obs.colors, obs.pixels))
            p, c, px = resample_points(n, self.rng, p, c, px)
            points.append(p), colors.append(c), pixels.append(px)
        if len({len(p) for p in points}) != 1:
            raise ValueError("observations of one batch must have equal point counts; set PolicyConfig.num_points")
        return np.stack(points), np.stack(colors), np.stack(pixels)
