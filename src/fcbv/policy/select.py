"""Candidate sampling, pair scoring and the argmax, in numpy only (no torch import), shared by
the torch and ONNX Runtime policies of FCBV-Net and by the image policy of the Sim-SF baseline."""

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


def choose_candidates(q: np.ndarray, config: PolicyConfig, rng: np.random.Generator, valid: np.ndarray | None = None) -> np.ndarray:
    """Indices of candidate locations from a Q map ``(N,)``: the top-k, or k sampled without
    replacement with probabilities softmax(Q / temperature); only where ``valid`` ``(N,)`` (a
    garment mask) is true when it is given and not empty."""
    index = np.arange(len(q)) if valid is None or not valid.any() else np.flatnonzero(valid)
    q = q[index]
    k = min(config.candidates, len(q))
    if config.sampling == "topk":
        return index[np.argsort(-q, kind="stable")[:k]]
    logits = (q - q.max()) / config.temperature
    p = np.exp(logits)
    return index[rng.choice(len(q), size=k, replace=False, p=p / p.sum())]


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


def select_action(logits: np.ndarray, q: np.ndarray, descriptors: np.ndarray, pixels: np.ndarray, backend: ScoringBackend,
                  config: PolicyConfig, rng: np.random.Generator, valid: np.ndarray | None = None) -> dict:
    """The most likely primitive and, unless Done, its best candidate pair over ``N`` locations
    (points or pixels).

    Args:
        logits: ``(4,)`` primitive logits.
        q: ``(4, N)`` per-head Q; ``descriptors``: ``(4, N, 11)``; ``pixels``: ``(N, 2)``.
        valid: Optional ``(N,)`` bool: where candidates may lie.

    Returns:
        ``primitive``, ``probabilities``, ``value`` (``None`` for Done), ``index`` ``(i, j)`` of
        the pair's locations (``(-1, -1)`` for Done) and placeholders ``p1``/``p2`` (pixels) and
        ``p1_xyz``/``p2_xyz`` that the caller fills.
    """
    logits = np.asarray(logits, dtype=np.float64)
    probabilities = np.exp(logits - logits.max())
    probabilities /= probabilities.sum()
    primitive = PRIMITIVE_NAMES[int(np.argmax(logits))]
    decision = {"primitive": primitive, "probabilities": probabilities.tolist(), "value": None,
                "p1": (0.0, 0.0), "p2": (0.0, 0.0), "p1_xyz": None, "p2_xyz": None, "index": (-1, -1)}
    if primitive != "done":
        heads = PAIR_HEADS[primitive]
        first = choose_candidates(q[heads[0]], config, rng, valid)
        second = choose_candidates(q[heads[1]], config, rng, valid)
        i, j, value = best_pair(first, second, descriptors, pixels, heads, backend, config.min_separation)
        decision.update(index=(i, j), value=value)
    return decision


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
            decision = select_action(scores["logits"][b], scores["q"][b], scores["descriptors"][b], pixels[b], self.backend,
                                     self.config, self.rng)
            if decision["primitive"] != "done":
                i, j = decision["index"]
                decision.update(p1=tuple(map(float, pixels[b][i])), p2=tuple(map(float, pixels[b][j])),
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


class ImageScoringBackend(Protocol):
    """What an image back end (Sim-SF) computes for a batch of observations."""

    def scores_images(self, rgb: np.ndarray, depth: np.ndarray, mask: np.ndarray) -> dict[str, np.ndarray]:
        """``rgb (B, S, S, 3)`` uint8, ``depth (B, S, S)`` metres, ``mask (B, S, S)`` bool ->
        ``logits (B, 4)``, per pixel (``N = S * S``, row-major) ``q (B, 4, N)`` and ``descriptors
        (B, 4, N, 11)``."""

    def pair_values(self, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        """Descriptor pairs ``(P, 11)``, ``(P, 11)`` -> NN_Q values ``(P,)``."""


def pixel_centres(size: int) -> np.ndarray:
    """``(S * S, 2)`` continuous ``(u, v)`` of the pixel centres, row-major (as
    :func:`fcbv.models.sim_sf.pixel_centres`)."""
    v, u = np.meshgrid(np.arange(size, dtype=np.float32) + 0.5, np.arange(size, dtype=np.float32) + 0.5, indexing="ij")
    return np.stack([u.ravel(), v.ravel()], axis=-1)


class ImageSelectingPolicy(SelectingPolicy):
    """``act(observation) -> Action`` for a network that scores the observation's images pixel by
    pixel (Sim-SF): the same primitive choice, candidates and NN_Q argmax as
    :class:`SelectingPolicy`, candidates only on the garment mask's pixels. A chosen pixel's 3D
    point is the observed cloud's point nearest to it on the image (the cloud is the
    observation's ray hits, so this is the surface the pixel sees).

    Args:
        backend: Scores images (:class:`ImageScoringBackend`).
        config: Candidate and pair settings (``num_points`` is not used: images are whole).
    """

    name = "sim-sf"

    def decide(self, observations: Sequence) -> list[dict]:
        """As :meth:`SelectingPolicy.decide`; ``index`` holds flat pixel indices ``v * S + u``."""
        rgb, depth, mask = (np.stack([np.asarray(getattr(o, key)) for o in observations]) for key in ("rgb", "depth", "mask"))
        if rgb.ndim != 4 or rgb.shape[1] != rgb.shape[2] or rgb.shape[-1] != 3:
            raise ValueError(f"observation images must be square (S, S, 3) RGB, got {rgb.shape[1:]}")
        mask = mask.astype(bool)
        scores = self.backend.scores_images(rgb, depth, mask)
        pixels = pixel_centres(rgb.shape[1])
        out = []
        for b, obs in enumerate(observations):
            decision = select_action(scores["logits"][b], scores["q"][b], scores["descriptors"][b], pixels, self.backend,
                                     self.config, self.rng, mask[b].ravel())
            if decision["primitive"] != "done":
                cloud_pixels, points = np.asarray(obs.pixels, np.float32), np.asarray(obs.points, np.float32)
                for key, flat in zip(("p1", "p2"), decision["index"]):
                    nearest = int(np.argmin(np.square(cloud_pixels - pixels[flat]).sum(-1)))
                    decision[key] = tuple(map(float, pixels[flat]))
                    decision[f"{key}_xyz"] = tuple(map(float, points[nearest]))
            out.append(decision)
        return out
