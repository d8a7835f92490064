"""Farthest point sampling in numpy, identical to :func:`fcbv.models.ops.farthest_point_sample`
(start at point 0, first index on ties, float32): the same indices for the same coordinates,
several times faster for one cloud on a CPU and with no torch. An exported graph is fed these
indices (:mod:`fcbv.policy.sampling`), and training's sampling plans (:mod:`fcbv.models.plans`)
are drawn with them."""

from __future__ import annotations

from typing import Sequence

import numpy as np


def farthest_point_sample(pos: np.ndarray, num_samples: int) -> np.ndarray:
    """``(B, N, 3)`` float32 -> ``(B, S)`` int64."""
    pos = np.asarray(pos, dtype=np.float32)
    batch, count, _ = pos.shape
    if not 0 < num_samples <= count:
        raise ValueError(f"cannot sample {num_samples} of {count} points")
    chosen = np.zeros((batch, num_samples), dtype=np.int64)
    nearest = np.full((batch, count), np.inf, dtype=np.float32)
    last = np.zeros(batch, dtype=np.int64)
    rows = np.arange(batch)
    axes = [np.ascontiguousarray(pos[..., k]) for k in range(3)]
    d, t = np.empty((batch, count), np.float32), np.empty((batch, count), np.float32)
    for i in range(1, num_samples):
        # (x - x0)^2 + (y - y0)^2 + (z - z0)^2 summed in torch's order, without temporaries
        np.subtract(axes[0], axes[0][rows, last][:, None], out=d)
        np.multiply(d, d, out=d)
        for a in axes[1:]:
            np.subtract(a, a[rows, last][:, None], out=t)
            np.multiply(t, t, out=t)
            np.add(d, t, out=d)
        np.minimum(nearest, d, out=nearest)
        last = nearest.argmax(axis=1)
        chosen[:, i] = last
    return chosen


def level_samples(pos: np.ndarray, samples: Sequence[int], known: dict | None = None) -> list[np.ndarray]:
    """Sample indices of successive set-abstraction levels, each level sampling the previous
    level's centres (as :meth:`fcbv.models.pointnet2.PointNet2.sample_indices`). ``known`` caches
    levels by their sample-count prefix, so two networks with the same first levels (F_feat and
    the value decoder) sample them once."""
    known = {} if known is None else known
    out = []
    rows = np.arange(len(pos))[:, None]
    for level, s in enumerate(samples):
        key = tuple(samples[: level + 1])
        if key not in known:
            known[key] = farthest_point_sample(pos, min(s, pos.shape[1]))
        index = known[key]
        out.append(index)
        pos = pos[rows, index]
    return out
