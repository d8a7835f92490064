"""Point-cloud sampling and grouping in plain torch, on dense batched clouds.

PyG's ``fps``/``radius``/``knn`` need pyg-lib or torch-cluster, neither of which installs here,
so these are written with tensor ops only: they run on CPU and GPU alike and trace into ONNX.
Every cloud of a batch has the same number of points (observations are resampled to N), so
clouds are ``(B, N, 3)`` tensors rather than PyG's flat tensors with a ``batch`` vector;
:func:`flat_edge_index` bridges to PyG's message-passing layers.
"""

from __future__ import annotations

import torch
from torch import Tensor


def farthest_point_sample(pos: Tensor, num_samples: int) -> Tensor:
    """Indices of ``num_samples`` points of each cloud, each the farthest from those before it.

    Starts from point 0 (deterministic, so exported graphs and tests repeat exactly).

    Args:
        pos: ``(B, N, 3)``.
        num_samples: ``S <= N``.

    Returns:
        ``(B, S)`` int64 indices into ``N``.
    """
    batch, count, _ = pos.shape
    if not 0 < num_samples <= count:
        raise ValueError(f"cannot sample {num_samples} of {count} points")
    chosen = torch.zeros(batch, num_samples, dtype=torch.long, device=pos.device)
    nearest = torch.full((batch, count), float("inf"), dtype=pos.dtype, device=pos.device)
    last = torch.zeros(batch, dtype=torch.long, device=pos.device)
    rows = torch.arange(batch, device=pos.device)
    for i in range(1, num_samples):
        d = (pos - pos[rows, last][:, None, :]).square().sum(-1)
        nearest = torch.minimum(nearest, d)
        last = nearest.argmax(dim=1)
        chosen[:, i] = last
    return chosen


def gather_points(values: Tensor, index: Tensor) -> Tensor:
    """``values`` ``(B, N, C)`` at ``index`` ``(B, ...)`` -> ``(B, ..., C)``.

    Rows of the flattened ``(B * N, C)`` values at ``index + b * N`` (``index_select``, ONNX
    ``Gather``) rather than ``torch.gather`` on an index expanded over C, which ONNX exports as
    an ``Expand`` that materialises C int64 per gathered row (and is slower in torch too).
    """
    batch, count, channels = values.shape
    offset = (torch.arange(batch, device=index.device) * count).reshape(batch, *([1] * (index.ndim - 1)))
    rows = values.reshape(batch * count, channels).index_select(0, (index + offset).reshape(-1))
    return rows.reshape(*index.shape, channels)


def squared_distances(a: Tensor, b: Tensor) -> Tensor:
    """``(B, M, 3)``, ``(B, N, 3)`` -> ``(B, M, N)`` squared Euclidean distances (clamped >= 0).

    One batched matrix product of augmented coordinates, ``[-2a, |a|^2, 1] . [b, 1, |b|^2]``,
    so the ``(M, N)`` result is written once instead of by a product, two broadcast sums and a
    difference.
    """
    ones_a, ones_b = a.new_ones(a.shape[:-1] + (1,)), b.new_ones(b.shape[:-1] + (1,))
    left = torch.cat([-2.0 * a, a.square().sum(-1, keepdim=True), ones_a], dim=-1)
    right = torch.cat([b, ones_b, b.square().sum(-1, keepdim=True)], dim=-1)
    return (left @ right.transpose(1, 2)).clamp_min(0.0)


def ball_query(pos: Tensor, centres: Tensor, radius: float, max_neighbours: int) -> Tensor:
    """The up to ``max_neighbours`` nearest points within ``radius`` of each centre (PointNet++'s
    ball query, nearest first); a centre with fewer repeats its nearest, which changes nothing
    under max aggregation. Centres must be points of the cloud, so each has at least itself.

    Args:
        pos: ``(B, N, 3)``.
        centres: ``(B, S, 3)``.

    Returns:
        ``(B, S, K)`` indices into ``N``, ``K = min(max_neighbours, N)``.
    """
    index, dist = knn(pos, centres, max_neighbours)
    return torch.where(dist <= radius * radius, index, index[..., :1].expand_as(index))


def knn(pos: Tensor, query: Tensor, k: int) -> tuple[Tensor, Tensor]:
    """The ``k`` nearest points of ``pos`` ``(B, N, 3)`` to each of ``query`` ``(B, M, 3)``:
    indices ``(B, M, k)`` and squared distances ``(B, M, k)``, nearest first."""
    d = squared_distances(query, pos)
    dist, index = torch.topk(d, min(k, pos.shape[1]), dim=-1, largest=False)
    return index, dist


def knn_interpolate(x: Tensor, pos: Tensor, query: Tensor, k: int = 3) -> Tensor:
    """Features ``x`` ``(B, S, C)`` at ``pos`` ``(B, S, 3)`` carried to ``query`` ``(B, N, 3)`` by
    inverse-squared-distance weights over the ``k`` nearest (PointNet++ feature propagation)."""
    index, dist = knn(pos, query, k)
    weight = 1.0 / dist.clamp_min(1e-16)
    weight = weight / weight.sum(-1, keepdim=True)
    return (gather_points(x, index) * weight[..., None]).sum(-2)


def flat_edge_index(neighbours: Tensor, num_source: int) -> Tensor:
    """PyG ``edge_index`` ``(2, B*S*K)`` from dense neighbour indices ``(B, S, K)``: sources are
    flat indices ``b * num_source + j`` into the batch's points, targets ``b * S + s`` into its
    centres."""
    batch, centres, k = neighbours.shape
    offset = torch.arange(batch, device=neighbours.device)[:, None, None]
    source = (neighbours + offset * num_source).reshape(-1)
    target = (torch.arange(centres, device=neighbours.device)[None, :, None] + offset * centres).expand(-1, -1, k).reshape(-1)
    return torch.stack([source, target])


def project_to_image(values: Tensor, pixels: Tensor, size: int) -> tuple[Tensor, Tensor]:
    """Per-point values splatted onto the image plane, the max where several points share a
    pixel.

    Args:
        values: ``(B, N)``.
        pixels: ``(B, N, 2)`` continuous ``(u, v)``; pixel ``(i, j)`` spans ``[j, j+1) x [i, i+1)``.
        size: Image side ``S``.

    Returns:
        ``image`` ``(B, S, S)`` (``-inf`` where no point lands) and ``covered`` ``(B, S, S)`` bool.
        Points outside the image (an augmentation can move them there) are left out.
    """
    batch = values.shape[0]
    inside = ((pixels >= 0) & (pixels < size)).all(-1)
    cell = pixels.floor().long().clamp(0, size - 1)
    flat = cell[..., 1] * size + cell[..., 0]
    image = values.new_full((batch, size * size), float("-inf"))
    image = image.scatter_reduce(1, flat, values.masked_fill(~inside, float("-inf")), reduce="amax", include_self=True)
    hits = values.new_zeros(batch, size * size).scatter_reduce(1, flat, inside.to(values.dtype), reduce="amax", include_self=True)
    return image.reshape(batch, size, size), hits.reshape(batch, size, size) > 0


def centred_frame(points: Tensor, principal: bool = False) -> Tensor:
    """A cloud in the frame fcbv's PointNet++ networks read it in: moved to its mean and, with
    ``principal``, turned about z into its xy principal axes (:func:`principal_turn`). The one
    place this frame is computed, so that a sampling plan drawn outside the model
    (:mod:`fcbv.models.plans`) sees the same float32 coordinates as the model.

    Shapes:
        ``points (B, N, 3)`` -> ``(B, N, 3)``.
    """
    pos = points - points.mean(dim=1, keepdim=True)
    if principal:
        pos = pos @ principal_turn(pos).transpose(1, 2)
    return pos


def principal_turn(pos: Tensor, eps: float = 1e-12) -> Tensor:
    """Rotations about z that take each cloud's xy principal axes onto x (major) and y (minor).

    The frame turns with the cloud, so ``pos @ R.T`` does not depend on how the cloud was turned
    about the table's normal. An axis' sign is fixed by the third moment of the points along it:
    of the two axes, the one with the larger normalised skew picks between the frame and the frame
    turned by pi (never a mirror). Closed form, no eigensolver or atan2, so it exports to ONNX.

    Args:
        pos: ``(B, N, 3)`` clouds centred on their mean.
        eps: Guard for isotropic clouds (whose frame is then arbitrary).

    Returns:
        ``(B, 3, 3)`` rotation matrices.
    """
    x, y = pos[..., 0], pos[..., 1]
    cxx, cyy, cxy = x.square().mean(-1), y.square().mean(-1), (x * y).mean(-1)
    spread = ((cxx - cyy).square() + 4 * cxy.square()).sqrt().clamp_min(eps)
    cos_2a, sin_2a = (cxx - cyy) / spread, 2 * cxy / spread
    cos_a = ((1 + cos_2a) / 2).clamp_min(0).sqrt()
    sin_a = ((1 - cos_2a) / 2).clamp_min(0).sqrt() * torch.where(sin_2a < 0, -1.0, 1.0)
    major = cos_a[:, None] * x + sin_a[:, None] * y
    minor = cos_a[:, None] * y - sin_a[:, None] * x
    skew_major = major.pow(3).mean(-1) / major.square().mean(-1).clamp_min(eps).pow(1.5)
    skew_minor = minor.pow(3).mean(-1) / minor.square().mean(-1).clamp_min(eps).pow(1.5)
    skew = torch.where(skew_major.abs() >= skew_minor.abs(), skew_major, skew_minor)
    sign = torch.where(skew < 0, -1.0, 1.0)
    cos_a, sin_a = sign * cos_a, sign * sin_a
    zero, one = torch.zeros_like(cos_a), torch.ones_like(cos_a)
    return torch.stack([torch.stack([cos_a, sin_a, zero], -1), torch.stack([-sin_a, cos_a, zero], -1),
                        torch.stack([zero, zero, one], -1)], -2)
