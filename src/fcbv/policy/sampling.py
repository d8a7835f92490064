"""The farthest-point samples an exported scores graph takes, drawn in numpy
(:mod:`fcbv.models.numpy_fps`, identical to :func:`fcbv.models.ops.farthest_point_sample`), so
an exported graph fed these indices sees what the torch model samples itself."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from fcbv.models.numpy_fps import farthest_point_sample, level_samples

__all__ = ["farthest_point_sample", "graph_samples", "level_names", "level_samples"]


def level_names(feature_samples: Sequence[int], decoder_samples: Sequence[int]) -> list[str]:
    """The name of every level's samples in :func:`graph_samples`' order: ``feature_level_k``,
    then ``decoder_level_k`` (an exported graph's inputs)."""
    return [f"feature_level_{k}" for k in range(len(feature_samples))] + [f"decoder_level_{k}" for k in range(len(decoder_samples))]


def graph_samples(points: np.ndarray, feature_samples: Sequence[int], decoder_samples: Sequence[int]) -> list[np.ndarray]:
    """The samples an exported scores graph takes: F_feat's levels, then the value decoder's,
    from the centred clouds (both networks centre theirs), shared levels sampled once.
    ``points`` ``(B, N, 3)``."""
    pos = (points - points.mean(axis=1, keepdims=True)).astype(np.float32)
    known: dict = {}
    return level_samples(pos, feature_samples, known) + level_samples(pos, decoder_samples, known)
