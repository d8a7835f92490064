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


class SetAbstraction(nn.Module):
    """``(x (B, N, C) | None, pos (B, N, 3))`` -> ``(x (B, S, C'), pos (B, S, 3))``."""

    def __init__(self, in_channels: int, config: SetAbstractionConfig, norm: str | None = "batch_norm") -> None:
        super().__init__()
        self.config = config
        self.conv = PointNetConv(MLP([in_channels + 3, *config.mlp], norm=norm), add_self_loops=False)

    def forward(self, x: Tensor | None, pos: Tensor, sample_index: Tensor | None = None) -> tuple[Tensor, Tensor]:
        cfg = self.config
        batch, count, _ = pos.shape
        if sample_index is None:
            sample_index = farthest_point_sample(pos, min(cfg.samples, count))
        centres = gather_points(pos, sample_index)
        neighbours = ball_query(pos, centres, cfg.radius, cfg.neighbours)
        edge_index = flat_edge_index(neighbours, count)
        source = None if x is None else x.reshape(batch * count, -1)
        out = self.conv((source, None), (pos.reshape(-1, 3), centres.reshape(-1, 3)), edge_index)
        return out.reshape(batch, centres.shape[1], -1), centres


class GlobalSetAbstraction(nn.Module):
    """``(x (B, N, C), pos (B, N, 3))`` -> ``(B, C')``: an MLP on ``[x, pos]``, max over points."""

    def __init__(self, in_channels: int, mlp: list[int], norm: str | None = "batch_norm") -> None:
        super().__init__()
        self.mlp = MLP([in_channels + 3, *mlp], norm=norm)

    def forward(self, x: Tensor, pos: Tensor) -> Tensor:
        batch, count, _ = pos.shape
        h = self.mlp(torch.cat([x, pos], dim=-1).reshape(batch * count, -1))
        return h.reshape(batch, count, -1).amax(dim=1)


class FeaturePropagation(nn.Module):
    """Coarse ``(x (B, S, C), pos (B, S, 3))`` to fine ``pos (B, N, 3)`` with skip features
    ``(B, N, C_skip)`` -> ``(B, N, C')``."""

    def __init__(self, in_channels: int, skip_channels: int, config: PropagationConfig, norm: str | None = "batch_norm") -> None:
        super().__init__()
        self.k = config.k
        self.mlp = MLP([in_channels + skip_channels, *config.mlp], norm=norm)

    def forward(self, x: Tensor, pos: Tensor, pos_fine: Tensor, skip: Tensor | None) -> Tensor:
        h = knn_interpolate(x, pos, pos_fine, min(self.k, pos.shape[1]))
        if skip is not None:
            h = torch.cat([h, skip], dim=-1)
        batch, count, _ = h.shape
        return self.mlp(h.reshape(batch * count, -1)).reshape(batch, count, -1)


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

    def sample_indices(self, pos: Tensor) -> list[Tensor]:
        """The farthest-point samples of every level (what :meth:`encode` would draw), for
        callers that sample outside an exported graph."""
        out = []
        for sa in self.abstractions:
            index = farthest_point_sample(pos, min(sa.config.samples, pos.shape[1]))
            out.append(index)
            pos = gather_points(pos, index)
        return out
