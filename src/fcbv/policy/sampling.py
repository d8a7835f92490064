"""Farthest point sampling in numpy, identical to :func:`fcbv.models.ops.farthest_point_sample`
(start at point 0, first index on ties, float32), so an exported graph fed these indices sees
what the torch model samples itself."""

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
    for i in range(1, num_samples):
        d = np.square(pos - pos[rows, last][:, None, :]).sum(-1, dtype=np.float32)
        nearest = np.minimum(nearest, d)
        last = nearest.argmax(axis=1)
        chosen[:, i] = last
    return chosen


def level_samples(pos: np.ndarray, samples: Sequence[int]) -> list[np.ndarray]:
    """Sample indices of successive set-abstraction levels, each level sampling the previous
    level's centres (as :meth:`fcbv.models.pointnet2.PointNet2.sample_indices`)."""
    out = []
    rows = np.arange(len(pos))[:, None]
    for s in samples:
        index = farthest_point_sample(pos, min(s, pos.shape[1]))
        out.append(index)
        pos = pos[rows, index]
    return out
