"""PointNet++ pieces on dense batched clouds, built on PyG's :class:`PointNetConv`.

Set abstraction samples centres (farthest point sampling), groups their neighbours (ball query)
and runs PointNetConv (an MLP on ``[x_j, pos_j - pos_i]``, max over neighbours); global set
abstraction pools a whole cloud into one vector; feature propagation carries coarse features
back to finer points (inverse-distance kNN interpolation) and mixes them with the skip features.
:class:`PointNet2` composes them into the segmentation network that F_feat, FCBV-Net's value
decoder and the UGM baseline share.

Shapes: clouds are ``(B, N, 3)``, features ``(B, N, C)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch_geometric.nn import MLP, PointNetConv

from fcbv.models.ops import ball_query, farthest_point_sample, flat_edge_index, gather_points, knn_interpolate


@dataclass
class SetAbstractionConfig:
    samples: int  # centres kept
    radius: float  # m
    neighbours: int  # at most this many points per centre
    mlp: list[int]  # hidden and output widths of the PointNetConv MLP


@dataclass
class PropagationConfig:
    k: int  # nearest coarse points interpolated
    mlp: list[int]


@dataclass
class PointNet2Config:
    """The segmentation network: SA levels, an optional global level, FP levels back up, and a
    per-point head. Defaults are the paper-scale F_feat (our choice: PyG's PointNet++
    segmentation example with radii in metres for 0.4-0.8 m garments and a 512-d head)."""

    in_channels: int = 3  # per-point input features (xyz; 6 with rgb)
    set_abstractions: list[SetAbstractionConfig] = field(
        default_factory=lambda: [
            SetAbstractionConfig(1024, 0.05, 32, [64, 64, 128]),
            SetAbstractionConfig(256, 0.10, 32, [128, 128, 256]),
        ]
    )
    global_mlp: list[int] | None = field(default_factory=lambda: [256, 512, 1024])
    propagations: list[PropagationConfig] = field(
        default_factory=lambda: [PropagationConfig(1, [256, 256]), PropagationConfig(3, [256, 128]), PropagationConfig(3, [128, 128, 128])]
    )
    head: list[int] = field(default_factory=lambda: [256, 512])  # last width: output channels
    dropout: float = 0.0
    norm: str | None = "batch_norm"  # PyG MLP normalisation of every hidden layer (None: off)

    def __post_init__(self) -> None:
        self.set_abstractions = [s if isinstance(s, SetAbstractionConfig) else SetAbstractionConfig(**s) for s in self.set_abstractions]
        self.propagations = [p if isinstance(p, PropagationConfig) else PropagationConfig(**p) for p in self.propagations]
        levels = len(self.set_abstractions) + (self.global_mlp is not None)
        if len(self.propagations) != levels:
            raise ValueError(f"{levels} abstraction levels need {levels} propagation levels, got {len(self.propagations)}")
        samples = [s.samples for s in self.set_abstractions]
        if samples != sorted(samples, reverse=True):
            raise ValueError(f"set abstraction sample counts must decrease, got {samples}")

    @property
    def out_channels(self) -> int:
        return self.head[-1]


#: How a set abstraction aggregates its neighbourhoods: PyG message passing (``PointNetConv`` on
#: a flat ``edge_index``, a scatter-max) or the same computation on the dense ``(B, S, K)``
#: neighbour block (gather, the conv's MLP, a max over K), which exports to ONNX without
#: ScatterElements.
GROUPINGS = ("message_passing", "dense")


class SetAbstraction(nn.Module):
    """``(x (B, N, C) | None, pos (B, N, 3))`` -> ``(x (B, S, C'), pos (B, S, 3))``.

    ``grouping`` (one of :data:`GROUPINGS`) changes how, not what, is computed: both apply the
    conv's MLP to ``[x_j, pos_j - pos_i]`` of the same neighbours and take the max (outputs
    agree to float rounding). Every centre has K neighbours (the ball query repeats the nearest),
    so the dense max sees exactly the message-passing edges.
    """

    def __init__(self, in_channels: int, config: SetAbstractionConfig, norm: str | None = "batch_norm",
                 grouping: str = "message_passing") -> None:
        super().__init__()
        self.config = config
        self.conv = PointNetConv(MLP([in_channels + 3, *config.mlp], norm=norm), add_self_loops=False)
        self.grouping = grouping

    @property
    def grouping(self) -> str:
        return self._grouping

    @grouping.setter
    def grouping(self, value: str) -> None:
        if value not in GROUPINGS:
            raise ValueError(f"grouping must be one of {', '.join(GROUPINGS)}, got {value!r}")
        self._grouping = value

    def forward(self, x: Tensor | None, pos: Tensor, sample_index: Tensor | None = None) -> tuple[Tensor, Tensor]:
        cfg = self.config
        batch, count, _ = pos.shape
        if sample_index is None:
            sample_index = farthest_point_sample(pos, min(cfg.samples, count))
        centres = gather_points(pos, sample_index)
        neighbours = ball_query(pos, centres, cfg.radius, cfg.neighbours)
        if self.grouping == "dense":
            return self._dense(x, pos, centres, neighbours), centres
        edge_index = flat_edge_index(neighbours, count)
        source = None if x is None else x.reshape(batch * count, -1)
        out = self.conv((source, None), (pos.reshape(-1, 3), centres.reshape(-1, 3)), edge_index)
        return out.reshape(batch, centres.shape[1], -1), centres

    def _dense(self, x: Tensor | None, pos: Tensor, centres: Tensor, neighbours: Tensor) -> Tensor:
        """``PointNetConv``'s message (``local_nn([x_j, pos_j - pos_i])``) and max aggregation on
        the ``(B, S, K)`` neighbour block. The MLP's first linear layer (with its eval-mode
        BatchNorm folded in, :func:`first_layer_affine`) is split over the concatenation,
        ``W [x_j, pos_j - pos_i] + b = (W_x x + W_p pos + b)_j - W_p pos_i``, so it runs once per
        point (N rows) instead of once per edge (S * K rows), and only its output is gathered."""
        batch, centre_count, k = neighbours.shape
        mlp = self.conv.local_nn
        weight, bias, folded = first_layer_affine(mlp)
        w_x, w_pos = weight[:, :-3], weight[:, -3:]
        per_point = pos @ w_pos.T + bias
        if x is not None:
            per_point = per_point + x @ w_x.T
        h = gather_points(per_point, neighbours) - (centres @ w_pos.T)[:, :, None, :]  # (B, S, K, H)
        h = mlp_after_first_linear(mlp, h.reshape(batch * centre_count * k, -1), folded)
        out = h.reshape(batch, centre_count, k, -1).amax(dim=2)
        return out if self.conv.global_nn is None else self.conv.global_nn(out)


def first_layer_affine(mlp: MLP) -> tuple[Tensor, Tensor, bool]:
    """``(weight, bias, folded)`` of ``mlp.lins[0]``; in eval mode a BatchNorm right after it
    (PyG's order linear, norm, activation) is an affine map and is folded in
    (``scale * (W m + b - mean) + beta``, ``scale = gamma / sqrt(var + eps)``)."""
    first = mlp.lins[0]
    weight = first.weight
    bias = first.bias if first.bias is not None else weight.new_zeros(weight.shape[0])
    norm = mlp.norms[0] if len(mlp.norms) else None
    bn = getattr(norm, "module", norm)
    if mlp.training or mlp.act_first or not isinstance(bn, nn.BatchNorm1d) or bn.running_mean is None:
        return weight, bias, False
    scale = torch.rsqrt(bn.running_var + bn.eps)
    shift = -bn.running_mean * scale
    if bn.affine:
        scale, shift = scale * bn.weight, shift * bn.weight + bn.bias
    return weight * scale[:, None], bias * scale + shift, True


def mlp_after_first_linear(mlp: MLP, h: Tensor, norm_applied: bool = False) -> Tensor:
    """PyG ``MLP.forward`` on ``h``, the output of ``mlp.lins[0]`` (the same layer order: linear,
    activation/norm as configured, dropout; the last linear plain when ``plain_last``);
    ``norm_applied``: the first norm is folded into ``h`` already."""
    if mlp.supports_norm_batch:
        raise ValueError("mlp_after_first_linear does not take batch-aware norms (graph_norm, ...)")
    for i, (lin, norm) in enumerate(zip(mlp.lins, mlp.norms)):
        if i > 0:
            h = lin(h)
        if mlp.act is not None and mlp.act_first:
            h = mlp.act(h)
        if i > 0 or not norm_applied:
            h = norm(h)
        if mlp.act is not None and not mlp.act_first:
            h = mlp.act(h)
        h = F.dropout(h, p=mlp.dropout[i], training=mlp.training)
    if mlp.plain_last:
        if len(mlp.lins) > 1:
            h = mlp.lins[-1](h)
        h = F.dropout(h, p=mlp.dropout[-1], training=mlp.training)
    return h


def set_grouping(module: nn.Module, grouping: str) -> nn.Module:
    """Every :class:`SetAbstraction` inside ``module`` aggregates by ``grouping``; returns ``module``."""
    for m in module.modules():
        if isinstance(m, SetAbstraction):
            m.grouping = grouping
    return module


class GlobalSetAbstraction(nn.Module):
    """``(x (B, N, C), pos (B, N, 3))`` -> ``(B, C')``: an MLP on ``[x, pos]``, max over points."""

    def __init__(self, in_channels: int, mlp: list[int], norm: str | None = "batch_norm") -> None:
        super().__init__()
        self.mlp = MLP([in_channels + 3, *mlp], norm=norm)

    def forward(self, x: Tensor, pos: Tensor) -> Tensor:
        batch, count, _ = pos.shape
        h = self.mlp(torch.cat([x, pos], dim=-1).reshape(batch * count, -1))
        return h.reshape(batch, count, -1).amax(dim=1)


#: In which order a feature propagation applies its MLP's first linear layer: after the k-NN
#: interpolation (PointNet++'s order), or to the coarse features before it, which is the same map
#: (the interpolation is a convex combination of coarse rows, ``W sum_j w_j x_j + b = sum_j w_j
#: (W x_j + b)`` when ``sum_j w_j = 1``) and costs ``S`` instead of ``N`` rows of the coarse
#: part's product. The exported graph projects first where that is cheaper.
PROPAGATION_ORDERS = ("interpolate_first", "project_first")


class FeaturePropagation(nn.Module):
    """Coarse ``(x (B, S, C), pos (B, S, 3))`` to fine ``pos (B, N, 3)`` with skip features
    ``(B, N, C_skip)`` -> ``(B, N, C')``.

    ``order`` (one of :data:`PROPAGATION_ORDERS`) changes how, not what, is computed (outputs
    agree to float rounding). With ``project_first`` the first linear layer (its eval-mode
    BatchNorm folded in, :func:`first_layer_affine`) is split over the concatenation,
    ``W [interp(x), skip] + b = interp(W_x x) + W_s skip + b``, and ``W_x`` runs on the ``S``
    coarse points; where that would cost more multiply-adds than the usual order
    (:meth:`projects_first`) the layer keeps the usual order.
    """

    def __init__(self, in_channels: int, skip_channels: int, config: PropagationConfig, norm: str | None = "batch_norm",
                 order: str = "interpolate_first") -> None:
        super().__init__()
        self.k = config.k
        self.in_channels = in_channels
        self.mlp = MLP([in_channels + skip_channels, *config.mlp], norm=norm)
        self.order = order

    @property
    def order(self) -> str:
        return self._order

    @order.setter
    def order(self, value: str) -> None:
        if value not in PROPAGATION_ORDERS:
            raise ValueError(f"order must be one of {', '.join(PROPAGATION_ORDERS)}, got {value!r}")
        self._order = value

    def projects_first(self, coarse: int, fine: int) -> bool:
        """Whether ``order`` and the level's sizes put the first linear layer before the
        interpolation: with ``project_first``, when ``S C H + N k H < N C H + N k C`` (the coarse
        part's product and the interpolation's multiply-adds, ``H`` the layer's width)."""
        if self.order != "project_first":
            return False
        c, h, k = self.in_channels, self.mlp.lins[0].out_channels, min(self.k, coarse)
        return coarse * c * h + fine * k * h < fine * c * h + fine * k * c

    def forward(self, x: Tensor, pos: Tensor, pos_fine: Tensor, skip: Tensor | None) -> Tensor:
        k = min(self.k, pos.shape[1])
        batch, count, _ = pos_fine.shape
        if self.projects_first(pos.shape[1], count):
            weight, bias, folded = first_layer_affine(self.mlp)
            coarse = F.linear(x.reshape(-1, self.in_channels), weight[:, : self.in_channels]).reshape(batch, pos.shape[1], -1)
            h = knn_interpolate(coarse, pos, pos_fine, k).reshape(batch * count, -1)
            if skip is None:
                h = h + bias
            else:
                h = h + F.linear(skip.reshape(batch * count, -1), weight[:, self.in_channels :], bias)
            return mlp_after_first_linear(self.mlp, h, folded).reshape(batch, count, -1)
        h = knn_interpolate(x, pos, pos_fine, k)
        if skip is not None:
            h = torch.cat([h, skip], dim=-1)
        return self.mlp(h.reshape(batch * count, -1)).reshape(batch, count, -1)


def set_propagation_order(module: nn.Module, order: str) -> nn.Module:
    """Every :class:`FeaturePropagation` inside ``module`` applies its first layer in ``order``; returns ``module``."""
    for m in module.modules():
        if isinstance(m, FeaturePropagation):
            m.order = order
    return module


class PointNet2(nn.Module):
    """PointNet++ segmentation network: per-point outputs ``(B, N, head[-1])``.

    :meth:`encode` also exposes the last set abstraction's ``(x, pos)``, the bottleneck that
    FCBV-Net's primitive head reads.
    """

    def __init__(self, config: PointNet2Config) -> None:
        super().__init__()
        self.config = config
        widths = [config.in_channels]
        self.abstractions = nn.ModuleList()
        for sa in config.set_abstractions:
            self.abstractions.append(SetAbstraction(widths[-1], sa, config.norm))
            widths.append(sa.mlp[-1])
        self.global_abstraction = None
        if config.global_mlp is not None:
            self.global_abstraction = GlobalSetAbstraction(widths[-1], config.global_mlp, config.norm)
            widths.append(config.global_mlp[-1])
        self.propagations = nn.ModuleList()
        coarse = widths[-1]
        for level, fp in enumerate(config.propagations):
            skip = widths[-2 - level]
            self.propagations.append(FeaturePropagation(coarse, skip, fp, config.norm))
            coarse = fp.mlp[-1]
        self.head = MLP([coarse, *config.head], dropout=config.dropout, norm=config.norm)

    def encode(self, x: Tensor, pos: Tensor, sample_indices: list[Tensor] | None = None) -> list[tuple[Tensor, Tensor]]:
        """``[(x, pos)]`` of the input and every abstraction level, finest first."""
        levels = [(x, pos)]
        for i, sa in enumerate(self.abstractions):
            index = None if sample_indices is None else sample_indices[i]
            levels.append(sa(levels[-1][0], levels[-1][1], index))
        if self.global_abstraction is not None:
            g = self.global_abstraction(*levels[-1])
            levels.append((g[:, None, :], pos.new_zeros(pos.shape[0], 1, 3)))
        return levels

    def decode(self, levels: list[tuple[Tensor, Tensor]]) -> Tensor:
        x, pos = levels[-1]
        for level, fp in enumerate(self.propagations):
            skip_x, skip_pos = levels[-2 - level]
            x = fp(x, pos, skip_pos, skip_x)
            pos = skip_pos
        batch, count, _ = x.shape
        return self.head(x.reshape(batch * count, -1)).reshape(batch, count, -1)

    def forward(self, x: Tensor, pos: Tensor, sample_indices: list[Tensor] | None = None) -> Tensor:
        return self.decode(self.encode(x, pos, sample_indices))

    @property
    def sample_counts(self) -> tuple[int, ...]:
        """The sample count of each set abstraction, finest first."""
        return tuple(sa.config.samples for sa in self.abstractions)

    def sample_indices(self, pos: Tensor) -> list[Tensor]:
        """The farthest-point samples of every level (what :meth:`encode` would draw), for
        callers that sample outside an exported graph."""
        out = []
        for sa in self.abstractions:
            index = farthest_point_sample(pos, min(sa.config.samples, pos.shape[1]))
            out.append(index)
            pos = gather_points(pos, index)
        return out
