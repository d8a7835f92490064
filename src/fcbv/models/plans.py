"""Sampling plans: the farthest-point samples of every set-abstraction level of a network,
drawn where a training item is built (the DataLoader workers, in parallel on the CPU) instead
of inside the training step, where farthest-point sampling is a loop of one small step per
point it draws (docs/benchmarks.md, "Where a step goes").

A plan depends only on the geometry of the cloud a network reads, in the frame it reads it in
(:func:`~fcbv.models.ops.centred_frame`), and on the sample counts of its levels. The model
says what its networks read (:meth:`fcbv.models.fcbv_net.FCBVNet.sampling_plan`), the
DataModule draws the plan of every item (:meth:`SamplingPlan.item`, after the item's
augmentation, from exactly the clouds the networks will see), default collation stacks it, and
the model passes it on to its networks (``feature_samples``, ``decoder_samples``); a batch
without one (any other caller) is sampled by the model as before.

The plan is the model's own sampling, not an approximation of it: the clouds are framed by the
same torch code and sampled by :func:`fcbv.models.numpy_fps.farthest_point_sample`, a numpy FPS
that returns torch's indices for the same float32 coordinates (start at point 0, the first
index on ties), much faster than torch's for one cloud on a CPU. On a GPU the model frames the
batch on the device, whose float rounding may differ in the last bit: the indices can then
differ only where two candidates lie equally far to float precision (a tie either way).

Why after the augmentation (which runs in the workers too, in
:func:`fcbv.data.datamodule.transition_item`) and not once per stored transition: a turn about z
and the mirrors are isometries, so FPS of the turned cloud picks the same indices (ties aside),
but the scale augmentation scales x and y only (:func:`fcbv.data.augment.transform_points`: z,
the height above the table, is unchanged), which can change which point is farthest; and the
random subsampling to ``num_points`` is drawn afresh every epoch. A plan is therefore drawn per
item and epoch, from the cloud as augmented (``tests/test_sampling_plans.py`` checks both the
invariance and the counter-example).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
import torch
from torch import Tensor

from fcbv.models.numpy_fps import level_samples
from fcbv.models.ops import centred_frame

#: The item clouds a network can read: the augmented one, or the one before the augmentation.
CLOUDS: tuple[str, ...] = ("points", "feature_points")


@dataclass(frozen=True)
class NetworkPlan:
    """How one PointNet++ samples its levels.

    Args:
        cloud: The item's cloud it reads (one of :data:`CLOUDS`; ``feature_points`` falls back
            to ``points`` in an item without it, as :meth:`FCBVNet.forward_batch` does).
        samples: The sample count of each set abstraction, finest first (a level keeps
            ``min(samples, points)``).
        principal_frame: It turns the centred cloud into its principal frame first (F_feat's
            ``principal_frame``).
    """

    cloud: str
    samples: tuple[int, ...]
    principal_frame: bool = False

    def __post_init__(self) -> None:
        if self.cloud not in CLOUDS:
            raise ValueError(f"cloud must be one of {CLOUDS}, got {self.cloud!r}")
        object.__setattr__(self, "samples", tuple(int(s) for s in self.samples))


@dataclass(frozen=True)
class SamplingPlan:
    """The networks of a model and how each samples, keyed by the batch key its samples go under
    (``feature_samples``, ``decoder_samples``). Plain data, so it pickles into DataLoader
    workers."""

    networks: Mapping[str, NetworkPlan] = field(default_factory=dict)

    def item(self, clouds: Mapping[str, Tensor]) -> dict[str, list[Tensor]]:
        """The samples of one item: for every network ``[(S_0,), (S_1,), ...]`` int64 indices,
        level ``k``'s into level ``k - 1``'s centres (the cloud's points for ``k = 0``), as
        :meth:`fcbv.models.pointnet2.PointNet2.sample_indices` of the framed cloud gives them.
        Networks that read equal framed clouds share their common levels (sampled once).

        Args:
            clouds: The item's ``points`` ``(N, 3)`` [and ``feature_points`` ``(N, 3)``].
        """
        out: dict[str, list[Tensor]] = {}
        seen: list[tuple[np.ndarray, dict]] = []  # framed clouds and their sampled levels
        for key, network in self.networks.items():
            pos = framed_cloud(clouds.get(network.cloud, clouds["points"]), network.principal_frame)
            known = next((levels for other, levels in seen if np.array_equal(other, pos)), None)
            if known is None:
                known = {}
                seen.append((pos, known))
            out[key] = [torch.from_numpy(index[0]) for index in level_samples(pos[None], network.samples, known)]
        return out


def framed_cloud(points: Tensor, principal: bool = False) -> np.ndarray:
    """One cloud ``(N, 3)`` in its network's frame, by the model's own torch code
    (:func:`~fcbv.models.ops.centred_frame` on a batch of one gives the rows a larger batch
    gives): ``(N, 3)`` float32."""
    with torch.no_grad():
        return centred_frame(points.float()[None], principal)[0].numpy()


def check_samples(name: str, samples: Sequence[Tensor], counts: Sequence[int], batch: int, points: int) -> None:
    """Raise unless ``samples`` are ``len(counts)`` levels of ``(batch, min(count, points))``
    indices, each level sampling the one before (a plan drawn for another network is an error,
    not a silent misuse)."""
    if len(samples) != len(counts):
        raise ValueError(f"{name}: {len(samples)} levels of samples for a network of {len(counts)} set abstractions")
    for level, (index, count) in enumerate(zip(samples, counts)):
        expected = (batch, min(count, points))
        if tuple(index.shape) != expected:
            raise ValueError(f"{name}[{level}]: samples of shape {tuple(index.shape)}, expected {expected}")
        points = expected[1]
