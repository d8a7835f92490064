"""FCBV-Net: the feature-conditioned bimanual value network (paper, "Action Proposal and Value
Prediction", "Training Procedure").

- :class:`ValueDecoder` (ValueDecoderPN++): a PointNet++ encoder-decoder over the geometry whose
  per-point input is ``X_in = [rgb_norm || f_norm]`` (3 + D, with F_feat frozen), and four
  1D-conv heads (Fling, Pick, Place, Drag), each giving per point an unconditioned quality
  ``Q_unc-cond`` and an embedding ``e`` (M_e = 8).
- :class:`PrimitiveHead`: the last set abstraction's mean coordinates and max-pooled features,
  through fully connected layers, to logits over {Fling, Drag, PickPlace, Done}.
- :class:`PairValueHead` (NN_Q): an MLP on two 11-d descriptors ``d = [Q || u_norm || v_norm || e]``
  giving ``Q_FCBV`` of the bimanual pair.
- :class:`BimanualValueTask`: the paper's loss ``sum_h lambda_h L_heatmap + lambda_v L_value +
  lambda_c L_class``, its optimiser and logging, shared by every network that gives per-head Q maps
  and descriptors (FCBV-Net here, the Sim-SF baseline in :mod:`fcbv.models.sim_sf`); the terms
  themselves are the functions :func:`heatmap_bce`, :func:`pair_batch`, :func:`value_loss` and
  :func:`class_loss`.
- :class:`FCBVNet`: the LightningModule of FCBV-Net.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Literal, Sequence

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from lightning.pytorch.utilities import rank_zero_info, rank_zero_warn
from torch import Tensor, nn
from torch_geometric.nn import MLP

from fcbv.data.labels import check_done_coverage, class_gate, class_targets
from fcbv.models.features import FeatureExtractor, FrozenFeatures, load_frozen_features, read_lightning_checkpoint
from fcbv.models.ops import centred_frame, gather_points, project_to_image
from fcbv.models.plans import NetworkPlan, SamplingPlan, check_samples
from fcbv.models.pointnet2 import PointNet2, PointNet2Config, PropagationConfig, SetAbstractionConfig
from fcbv.vocabulary import HEADS, PRIMITIVE_HEADS as _PRIMITIVE_HEAD_NAMES, Primitive

#: Primitive classes in logit order (the shard's primitive index).
PRIMITIVES: tuple[Primitive, ...] = tuple(Primitive)
#: Which heads score the two points of each primitive.
PRIMITIVE_HEADS: dict[Primitive, tuple[str, str]] = {Primitive(p): heads for p, heads in _PRIMITIVE_HEAD_NAMES.items()}


def value_decoder_network() -> PointNet2Config:
    """Paper-scale ValueDecoderPN++ trunk (our choice of widths: PointNet++ segmentation with
    three set abstractions, no global level, so the primitive head reads 64 centres)."""
    return PointNet2Config(
        in_channels=3 + 512,
        set_abstractions=[
            SetAbstractionConfig(1024, 0.05, 32, [128, 128, 256]),
            SetAbstractionConfig(256, 0.10, 32, [256, 256, 512]),
            SetAbstractionConfig(64, 0.20, 32, [512, 512, 1024]),
        ],
        global_mlp=None,
        propagations=[PropagationConfig(3, [512, 512]), PropagationConfig(3, [256, 256]), PropagationConfig(3, [256, 128])],
        head=[128],
    )


@dataclass
class FCBVConfig:
    """Network sizes. Paper numbers: M_e = 8, descriptor 11, NN_Q input 22, 192x192 plane."""

    decoder: PointNet2Config = field(default_factory=value_decoder_network)
    head_mlp: list[int] = field(default_factory=lambda: [128, 64])  # per-head 1D-conv widths; our choice
    embedding_dim: int = 8  # paper: M_e = 8
    primitive_mlp: list[int] = field(default_factory=lambda: [512, 256])  # our choice
    pair_mlp: list[int] = field(default_factory=lambda: [64, 64])  # NN_Q hidden widths; our choice
    image_size: int = 192  # paper: 192x192 heatmap plane
    rgb_mean: float = 0.5  # rgb_norm = (rgb - mean) / std; our choice
    rgb_std: float = 0.5
    input_xyz: bool = False  # our choice: X_in also holds each point's centred coordinates (paper: RGB + features)
    coverage_mlp: list[int] | None = None  # our choice: hidden widths of a coverage head on the points' heights (CoverageHead); None: no head (paper)

    def __post_init__(self) -> None:
        if isinstance(self.decoder, dict):
            self.decoder = PointNet2Config(**self.decoder)

    @property
    def descriptor_dim(self) -> int:
        return 1 + 2 + self.embedding_dim


class ValueDecoder(nn.Module):
    """``points (B, N, 3)``, ``x_in (B, N, 3 + D)`` -> per-head ``q (B, 4, N)`` and
    ``embedding (B, 4, N, M_e)``, and the last set abstraction's ``(x, pos)`` (the primitive
    head's input, also when the trunk has a global level above it).

    Without a global level (``decoder.global_mlp=None``) a point's outputs depend on the points
    within the set abstractions' radii of it (summed: 0.42 m at CPU scale, 0.35 m at paper
    scale, less than a top's 0.5-0.8 m; beyond them only through the propagations' k nearest
    centres); with one, its pooled vector is propagated to every point, so each point's value
    can depend on the whole garment."""

    def __init__(self, config: FCBVConfig) -> None:
        super().__init__()
        self.trunk = PointNet2(config.decoder)
        width = config.decoder.out_channels
        self.heads = nn.ModuleList(
            nn.Sequential(*_conv1d_mlp([width, *config.head_mlp]), nn.Conv1d(config.head_mlp[-1], 1 + config.embedding_dim, 1))
            for _ in HEADS
        )

    def forward(self, points: Tensor, x_in: Tensor, sample_indices: list[Tensor] | None = None):
        pos = centred_frame(points)
        levels = self.trunk.encode(x_in, pos, sample_indices)
        trunk = self.trunk.decode(levels).transpose(1, 2)  # (B, C, N) for the 1D convolutions
        out = torch.stack([head(trunk) for head in self.heads], dim=1)  # (B, 4, 1 + M_e, N)
        return out[:, :, 0], out[:, :, 1:].transpose(2, 3), levels[len(self.trunk.abstractions)]


def _conv1d_mlp(widths: list[int]) -> list[nn.Module]:
    layers: list[nn.Module] = []
    for a, b in zip(widths[:-1], widths[1:]):
        layers += [nn.Conv1d(a, b, 1), nn.BatchNorm1d(b), nn.ReLU()]
    return layers


class PrimitiveHead(nn.Module):
    """Global pooling of the deepest level, then an MLP to logits over primitives.

    FCBV-Net passes the last set abstraction ``x (B, S, C)`` with its centres ``pos (B, S, 3)``
    (mean coordinates || max-pooled features); an image network passes its bottleneck cells as
    ``x (B, h * w, C)`` and, built with ``pos_channels=0``, no positions (max-pooled features).

    Shapes:
        ``x (B, S, C)``, ``pos (B, S, pos_channels)`` or ``None`` -> logits ``(B, 4)``.
    """

    def __init__(self, in_channels: int, hidden: list[int], pos_channels: int = 3) -> None:
        super().__init__()
        self.pos_channels = pos_channels
        self.mlp = MLP([pos_channels + in_channels, *hidden, len(PRIMITIVES)], norm=None)

    def forward(self, x: Tensor, pos: Tensor | None = None) -> Tensor:
        pooled = x.amax(dim=1)
        if self.pos_channels:
            if pos is None or pos.shape[-1] != self.pos_channels:
                raise ValueError(f"this primitive head takes positions (B, S, {self.pos_channels}), got "
                                 f"{None if pos is None else tuple(pos.shape)}")
            pooled = torch.cat([pos.mean(dim=1), pooled], dim=-1)
        return self.mlp(pooled)


class CoverageHead(nn.Module):
    r"""The garment's coverage regressed from the heights of its points above the table (our
    addition; the paper has no such head): how much of its flat area the observed garment
    covers, the quantity every transition records (``coverage_before``), so each one is a label.

    A crumpled garment stands taller than a flat one, and the heights are what the value
    decoder cannot see: it reads the cloud in its centred frame, which removes the height
    above the table. On the oracle's 1,300 CPU-scale transitions a ridge regression on the
    heights' mean and standard deviation ranks states at 90 % coverage and above with AUC
    0.994 (folds grouped by garment), one on the pooled features of the zoo's fcbv-cpu v6 (the
    primitive head's input) with AUC 0.91 (``examples/coverage_cues.py``,
    ``docs/results/coverage-cues/cues.json``). The head is an MLP on those two numbers,

    .. math::
        \hat c = \mathrm{MLP}\big(\operatorname{mean}_i z_i, \operatorname{std}_i z_i\big),

    with ``z`` in centimetres (inputs of order one), trained with ``lambda_coverage * MSE``
    (:class:`BimanualValueTask`). A policy can end an episode where the estimate passes a
    threshold (``PolicyConfig.done_at_coverage``) beside the primitive head's Done, which
    learns only from the states where an annotator said Done.

    Shapes:
        ``points (B, N, 3)`` in metres, z up from the table -> ``(B,)`` estimated coverage.
    """

    def __init__(self, hidden: list[int]) -> None:
        super().__init__()
        self.mlp = MLP([2, *hidden, 1], norm=None)

    def forward(self, points: Tensor) -> Tensor:
        z = 100.0 * points[..., 2]
        return self.mlp(torch.stack([z.mean(dim=1), z.std(dim=1)], dim=-1)).squeeze(-1)


class PairValueHead(nn.Module):
    """NN_Q: descriptor pairs ``(..., 2 * 11)`` -> ``Q_FCBV`` logits ``(...)``."""

    def __init__(self, descriptor_dim: int, hidden: list[int]) -> None:
        super().__init__()
        self.mlp = MLP([2 * descriptor_dim, *hidden, 1], norm=None)

    def forward(self, pairs: Tensor) -> Tensor:
        shape = pairs.shape[:-1]
        return self.mlp(pairs.reshape(-1, pairs.shape[-1])).reshape(shape)


def normalise_pixels(pixels: Tensor, image_size: int) -> Tensor:
    """Continuous pixels to ``[-1, 1]`` over the image plane."""
    return 2.0 * pixels / image_size - 1.0


def descriptors(q: Tensor, embedding: Tensor, pixels: Tensor, image_size: int) -> Tensor:
    """Per-head, per-point ``d = [Q || u_norm || v_norm || e]``: ``q (B, H, N)``, ``embedding
    (B, H, N, M_e)``, ``pixels (B, N, 2)`` -> ``(B, H, N, 3 + M_e)``."""
    uv = normalise_pixels(pixels, image_size)[:, None].expand(-1, q.shape[1], -1, -1)
    return torch.cat([q[..., None], uv, embedding], dim=-1)


def nearest_covered_pixels(covered: Tensor) -> Tensor:
    """For every pixel, the flat index ``v * S + u`` of the nearest covered pixel (Euclidean
    distance between pixel centres; a covered pixel is its own nearest), by SciPy's exact
    distance transform on the CPU (the covered pixels are data, so nothing here needs a
    gradient). A plane with no covered pixel maps every pixel to itself.

    Shapes:
        ``covered`` bool ``(..., S, S)`` -> int64 ``(..., S, S)`` on ``covered``'s device.
    """
    from scipy.ndimage import distance_transform_edt

    size = covered.shape[-1]
    planes = covered.reshape(-1, covered.shape[-2], size).cpu().numpy()
    index = np.empty(planes.shape, dtype=np.int64)
    for k, plane in enumerate(planes):
        if plane.any():
            rows, cols = distance_transform_edt(~plane, return_distances=False, return_indices=True)
            index[k] = rows * size + cols
        else:
            index[k] = np.arange(plane.size).reshape(plane.shape)
    return torch.from_numpy(index).reshape(covered.shape).to(covered.device)


#: The pixel sets :func:`heatmap_bce` can average over (``heatmap_average``).
HeatmapAverage = Literal["cell_max", "covered", "image"]


def heatmap_bce(image: Tensor, covered: Tensor, targets: Tensor, valid: Tensor, annotated: Tensor,
                annotated_weights: tuple[float, float], self_supervised_weights: tuple[float, float],
                dynamic_weight: Literal["prediction", "target"] = "prediction",
                average: HeatmapAverage = "cell_max") -> Tensor:
    """The paper's dynamically weighted heatmap loss (eqs. heatmap_loss and dynamic_weight), per
    item and head.

    .. math::
        W_{dyn} = w_{min} + M (w_{max} - w_{min}),\\quad
        L_h = \\frac{1}{|A|} \\sum_{(u, v) \\in A} W_{dyn}(u, v)
        \\operatorname{BCE}\\big(\\sigma(\\hat Q(u, v)), \\hat T(u, v)\\big)

    with ``[w_min, w_max]`` from ``annotated_weights`` or ``self_supervised_weights`` by the
    item's label source. ``M``, the map that sets the weight:

    - ``dynamic_weight="prediction"`` (paper: W_dyn is built from the projected predicted map
      H_2D): ``M = sigma(Q_hat)``, so pixels the network believes in weigh more, whether or not
      the target has a peak there: a false peak costs up to ``w_max / w_min`` times a missed one
      of the same BCE. The weight is detached (a weight, not a term to minimise): with its
      gradient the loss could also fall by lowering ``sigma(Q_hat)`` wherever the BCE is large,
      a push towards 0 that the BCE does not ask for.
    - ``"target"`` (our earlier choice): ``M = T_hat``, so the target's peaks weigh more.

    The paper averages over the image plane Omega, where its projected map has a value at every
    pixel; ours has one only where a point lands (``covered``: at CPU scale 1,024 points cover
    some 900 of the garment's 1,400-4,600 pixels), and the oracle places on bare table, where no
    point is (7-42 px from the nearest one in a CPU-scale oracle set, median 11 px, against a
    target sigma of 4 px). ``A``, ``Q_hat`` and ``T_hat`` by ``average``, each covered pixel's
    *cell* being the pixels nearer to it than to any other covered pixel
    (:func:`nearest_covered_pixels`):

    - ``"cell_max"`` (default, our choice): ``A`` the covered pixels, each with its own
      prediction against the largest target of its cell, so a target on bare table lands at full
      height on the garment pixel next to it: the point the policy can choose instead (its
      candidates are cloud points) and the one whose descriptor stands for an off-garment action
      pixel in :func:`pair_batch`. On the garment a cell is its pixel and a few uncovered
      neighbours, so there the target is barely changed.
    - ``"covered"`` (our earlier choice): ``A`` the covered pixels, each against its own target,
      so an off-garment target reaches the loss only through its Gaussian's tail on the garment
      (at 3 sigma, 1 % of the peak): the place head is left with almost no signal.
    - ``"image"`` (the paper's Omega taken literally): ``A = Omega``, each uncovered pixel with the
      prediction of its cell's covered pixel, against its own target. Every covered pixel then
      stands for its whole cell, so the garment's rim, whose cells reach out over the table (up to
      ~5,800 px each at CPU scale, against a median of 2-5 px), outweighs the garment and learns
      the table's zero targets, and a place target is spread over a cell of hundreds of pixels. It
      trains worse: with a marked garment point next to an off-garment place target the place
      head had not found it after 300 steps, where ``"cell_max"`` did in 40 and ``"covered"`` in
      80, and on CPU-scale oracle data its place and pick heads fitted worst (docs/training.md). The other literal reading, uncovered pixels predicted 0, gives them no
      gradient at all: it is ``"covered"`` with each item weighed by ``|covered| / |Omega|``
      plus a constant.

    Shapes:
        ``image`` Q logits ``(B, H, S, S)`` (read on covered pixels only), ``covered`` bool
        ``(B, H, S, S)`` (the garment pixels that carry a prediction), ``targets``
        ``(B, H, S, S)``, ``valid`` bool ``(B, H)`` (heads with a target), ``annotated`` bool
        ``(B,)`` -> ``(B, H)`` (0 where the head has no target or no pixel is covered).
    """
    if dynamic_weight not in ("prediction", "target"):
        raise ValueError(f"dynamic_weight must be 'prediction' or 'target', got {dynamic_weight!r}")
    if average not in ("cell_max", "covered", "image"):
        raise ValueError(f"average must be 'cell_max', 'covered' or 'image', got {average!r}")
    low = torch.where(annotated, annotated_weights[0], self_supervised_weights[0]).to(image)
    high = torch.where(annotated, annotated_weights[1], self_supervised_weights[1]).to(image)
    logits, region = image.masked_fill(~covered, 0.0), covered
    if average != "covered":
        # the heads of one item usually share their covered pixels: one distance transform each
        shared = bool((covered == covered[:, :1]).all())
        nearest = nearest_covered_pixels(covered[:, :1] if shared else covered).expand_as(covered).flatten(-2)
        if average == "cell_max":  # targets are >= 0, so the zeros of uncovered pixels never win
            targets = torch.zeros_like(targets).flatten(-2).scatter_reduce(
                -1, nearest, targets.flatten(-2), reduce="amax", include_self=True).view_as(targets)
        else:
            region = covered.flatten(-2).any(-1)[..., None, None].expand_as(covered)
            logits = image.flatten(-2).gather(-1, nearest).view_as(image).masked_fill(~region, 0.0)
    weighting = torch.sigmoid(logits.detach()) if dynamic_weight == "prediction" else targets
    weight = low[:, None, None, None] + weighting * (high - low)[:, None, None, None]
    bce = F.binary_cross_entropy_with_logits(logits, targets, weight=weight, reduction="none")
    per_head = (bce * region).sum((-1, -2)) / region.sum((-1, -2)).clamp_min(1)
    return per_head * valid


def pair_batch(d: Tensor, pixels: Tensor, batch: dict[str, Tensor], pair_heads: Tensor, image_size: int,
               negative_pairs: int, mixed_pairs: int, min_pixels: float, allowed: Tensor | None = None) -> tuple[Tensor, Tensor, Tensor]:
    """Descriptor pairs, value targets and a mask for the value loss: the executed pair (target
    r), ``negative_pairs`` pairs of random locations and ``mixed_pairs`` pairs of the executed
    first point and a random location (target 0). Random locations lie more than ``min_pixels``
    from both executed pixels (and inside ``allowed`` where given); Done rows are masked out.

    Args:
        d: Per-head descriptors ``(B, H, N, 11)`` of ``N`` locations (points or pixels).
        pixels: Their pixels ``(B, N, 2)``.
        batch: ``p1``, ``p2`` ``(B, 2)``, ``primitive`` ``(B,)``, ``reward`` ``(B,)``.
        pair_heads: ``(4, 2)`` the heads of each primitive's two points, by primitive index.
        image_size: Side of the image plane (for the executed pixels' normalised coordinates).
        allowed: Optional bool ``(B, N)``: where random locations may be drawn.

    Returns:
        ``pairs (B, P, 22)``, ``targets (B, P)``, ``mask (B, P)`` with ``P = 1 + negative + mixed``.
    """
    batch_size, _, count, _ = d.shape
    head_index = pair_heads[batch["primitive"]]  # (B, 2)
    rows = torch.arange(batch_size, device=d.device)
    d1_all, d2_all = d[rows, head_index[:, 0]], d[rows, head_index[:, 1]]  # (B, N, 11)
    executed = []
    for key, d_all in (("p1", d1_all), ("p2", d2_all)):
        target_pixel = batch[key][:, None, :]
        nearest = (pixels - target_pixel).square().sum(-1).argmin(-1)  # (B,)
        desc = d_all[rows, nearest].clone()
        desc[:, 1:3] = normalise_pixels(batch[key], image_size)  # the action pixel itself
        executed.append(desc)
    far = torch.ones(batch_size, count, dtype=torch.bool, device=d.device)
    for key in ("p1", "p2"):
        far &= (pixels - batch[key][:, None, :]).norm(dim=-1) > min_pixels
    if allowed is not None:
        far &= allowed

    # random far locations: Gumbel-style top-k of uniform noise over the allowed ones
    def random_far(k: int) -> Tensor:
        noise = torch.rand(batch_size, count, device=d.device).masked_fill(~far, -1.0)
        return noise.topk(k, dim=-1).indices

    k_neg, k_mix = negative_pairs, mixed_pairs
    picks = random_far(2 * k_neg + k_mix)
    neg1 = gather_points(d1_all, picks[:, :k_neg])
    neg2 = gather_points(d2_all, picks[:, k_neg : 2 * k_neg])
    mix2 = gather_points(d2_all, picks[:, 2 * k_neg :])
    pairs = torch.cat([
        torch.cat([executed[0], executed[1]], -1)[:, None],
        torch.cat([neg1, neg2], -1),
        torch.cat([executed[0][:, None].expand(-1, k_mix, -1), mix2], -1),
    ], dim=1)
    targets = torch.cat([batch["reward"][:, None], pairs.new_zeros(batch_size, k_neg + k_mix)], dim=1)
    is_pair = batch["primitive"] != PRIMITIVES.index(Primitive.DONE)
    mask = is_pair[:, None].expand_as(targets).clone()
    mask[:, 1:] &= far.sum(-1, keepdim=True) >= 2 * k_neg + k_mix  # enough random locations
    return pairs, targets, mask


def grasp_errors(q: Tensor, pixels: Tensor, allowed: Tensor | None, batch: dict[str, Tensor]) -> dict[str, Tensor]:
    """How far each head's best location lies from what the annotator chose, in pixels: the
    offline check of the Q maps that choose the policy's candidates.

    For every item whose executed primitive uses a head, the location of highest Q of that
    head (among ``allowed`` ones where given) and its pixel distance to the head's executed
    pixel: Pick to ``p1``, Place to ``p2``, Fling and Drag (both grasps on one head) to the
    nearer of ``p1`` and ``p2``. At the default camera a pixel is about a centimetre.

    Args:
        q: Per-head Q ``(B, 4, N)`` over ``N`` locations (points or pixels).
        pixels: Their pixels ``(B, N, 2)``.
        allowed: Optional bool ``(B, N)``: where the best location may lie.
        batch: ``p1``, ``p2`` ``(B, 2)`` and ``heatmap_valid`` ``(B, 4)`` (which heads the
            executed primitive used).

    Returns:
        ``{head: (M,) distances}`` for each head that ``M > 0`` items used.
    """
    if allowed is not None:
        q = q.masked_fill(~allowed[:, None, :], float("-inf"))
    best = q.argmax(-1)  # (B, 4)
    rows = torch.arange(len(q), device=q.device)[:, None]
    chosen = pixels[rows, best]  # (B, 4, 2)
    to_p1 = (chosen - batch["p1"][:, None, :]).norm(dim=-1)
    to_p2 = (chosen - batch["p2"][:, None, :]).norm(dim=-1)
    errors = {}
    for k, head in enumerate(HEADS):
        use = batch["heatmap_valid"][:, k].bool()
        if not use.any():
            continue
        error = {"pick": to_p1, "place": to_p2}.get(head, torch.minimum(to_p1, to_p2))[:, k]
        errors[head] = error[use]
    return errors


def value_loss(logits: Tensor, targets: Tensor, mask: Tensor) -> Tensor:
    """Masked mean BCE-with-logits of NN_Q over pairs: ``(B, P)`` each -> scalar."""
    return (F.binary_cross_entropy_with_logits(logits, targets, reduction="none") * mask).sum() / mask.sum().clamp_min(1)


def balanced_class_weights(primitive: Tensor, reward: Tensor, annotated: Tensor, reward_threshold: float,
                           gate_scope: str = "self_supervised") -> Tensor:
    """W_class from a label mix: the inverse frequency of each primitive among the labels that
    :func:`class_gate` lets through, normalised so that their mean weight is 1.

    .. math::
        W_c = \\frac{n}{K n_c}

    with ``n_c`` the gated labels of class ``c``, ``n`` all gated labels and ``K`` the classes that
    occur (scikit-learn's ``"balanced"``), so every occurring class carries the same total weight
    and the class term keeps the scale that ``lambda_class`` was set for. Each label counts once
    whatever its source (the source weight is the separate factor ``w_annot``). A class with no
    gated label weighs 1: it is never a training target, and 1 leaves it neutral elsewhere.

    Shapes:
        ``primitive``/``reward``/``annotated`` ``(B,)`` -> ``(4,)`` float32, primitives in
        :data:`PRIMITIVES` order.
    """
    gate = class_gate(primitive, reward, annotated, reward_threshold, gate_scope)
    counts = torch.bincount(primitive[gate], minlength=len(PRIMITIVES)).float()
    present = counts > 0
    weights = torch.ones(len(PRIMITIVES))
    weights[present] = counts.sum() / (present.sum() * counts[present])
    return weights


def class_loss(logits: Tensor, primitive: Tensor, reward: Tensor, annotated: Tensor, class_weights: Tensor | Sequence[float],
               reward_threshold: float, self_supervised_weight: float, gate_scope: str = "self_supervised") -> Tensor:
    """The paper's class loss (eq. class_loss): the cross-entropy weighted per class by
    ``class_weights`` (W_class), only on the items of :func:`class_gate`, self-supervised items
    weighted by ``self_supervised_weight`` (w_annot).

    .. math::
        L_c = \\frac{1}{|G|} \\sum_{i \\in G} w_{annot,i} W_{class}[y_i] \\operatorname{CE}(z_i, y_i)

    Shapes:
        ``logits (B, 4)``, ``primitive``/``reward``/``annotated`` ``(B,)``, ``class_weights (4,)``
        -> scalar (mean over the gated items ``G``).
    """
    use = class_gate(primitive, reward, annotated, reward_threshold, gate_scope)
    sample_weight = torch.where(annotated, 1.0, self_supervised_weight).to(logits) * use
    weight = torch.as_tensor(class_weights, dtype=logits.dtype, device=logits.device)
    ce = F.cross_entropy(logits, primitive, weight=weight, reduction="none")
    return (ce * sample_weight).sum() / use.sum().clamp_min(1)


def _keep_w_class_absent_from_state(module: nn.Module, state_dict: dict, prefix: str, *args) -> None:
    """Checkpoints written before W_class became a buffer load with the weights their
    ``class_weights`` setting gives."""
    state_dict.setdefault(prefix + "w_class", module.w_class.detach().clone())


#: The groups of loss terms: the four heatmap terms, NN_Q's value term, the class term and the
#: coverage head's term.
LOSS_TERMS: tuple[str, ...] = ("heatmap", "value", "class", "coverage")


class BimanualValueTask(L.LightningModule):
    """The loss, optimiser and logging of a per-head value network trained on
    ``GarmentDataModule(mode="transitions")``: FCBV-Net and the Sim-SF baseline.

    The loss and optimiser settings are this class's arguments, in one place for both
    networks; a subclass takes its own arguments plus ``**loss_settings``, passes those on to
    ``super().__init__`` (LightningCLI and the checkpoints see one flat list of arguments either
    way), lists in ``hparams_ignore`` its arguments that it stores itself as plain data, keeps
    ``pair_head`` (NN_Q) and ``net_config`` (with ``image_size``) and implements three hooks:

    - :meth:`forward_batch`: ``logits (B, 4)``, ``q (B, 4, N)``, ``descriptors (B, 4, N, 11)``
      of a batch, over ``N`` locations (points or pixels);
    - :meth:`heatmap_images`: the Q logits on the image plane ``(B, 4, S, S)`` and the garment
      pixels that carry them ``(B, 4, S, S)`` (the loss reads the logits there only:
      ``heatmap_average``);
    - :meth:`pair_locations`: the locations' pixels ``(B, N, 2)`` and where random pairs may be
      drawn (``(B, N)`` bool or ``None`` for everywhere).

    Args:
        lambda_heatmap: Per-head weights lambda_h (Fling, Pick, Place, Drag); the paper names
            no value. Our choice: 2500 each, as lambda_v: with 1 the value term outweighs the
            heatmaps ~300x and the Q maps do not even fit 8 transitions (docs/training.md).
        lambda_value: Paper: 2500.
        lambda_class: Paper: 80.
        class_reward_threshold: Paper: the class loss only where r > 0.3.
        class_gate_scope: Which labels that reward gate applies to: ``"self_supervised"``
            (our choice: annotated labels always count, since with our reward no Drag and
            almost no PickPlace of the oracle clears r > 0.3; :mod:`fcbv.data.labels`) or
            ``"all"`` (the paper's wording).
        self_supervised_class_weight: Paper: self-supervised class terms x 0.01.
        done_coverage: ``None`` (paper: the class target is the executed primitive) or a
            coverage: annotated labels of states at or above it are Done for the class loss and
            W_class (:func:`fcbv.data.labels.class_targets`; our choice, an ablation switch: the
            oracle acts on to 0.92 with late actions a learned policy does not place as well).
        class_weights: W_class, the CE weight per primitive (Fling, Drag, PickPlace, Done): four
            numbers, or ``"balanced"``, the inverse frequency of the labels that the class loss
            uses in the training split (:func:`balanced_class_weights`), computed at the start of
            every fit from the DataModule's :meth:`~fcbv.data.datamodule.GarmentDataModule.train_labels`.
            Our reading of the paper's "static tensor with per-class weights to address data
            imbalance", which gives no numbers. The weights in use are the buffer ``w_class``, so
            checkpoints carry them (ones until a fit computes them; a fit without such a
            DataModule, e.g. with online data, keeps them and warns). Our earlier choice: 1 each.
        annotated_weights: Paper: W_dyn range [w_min, w_max] = [0.5, 1] for annotated labels.
        self_supervised_weights: Paper: [0.04, 1].
        dynamic_weight: The map W_dyn is built from: ``"prediction"`` (paper: the projected
            predicted map, detached) or ``"target"`` (our earlier choice); :func:`heatmap_bce`.
        heatmap_average: Where the heatmap BCE is taken (:func:`heatmap_bce`): ``"cell_max"``
            (our choice: the covered pixels, each against the largest target of the pixels nearest
            to it, so a place target on bare table lands on the garment next to it),
            ``"covered"`` (our earlier choice: the covered pixels, each against its own target) or
            ``"image"`` (the paper's whole plane read literally, off-garment pixels taking the
            nearest covered pixel's prediction; trains worse, see :func:`heatmap_bce`).
        negative_pairs: Random point pairs per sample with value target 0; our choice.
        mixed_pairs: Pairs of one executed point and one random point, target 0; our choice.
        pair_min_pixels: Random points are at least this far (pixels) from the executed ones;
            our choice (three heatmap sigmas).
        lr, weight_decay, lr_gamma: Paper: Adam 4e-4, 1e-6, ExponentialLR 0.97 per epoch.
        logged_heatmaps: Validation heatmaps logged as images (W&B) per epoch.
        lambda_coverage: Weight of the coverage head's term ``MSE(estimate, coverage_before)``
            (our addition, :class:`CoverageHead`); 0 (the paper) for a network without one.
        init_weights: ``None``, or a checkpoint of this network whose weights a fit starts from
            (loaded when the fit sets up; modules it lacks must be in ``trainable``). The
            checkpoint this fit writes does not need the file again.
        trainable: ``None`` (every module trains but the frozen F_feat), or the names of the
            modules that train (e.g. ``[coverage_head]``): the others keep their weights and
            stay in eval mode, so their batch-norm statistics do not move either. With
            ``init_weights``, a head fitted onto a trained network that acts exactly as before.
    """

    hparams_ignore: tuple[str, ...] = ()
    #: Per loss group (:data:`LOSS_TERMS`), the child modules whose weights it reaches; ``None``:
    #: not declared, so every training step computes every group (:meth:`trained_terms`).
    TERM_MODULES: dict[str, frozenset[str]] | None = None

    def __init__(
        self,
        lambda_heatmap: tuple[float, float, float, float] = (2500.0, 2500.0, 2500.0, 2500.0),
        lambda_value: float = 2500.0,
        lambda_class: float = 80.0,
        class_reward_threshold: float = 0.3,
        class_gate_scope: Literal["self_supervised", "all"] = "self_supervised",
        self_supervised_class_weight: float = 0.01,
        done_coverage: float | None = None,
        class_weights: tuple[float, float, float, float] | Literal["balanced"] = "balanced",
        annotated_weights: tuple[float, float] = (0.5, 1.0),
        self_supervised_weights: tuple[float, float] = (0.04, 1.0),
        dynamic_weight: Literal["prediction", "target"] = "prediction",
        heatmap_average: HeatmapAverage = "cell_max",
        negative_pairs: int = 4,
        mixed_pairs: int = 4,
        pair_min_pixels: float = 12.0,
        lr: float = 4e-4,
        weight_decay: float = 1e-6,
        lr_gamma: float = 0.97,
        logged_heatmaps: int = 4,
        lambda_coverage: float = 0.0,
        init_weights: str | None = None,
        trainable: list[str] | None = None,
    ) -> None:
        super().__init__()
        check_done_coverage(done_coverage)
        if lambda_coverage < 0:
            raise ValueError(f"lambda_coverage must be >= 0, got {lambda_coverage}")
        if trainable is not None and (isinstance(trainable, str) or not trainable):
            raise ValueError(f"trainable must be None or a non-empty list of module names, got {trainable!r}")
        if dynamic_weight not in ("prediction", "target"):
            raise ValueError(f"dynamic_weight must be 'prediction' or 'target', got {dynamic_weight!r}")
        if heatmap_average not in ("cell_max", "covered", "image"):
            raise ValueError(f"heatmap_average must be 'cell_max', 'covered' or 'image', got {heatmap_average!r}")
        # collects the subclass's arguments too (Lightning walks the __init__ frames up)
        self.save_hyperparameters(ignore=list(self.hparams_ignore))
        # heads of each primitive's two points, by primitive index (Done: unused, masked)
        pairs = [[HEADS.index(h) for h in PRIMITIVE_HEADS.get(p, ("fling", "fling"))] for p in PRIMITIVES]
        self.register_buffer("pair_heads", torch.tensor(pairs), persistent=False)
        if class_weights == "balanced":
            w_class = torch.ones(len(PRIMITIVES))  # until on_fit_start computes them
        elif not isinstance(class_weights, str) and len(class_weights) == len(PRIMITIVES):
            w_class = torch.tensor([float(w) for w in class_weights])
        else:
            raise ValueError(f"class_weights must be 'balanced' or {len(PRIMITIVES)} numbers (Fling, Drag, PickPlace, Done), "
                             f"got {class_weights!r}")
        self.register_buffer("w_class", w_class)
        self.register_load_state_dict_pre_hook(_keep_w_class_absent_from_state)

    def on_fit_start(self) -> None:
        """``class_weights="balanced"``: W_class from the training split's labels."""
        if self.hparams.class_weights != "balanced":
            return
        train_labels = getattr(self.trainer.datamodule, "train_labels", None)
        labels = train_labels() if train_labels is not None else None
        if labels is None:
            rank_zero_warn("class_weights='balanced' takes the training split's labels from a GarmentDataModule of offline "
                           f"transitions; this fit has none, so W_class stays {self.w_class.tolist()}")
            return
        labels = {k: torch.as_tensor(v) for k, v in labels.items()}
        weights = balanced_class_weights(self.class_targets(labels), labels["reward"], labels["annotated"], self.hparams.class_reward_threshold,
                                         self.hparams.class_gate_scope)
        self.w_class.copy_(weights)
        rank_zero_info("W_class (balanced over the training labels, " + ", ".join(p.value for p in PRIMITIVES) + "): "
                       + ", ".join(f"{w:.3g}" for w in weights.tolist()))

    def check_coverage_head(self) -> None:
        """A coverage head needs its loss term and a loss term needs the head; a subclass calls
        this once its modules exist."""
        head = getattr(self, "coverage_head", None) is not None
        if head and self.hparams.lambda_coverage <= 0:
            raise ValueError("this network has a coverage head (net.coverage_mlp) but lambda_coverage is 0: set lambda_coverage > 0")
        if not head and self.hparams.lambda_coverage > 0:
            raise ValueError(f"lambda_coverage is {self.hparams.lambda_coverage} but the network has no coverage head: "
                             "set net.coverage_mlp")

    # ------------------------------------------------------------------ fine-tuning
    def frozen_modules(self) -> list[str]:
        """The child modules that ``trainable`` leaves out (none when it is ``None``); a name
        of ``trainable`` that is no child module is an error."""
        names = [name for name, _ in self.named_children()]
        if self.hparams.trainable is None:
            return []
        unknown = [n for n in self.hparams.trainable if n not in names]
        if unknown:
            raise ValueError(f"trainable names modules this network lacks: {unknown} (its modules: {names})")
        return [n for n in names if n not in self.hparams.trainable]

    def train(self, mode: bool = True) -> "BimanualValueTask":
        """As :meth:`torch.nn.Module.train`, with the modules that ``trainable`` leaves out kept
        in eval mode."""
        super().train(mode)
        for name in self.frozen_modules():
            getattr(self, name).eval()
        return self

    def start_fine_tuning(self) -> None:
        """``init_weights`` loaded (modules it lacks must train) and the modules that
        ``trainable`` leaves out frozen; called when a fit sets up, before the optimiser is built."""
        frozen = self.frozen_modules()
        path = self.hparams.init_weights
        if path is not None:
            _, state = read_lightning_checkpoint(path, type(self).__name__)
            result = self.load_state_dict(state, strict=False)
            fresh = sorted({key.split(".")[0] for key in result.missing_keys})
            untrained = [name for name in fresh if self.hparams.trainable is None or name not in self.hparams.trainable]
            if result.unexpected_keys or untrained:
                raise ValueError(f"init_weights {path}: does not fit this network (modules without weights that do not train: "
                                 f"{untrained}; weights this network lacks: {result.unexpected_keys[:5]})")
            rank_zero_info(f"weights from {path}" + (f"; fresh: {', '.join(fresh)}" if fresh else ""))
        for name in frozen:
            for parameter in getattr(self, name).parameters():
                parameter.requires_grad_(False)
        if frozen:
            self.train(self.training)
            rank_zero_info(f"training only {', '.join(self.hparams.trainable)}; frozen: {', '.join(frozen)}")

    def setup(self, stage: str) -> None:
        """A fit starts with :meth:`start_fine_tuning`."""
        if stage == "fit":
            self.start_fine_tuning()

    # ------------------------------------------------------------------ hooks
    def forward_batch(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        raise NotImplementedError

    def heatmap_images(self, batch: dict[str, Tensor], out: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        raise NotImplementedError

    def pair_locations(self, batch: dict[str, Tensor], out: dict[str, Tensor]) -> tuple[Tensor, Tensor | None]:
        raise NotImplementedError

    # ------------------------------------------------------------------ shared
    def class_targets(self, batch: dict[str, Tensor]) -> Tensor:
        """The primitive class targets ``(B,)`` of a batch (or of the training labels):
        :func:`~fcbv.data.labels.class_targets` with this task's ``done_coverage``."""
        if self.hparams.done_coverage is None:
            return batch["primitive"]
        return class_targets(batch["primitive"], batch["coverage_before"], batch["annotated"].bool(), self.hparams.done_coverage)

    def pair_values(self, d1: Tensor, d2: Tensor) -> Tensor:
        """NN_Q logits for descriptor pairs ``(..., 11)``, ``(..., 11)`` -> ``(...)``."""
        return self.pair_head(torch.cat([d1, d2], dim=-1))

    def _pair_batch(self, batch: dict[str, Tensor], d: Tensor, pixels: Tensor, allowed: Tensor | None = None):
        h = self.hparams
        return pair_batch(d, pixels, batch, self.pair_heads, self.net_config.image_size, h.negative_pairs, h.mixed_pairs,
                          h.pair_min_pixels, allowed)

    def losses(self, batch: dict[str, Tensor], terms: set[str] | None = None) -> tuple[dict[str, Tensor], dict[str, Tensor]]:
        """The loss terms of a batch, and the network outputs: every term, or only the groups
        named in ``terms`` (of :data:`LOSS_TERMS`; ``"heatmap"`` is the four heads' terms)."""
        h = self.hparams
        wanted = set(LOSS_TERMS) if terms is None else set(terms)
        out = self.forward_batch(batch)
        annotated = batch["annotated"].bool()
        result: dict[str, Tensor] = {}
        total = out["q"].new_zeros(())
        if "heatmap" in wanted:
            image, covered = self.heatmap_images(batch, out)
            per_head = heatmap_bce(image, covered, batch["heatmaps"], batch["heatmap_valid"], annotated, h.annotated_weights,
                                   h.self_supervised_weights, h.dynamic_weight, h.heatmap_average)
            counts = batch["heatmap_valid"].sum(0).clamp_min(1)
            heatmap_terms = per_head.sum(0) / counts  # mean over the items that have each head
            result.update({f"heatmap_{name}": heatmap_terms[i] for i, name in enumerate(HEADS)})
            total = total + sum(w * heatmap_terms[i] for i, w in enumerate(h.lambda_heatmap))
        if "value" in wanted:
            pairs, targets, mask = self._pair_batch(batch, out["descriptors"], *self.pair_locations(batch, out))
            result["value"] = value_loss(self.pair_head(pairs), targets, mask)
            total = total + h.lambda_value * result["value"]
        if "class" in wanted:
            result["class"] = class_loss(out["logits"], self.class_targets(batch), batch["reward"], annotated, self.w_class,
                                         h.class_reward_threshold, h.self_supervised_class_weight, h.class_gate_scope)
            total = total + h.lambda_class * result["class"]
        if "coverage" in wanted and "coverage" in out:
            result["coverage"] = F.mse_loss(out["coverage"], batch["coverage_before"].to(out["coverage"]))
            total = total + h.lambda_coverage * result["coverage"]
        result["loss"] = total
        return result, out

    def trained_terms(self) -> set[str] | None:
        """The loss groups a training step computes: ``None`` (all) unless ``trainable`` names
        the modules that train, then the groups that reach one of them (:attr:`TERM_MODULES`).
        A group that reaches none is a constant of the fit (no gradient), so leaving it out
        changes no update; the validation step still computes every group."""
        if self.hparams.trainable is None or self.TERM_MODULES is None:
            return None
        trained = set(self.hparams.trainable)
        return {term for term, modules in self.TERM_MODULES.items() if modules & trained}

    def training_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        terms, _ = self.losses(batch, self.trained_terms())
        self.log_dict({f"train/{k}": v for k, v in terms.items() if k != "loss"}, batch_size=len(batch["reward"]))
        self.log("train/loss", terms["loss"], batch_size=len(batch["reward"]), prog_bar=True)
        return terms["loss"]

    def validation_step(self, batch: dict[str, Tensor], batch_idx: int) -> None:
        terms, out = self.losses(batch)
        size = len(batch["reward"])
        self.log_dict({f"val/{k}": v for k, v in terms.items()}, batch_size=size)
        accuracy = (out["logits"].argmax(-1) == self.class_targets(batch)).float().mean()
        self.log("val/primitive_accuracy", accuracy, batch_size=size, prog_bar=True)
        if "coverage" in out:
            self.log("val/coverage_mae", (out["coverage"] - batch["coverage_before"]).abs().mean(), batch_size=size)
        pixels, allowed = self.pair_locations(batch, out)
        for head, error in grasp_errors(out["q"], pixels, allowed, batch).items():
            self.log(f"val/grasp_px_{head}", error.mean(), batch_size=len(error))
        if batch_idx == 0 and self.hparams.logged_heatmaps > 0:
            self._log_heatmaps(batch, out)

    def _log_heatmaps(self, batch: dict[str, Tensor], out: dict[str, Tensor]) -> None:
        log_image = getattr(self.logger, "log_image", None)
        if log_image is None:
            return
        image, covered = self.heatmap_images(batch, out)
        predicted = torch.sigmoid(image.masked_fill(~covered, -30.0))
        images, captions = [], []
        for i in range(min(self.hparams.logged_heatmaps, len(batch["reward"]))):
            k = int(batch["heatmap_valid"][i].float().argmax())
            images.append(torch.cat([predicted[i, k], batch["heatmaps"][i, k]], dim=1).detach().cpu().numpy())
            captions.append(f"{HEADS[k]}: predicted | target (r={float(batch['reward'][i]):.2f})")
        log_image(key="val/heatmaps", images=images, caption=captions)

    def configure_optimizers(self):
        trainable = [p for p in self.parameters() if p.requires_grad]
        optimizer = torch.optim.Adam(trainable, lr=self.hparams.lr, weight_decay=self.hparams.weight_decay)
        scheduler = torch.optim.lr_scheduler.ExponentialLR(optimizer, gamma=self.hparams.lr_gamma)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler, "interval": "epoch"}}


class CoordinateFeatures(nn.Module):
    """The ablation without F_feat: each point's centred coordinates stand where its features
    would (``D = 3``), so the decoder sees geometry and colour only.

    Shapes:
        ``points (B, N, 3)`` -> ``(B, N, 3)``.
    """

    dim = 3
    use_rgb = False

    def forward(self, points: Tensor, colors: Tensor | None = None, sample_indices: list[Tensor] | None = None) -> Tensor:
        return centred_frame(points)


class CanonicalFeatures(nn.Module):
    """The privileged upper bound of F_feat: each point's canonical coordinates ``(u, v, side)``
    on the flat garment (which the simulator knows and no camera gives) stand where its features
    would (``D = 3``): a perfect dense correspondence, the same on every garment and in every
    state. Like F_feat's output they travel with the points through the augmentation (not
    turned or mirrored). A policy of it runs only where observations carry canonical
    coordinates (the simulator's), and it does not export.

    Shapes:
        ``canonical (B, N, 3)`` -> ``(B, N, 3)``.
    """

    dim = 3
    use_rgb = False

    def forward(self, canonical: Tensor) -> Tensor:
        return canonical


#: What fills the feature channels of ``X_in``: the export's trained F_feat, the same network
#: with freshly drawn weights (frozen too), the points' coordinates, or (privileged) the points'
#: canonical coordinates.
INPUT_FEATURES: tuple[str, ...] = ("f_feat", "random", "xyz", "canonical")
#: Which cloud F_feat reads in training: the one the camera gave (its per-point features then
#: move with the augmented points), or the augmented one.
FEATURE_FRAMES: tuple[str, ...] = ("observed", "augmented")


class FCBVNet(BimanualValueTask):
    """FCBV-Net, with the loss of :class:`BimanualValueTask`, trained on
    ``GarmentDataModule(mode="transitions")``.

    Args:
        features: Path of the frozen F_feat export (``fcbv features export``). A checkpoint
            holds F_feat's weights and config too (``features_network``), so
            :meth:`load_checkpoint` needs no file. Not used with ``input_features="xyz"``.
        features_network, features_use_rgb, features_principal_frame: F_feat's config; filled
            from the export.
        net: Network sizes.
        input_features: ``"f_feat"`` (the paper), or an ablation that measures what the
            features are worth: ``"random"`` (the export's network with weights drawn afresh
            from ``features_seed``, frozen), ``"xyz"`` (centred coordinates in place of
            features; ``net.decoder.in_channels`` is then 3 + 3) or ``"canonical"`` (the
            points' canonical coordinates, :class:`CanonicalFeatures`: the upper bound of a
            perfect F_feat; needs transitions and observations that carry them; 3 + 3).
        features_frame: ``"observed"`` (our choice): F_feat reads the cloud as observed and
            its per-point features travel with the augmented points, so the frozen network,
            trained on clouds as the camera gives them, never sees a turned or mirrored
            cloud; at inference the two frames are the same. ``"augmented"``: F_feat reads the
            augmented cloud (our earlier choice).
        features_seed: Seed of the ``"random"`` ablation's weights.
        loss_settings: The loss and optimiser settings of :class:`BimanualValueTask`.
    """

    hparams_ignore = ("net", "features_network", "features_use_rgb", "features_principal_frame")
    # F_feat (``features``) is frozen; the Q maps, embeddings and pooled features come from the decoder
    TERM_MODULES = {"heatmap": frozenset({"decoder"}), "value": frozenset({"decoder", "pair_head"}),
                    "class": frozenset({"decoder", "primitive_head"}), "coverage": frozenset({"coverage_head"})}

    def __init__(
        self,
        features: str | None = None,
        net: FCBVConfig = FCBVConfig(),
        features_network: dict | None = None,
        features_use_rgb: bool = False,
        features_principal_frame: bool = False,
        input_features: str = "f_feat",
        features_frame: str = "observed",
        features_seed: int = 0,
        **loss_settings,
    ) -> None:
        super().__init__(**loss_settings)
        if input_features not in INPUT_FEATURES:
            raise ValueError(f"input_features must be one of {INPUT_FEATURES}, got {input_features!r}")
        if features_frame not in FEATURE_FRAMES:
            raise ValueError(f"features_frame must be one of {FEATURE_FRAMES}, got {features_frame!r}")
        if input_features == "xyz":
            self.features = CoordinateFeatures()
        elif input_features == "canonical":
            self.features = CanonicalFeatures()
        elif features is not None:
            self.features = load_frozen_features(features)
            if input_features == "random":
                with torch.random.fork_rng():
                    torch.manual_seed(features_seed)
                    fresh = FeatureExtractor.from_settings(self.features.extractor.settings())
                self.features = FrozenFeatures(fresh)
        elif features_network is not None:  # rebuilt from a checkpoint; its weights follow
            self.features = FrozenFeatures(FeatureExtractor(PointNet2Config(**features_network), features_use_rgb,
                                                            features_principal_frame))
        else:
            raise ValueError("FCBVNet needs features: the path of a frozen F_feat export (fcbv features export)")
        # plain data only, so that checkpoints load with weights_only
        self.hparams["net"] = asdict(net)
        extractor = getattr(self.features, "extractor", None)
        self.hparams["features_network"] = None if extractor is None else asdict(extractor.network_config)
        self.hparams["features_use_rgb"] = self.features.use_rgb
        self.hparams["features_principal_frame"] = extractor is not None and extractor.principal_frame
        self.net_config = net
        expected = 3 + self.features.dim + 3 * net.input_xyz
        if net.decoder.in_channels != expected:
            what = "3 + D + 3 (input_xyz)" if net.input_xyz else "3 + D"
            raise ValueError(f"net.decoder.in_channels must be {what} = {expected} for this F_feat, got {net.decoder.in_channels}")
        self.decoder = ValueDecoder(net)
        self.primitive_head = PrimitiveHead(net.decoder.set_abstractions[-1].mlp[-1], net.primitive_mlp)
        self.pair_head = PairValueHead(net.descriptor_dim, net.pair_mlp)
        self.coverage_head = None if net.coverage_mlp is None else CoverageHead(net.coverage_mlp)
        self.check_coverage_head()

    # ------------------------------------------------------------------ inference
    @property
    def needs_canonical(self) -> bool:
        """Whether :meth:`forward` reads the points' canonical coordinates (``input_features:
        canonical``)."""
        return isinstance(self.features, CanonicalFeatures)

    def forward(self, points: Tensor, colors: Tensor, pixels: Tensor, feature_samples: list[Tensor] | None = None,
                decoder_samples: list[Tensor] | None = None, feature_points: Tensor | None = None,
                canonical: Tensor | None = None) -> dict[str, Tensor]:
        """``points``/``colors`` ``(B, N, 3)`` (colors in [0, 1]), ``pixels`` ``(B, N, 2)`` ->
        ``logits (B, 4)``, ``q (B, 4, N)``, ``embedding (B, 4, N, M_e)``, ``descriptors
        (B, 4, N, 11)``; heads in :data:`~fcbv.data.datamodule.HEADS` order. The farthest-point
        samples of F_feat's and the decoder's levels are drawn here unless given (an exported
        graph takes them as inputs). ``feature_points`` ``(B, N, 3)``: the same points in the
        frame F_feat reads them in (training: before the augmentation); default ``points``.
        ``canonical`` ``(B, N, 3)``: the points' canonical coordinates, read only (and then
        required) with ``input_features: canonical``."""
        if points.ndim != 3 or points.shape[-1] != 3 or colors.shape != points.shape or pixels.shape[:2] != points.shape[:2]:
            raise ValueError(f"expected points and colors (B, N, 3) and pixels (B, N, 2), got {tuple(points.shape)}, "
                             f"{tuple(colors.shape)}, {tuple(pixels.shape)}")
        if feature_points is not None and feature_points.shape != points.shape:
            raise ValueError(f"feature_points must match points {tuple(points.shape)}, got {tuple(feature_points.shape)}")
        cfg = self.net_config
        if self.needs_canonical:
            if canonical is None or canonical.shape != points.shape:
                got = None if canonical is None else tuple(canonical.shape)
                raise ValueError(f"input_features canonical reads each point's canonical coordinates (B, N, 3) like points "
                                 f"{tuple(points.shape)}, got {got}: collect the transitions again (they record them), "
                                 "and act on the simulator's observations")
            f = self.features(canonical)
        else:
            if feature_points is None or isinstance(self.features, CoordinateFeatures):
                feature_points = points  # the xyz ablation's coordinates are the decoder's geometry
            f = self.features(feature_points, colors, feature_samples)
        parts = [(colors - cfg.rgb_mean) / cfg.rgb_std, f]
        if cfg.input_xyz:  # where on the garment a point lies, which the set abstractions see only relative to their centres
            parts.append(points - points.mean(dim=1, keepdim=True))
        x_in = torch.cat(parts, dim=-1)
        q, embedding, (x_last, pos_last) = self.decoder(points, x_in, decoder_samples)
        out = {
            "logits": self.primitive_head(x_last, pos_last),
            "q": q,
            "embedding": embedding,
            "descriptors": descriptors(q, embedding, pixels, cfg.image_size),
        }
        if self.coverage_head is not None:
            out["coverage"] = self.coverage_head(points)
        return out

    # ------------------------------------------------------------------ sampling plans
    def sampling_plan(self) -> SamplingPlan:
        """How F_feat and the value decoder sample their levels, for the DataModule to draw per
        item (:mod:`fcbv.models.plans`): the decoder reads the item's ``points``; F_feat the
        cloud :meth:`forward_batch` hands it (``feature_points`` with ``features_frame:
        observed``, else ``points``), in its principal frame if it has one. The ``xyz``
        ablation has no F_feat levels."""
        networks = {"decoder_samples": NetworkPlan("points", self.decoder.trunk.sample_counts)}
        extractor = getattr(self.features, "extractor", None)
        if extractor is not None:
            cloud = "feature_points" if self.hparams.features_frame == "observed" else "points"
            networks = {"feature_samples": NetworkPlan(cloud, extractor.network.sample_counts, extractor.principal_frame),
                        **networks}
        return SamplingPlan(networks)

    def setup(self, stage: str) -> None:
        """Hands :meth:`sampling_plan` to the trainer's DataModule, where it has
        ``use_sampling_plan`` (:class:`~fcbv.data.datamodule.GarmentDataModule`; its
        ``transitions.sampling_plans`` says whether it draws them). Lightning runs this after
        the DataModule's ``setup`` and before it builds a loader."""
        use = getattr(self.trainer.datamodule, "use_sampling_plan", None)
        if callable(use):
            use(self.sampling_plan())
        super().setup(stage)

    def batch_samples(self, batch: dict[str, Tensor]) -> tuple[list[Tensor] | None, list[Tensor] | None]:
        """The batch's ``feature_samples`` and ``decoder_samples`` (each ``[(B, S_k)]`` or
        ``None``: the network samples itself), checked against the networks' levels."""
        batch_size, count = batch["points"].shape[:2]
        feature, decoder = batch.get("feature_samples"), batch.get("decoder_samples")
        extractor = getattr(self.features, "extractor", None)
        if feature is not None and extractor is not None:
            check_samples("feature_samples", feature, extractor.network.sample_counts, batch_size, count)
        if decoder is not None:
            check_samples("decoder_samples", decoder, self.decoder.trunk.sample_counts, batch_size, count)
        return feature, decoder

    # ------------------------------------------------------------------ loss hooks
    def forward_batch(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """:meth:`forward` on a DataModule batch, with its sampling plan where it has one
        (:meth:`batch_samples`)."""
        observed = batch.get("feature_points") if self.hparams.features_frame == "observed" else None
        feature, decoder = self.batch_samples(batch)
        return self(batch["points"], batch["colors"], batch["pixels"], feature, decoder, feature_points=observed,
                    canonical=batch.get("canonical"))

    def heatmap_images(self, batch: dict[str, Tensor], out: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        """The per-point Q of every head projected onto the plane (the max where points share a
        pixel): ``(B, 4, S, S)`` logits and the pixels some point lands in."""
        return self._project(out["q"], batch["pixels"], batch["heatmaps"].shape[-1])

    def pair_locations(self, batch: dict[str, Tensor], out: dict[str, Tensor]) -> tuple[Tensor, None]:
        return batch["pixels"], None

    @staticmethod
    def _project(q: Tensor, pixels: Tensor, size: int) -> tuple[Tensor, Tensor]:
        batch, heads, count = q.shape
        image, covered = project_to_image(q.reshape(batch * heads, count), pixels.repeat_interleave(heads, 0), size)
        return image.reshape(batch, heads, size, size), covered.reshape(batch, heads, size, size)

    def heatmap_loss(self, q: Tensor, pixels: Tensor, targets: Tensor, valid: Tensor, annotated: Tensor) -> Tensor:
        """:func:`heatmap_bce` of the projected Q maps ``q (B, 4, N)`` at ``pixels (B, N, 2)``:
        ``(B, 4)`` losses (0 where the head has no target)."""
        h = self.hparams
        image, covered = self._project(q, pixels, targets.shape[-1])
        return heatmap_bce(image, covered, targets, valid, annotated, h.annotated_weights, h.self_supervised_weights,
                           h.dynamic_weight, h.heatmap_average)

    def _pair_batch(self, batch: dict[str, Tensor], d: Tensor, pixels: Tensor | None = None,
                    allowed: Tensor | None = None) -> tuple[Tensor, Tensor, Tensor]:
        """:func:`pair_batch` over the cloud's points (``pixels`` defaults to the batch's)."""
        return super()._pair_batch(batch, d, batch["pixels"] if pixels is None else pixels, allowed)

    @classmethod
    def load_checkpoint(cls, path, map_location: str | torch.device = "cpu") -> "FCBVNet":
        """A trained FCBVNet from a Lightning checkpoint alone, read with ``weights_only`` (no
        code runs on load) and in eval mode; errors name the file."""
        hparams, state = read_lightning_checkpoint(path, "FCBVNet", map_location)
        if "net" not in hparams or ("features_network" not in hparams and hparams.get("input_features") not in ("xyz", "canonical")):
            raise ValueError(f"{path}: not an FCBVNet checkpoint (its hyper-parameters lack net/features_network)")
        hparams["features"] = None
        hparams["net"] = FCBVConfig(**hparams["net"])
        model = cls(**hparams)
        model.load_state_dict(state)
        return model.eval()
