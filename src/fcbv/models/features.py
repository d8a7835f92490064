"""F_feat, the dense geometric feature extractor, and its self-supervised pre-trainer.

F_feat is a PointNet++ segmentation network giving ``D`` (paper: 512) L2-normalised features
per point. :class:`FeaturePretrainer` trains it with the paper's contrastive losses: L_CD pulls
together the features of corresponding points on two deformations of one garment, L_CO on two
garments matched by canonical coordinates, each an InfoNCE over the dot-product similarity
divided by a temperature with ``M - 1`` negatives drawn from the other cloud. Negatives closer
to the anchor's correspondence than ``negative_min_distance`` in canonical coordinates are left
out, so near-correspondences are not pushed away. An optional term, L_can (our choice, off in
the paper's recipe), regresses every point's canonical coordinates from its features through a
linear probe, so the features must say where on the flat garment a point lies. After
pre-training F_feat is exported alone (:func:`export_features`, without the probe) and loaded
frozen (:func:`load_frozen_features`) everywhere downstream.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import lightning as L
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from fcbv.io import atomic_write_bytes
from fcbv.models.ops import centred_frame, gather_points
from fcbv.models.pointnet2 import PointNet2, PointNet2Config


class FeatureExtractor(nn.Module):
    """F_feat: ``points (B, N, 3)`` [, ``colors (B, N, 3)`` in [0, 1]] -> ``(B, N, D)`` unit
    features.

    The cloud is centred on its mean, so features do not depend on where the garment lies on
    the table; xyz (and rgb when ``use_rgb``) are the per-point input features. With
    ``principal_frame`` the centred cloud is also turned about the table's normal into its xy
    principal axes (:func:`~fcbv.models.ops.principal_turn`), so features do not depend on the
    garment's turn either.
    """

    def __init__(self, network: PointNet2Config | None = None, use_rgb: bool = False, principal_frame: bool = False) -> None:
        super().__init__()
        network = network or PointNet2Config()
        expected = 6 if use_rgb else 3
        if network.in_channels != expected:
            raise ValueError(f"use_rgb={use_rgb} gives {expected} input channels but network.in_channels is {network.in_channels}")
        self.network_config, self.use_rgb, self.principal_frame = network, use_rgb, principal_frame
        self.network = PointNet2(network)

    @property
    def dim(self) -> int:
        return self.network_config.out_channels

    def settings(self) -> dict:
        """What builds this F_feat again, as plain data (:meth:`from_settings`)."""
        return {"network": asdict(self.network_config), "use_rgb": self.use_rgb, "principal_frame": self.principal_frame}

    @classmethod
    def from_settings(cls, settings: dict) -> "FeatureExtractor":
        """An untrained F_feat built from :meth:`settings` (or an export's payload)."""
        # exports written before principal frames existed have none
        return cls(PointNet2Config(**settings["network"]), settings["use_rgb"], settings.get("principal_frame", False))

    def forward(self, points: Tensor, colors: Tensor | None = None, sample_indices: list[Tensor] | None = None) -> Tensor:
        if points.ndim != 3 or points.shape[-1] != 3:
            raise ValueError(f"points must be (B, N, 3), got {tuple(points.shape)}")
        pos = centred_frame(points, self.principal_frame)
        x = pos
        if self.use_rgb:
            if colors is None:
                raise ValueError("this F_feat was built with use_rgb=True: pass colors (B, N, 3)")
            x = torch.cat([pos, colors], dim=-1)
        return F.normalize(self.network(x, pos, sample_indices), dim=-1)


def info_nce(anchor: Tensor, positive: Tensor, negatives: Tensor, negative_valid: Tensor, temperature: float) -> Tensor:
    """Per-anchor InfoNCE ``-log(e^{a.p/t} / (e^{a.p/t} + sum_valid e^{a.n/t}))``.

    Args:
        anchor, positive: ``(Q, D)``.
        negatives: ``(Q, M, D)``.
        negative_valid: ``(Q, M)`` bool; invalid negatives are left out of the sum.
        temperature: ``t``.

    Returns:
        ``(Q,)`` losses.
    """
    pos = (anchor * positive).sum(-1, keepdim=True) / temperature
    neg = torch.einsum("qd,qmd->qm", anchor, negatives) / temperature
    neg = neg.masked_fill(~negative_valid, float("-inf"))
    logits = torch.cat([pos, neg], dim=-1)
    return -torch.log_softmax(logits, dim=-1)[:, 0]


def info_nce_dense(anchor: Tensor, features_b: Tensor, positive: Tensor, negative_valid: Tensor, temperature: float) -> Tensor:
    """Per-anchor InfoNCE against every point of the other cloud:
    ``-log(e^{a.p/t} / (e^{a.p/t} + sum_valid e^{a.n/t}))`` with ``n`` over all of B.

    Args:
        anchor: ``(B, Q, D)`` anchor features.
        features_b: ``(B, N, D)``.
        positive: ``(B, Q)`` index into B of each anchor's correspondence.
        negative_valid: ``(B, Q, N)`` bool: points of B that count as negatives (the positive's
            own entry is ignored: it is the numerator).
        temperature: ``t``.

    Returns:
        ``(B, Q)`` losses.
    """
    logits = torch.einsum("bqd,bnd->bqn", anchor, features_b) / temperature
    pos = logits.gather(-1, positive[..., None])
    is_positive = torch.zeros_like(negative_valid).scatter_(-1, positive[..., None], True)
    neg = logits.masked_fill(~negative_valid | is_positive, float("-inf"))
    return torch.logsumexp(torch.cat([pos, neg], dim=-1), dim=-1) - pos[..., 0]


def canonical_distances(a: Tensor, b: Tensor, side_weight: float) -> Tensor:
    """``(B, Q, 3)``, ``(B, N, 3)`` canonical ``(u, v, side)`` -> ``(B, Q, N)`` distances, the
    side axis scaled by ``side_weight``."""
    scale = a.new_tensor([1.0, 1.0, side_weight])
    return torch.cdist(a * scale, b * scale)


def matched_anchors(distance: Tensor, match_max_distance: float, match_tolerance: float | None) -> tuple[Tensor, Tensor]:
    """``(exact, matched)`` bool masks of anchors from ``distance`` (any shape), each anchor's
    canonical distance to its nearest point of the other cloud.

    ``exact``: the anchor's own part is visible in the other cloud (within
    ``match_max_distance``). ``matched``: the anchor is trained on; with ``match_tolerance``
    (canonical radius, at least ``match_max_distance``) an anchor whose part is hidden there is
    matched to its stand-in, the nearest visible point of the flat garment, within that radius.
    ``None``: only exact matches.
    """
    exact = distance <= match_max_distance
    if match_tolerance is None:
        return exact, exact
    return exact, distance <= max(match_tolerance, match_max_distance)


def sample_correspondences(
    canonical_a: Tensor, canonical_b: Tensor, anchors: int, negatives: int | None, match_max_distance: float,
    negative_min_distance: float, side_weight: float, generator: torch.Generator | None = None,
    match_tolerance: float | None = None,
) -> dict[str, Tensor]:
    """Anchors in cloud A, their correspondences and negatives in cloud B.

    Returns ``anchor`` ``(B, Q)`` indices into A, ``positive`` ``(B, Q)`` into B (nearest in
    canonical coordinates: the nearest point of the flat garment that B shows),
    ``anchor_exact`` ``(B, Q)`` (the correspondence lies within ``match_max_distance``: the
    anchor's part is visible in B), ``anchor_valid`` ``(B, Q)`` (the anchor is trained on:
    ``anchor_exact``, or with ``match_tolerance`` a stand-in within that canonical radius,
    :func:`matched_anchors`), ``negative`` ``(B, Q, M)`` into B and ``negative_valid``
    ``(B, Q, M)`` (farther than ``negative_min_distance`` from the anchor's canonical
    coordinates, and with ``match_tolerance`` from the positive's too, so a stand-in's
    neighbours are not pushed away). With ``negatives=None`` every point of B is a candidate
    negative: no ``negative`` is drawn and ``negative_valid`` is ``(B, Q, N)``.
    """
    batch, count_a, _ = canonical_a.shape
    count_b = canonical_b.shape[1]
    device = canonical_a.device
    anchor = torch.randint(count_a, (batch, anchors), generator=generator, device="cpu").to(device)
    anchor_canonical = gather_points(canonical_a, anchor)
    distances = canonical_distances(anchor_canonical, canonical_b, side_weight)
    distance, positive = distances.min(dim=-1)
    exact, valid = matched_anchors(distance, match_max_distance, match_tolerance)
    out = {"anchor": anchor, "positive": positive, "anchor_exact": exact, "anchor_valid": valid}
    if negatives is None:  # every point of B
        apart = distances > negative_min_distance
        if match_tolerance is not None:
            apart &= canonical_distances(gather_points(canonical_b, positive), canonical_b, side_weight) > negative_min_distance
        return out | {"negative_valid": apart}
    negative = torch.randint(count_b, (batch, anchors, negatives), generator=generator, device="cpu").to(device)
    apart = distances.gather(-1, negative) > negative_min_distance  # the anchor-to-B distances are already at hand
    if match_tolerance is not None:
        scale = canonical_b.new_tensor([1.0, 1.0, side_weight])
        from_positive = (gather_points(canonical_b, negative) - gather_points(canonical_b, positive)[:, :, None]) * scale
        apart &= from_positive.norm(dim=-1) > negative_min_distance
    return out | {"negative": negative, "negative_valid": apart}


def canonical_regression_loss(predicted: Tensor, canonical: Tensor, side_weight: float) -> tuple[Tensor, Tensor]:
    r"""L_can of one batch of clouds and the mean ``(u, v)`` error.

    .. math::
        L_{can} = \frac{1}{BN} \sum_{b, i} \lVert (\hat c_{bi} - c_{bi}) \odot (1, 1, w_s) \rVert_1

    with ``c_bi = (u, v, side)`` the canonical coordinates of point ``i`` of cloud ``b`` and ``w_s`` the
    ``side_weight`` (as in :func:`canonical_distances`).

    Args:
        predicted: ``(B, N, 3)`` the probe's output.
        canonical: ``(B, N, 3)`` the points' canonical coordinates.
        side_weight: Scale of the front/back axis.

    Returns:
        ``(loss, uv_error)``, scalars; ``uv_error`` is the mean Euclidean ``(u, v)`` error.
    """
    scale = predicted.new_tensor([1.0, 1.0, side_weight])
    loss = ((predicted - canonical) * scale).abs().sum(-1).mean()
    uv_error = (predicted[..., :2] - canonical[..., :2]).norm(dim=-1).mean()
    return loss, uv_error


def nearest_by_features(features_a: Tensor, features_b: Tensor, query: Tensor) -> Tensor:
    """For ``query`` ``(B, Q)`` points of A, the index in B of the highest dot product.
    Features ``(B, N, D)``."""
    return torch.einsum("bqd,bnd->bqn", gather_points(features_a, query), features_b).argmax(-1)


def match_share(predicted: Tensor, truth: Tensor, points_b: Tensor, valid: Tensor, thresholds: Tensor) -> Tensor:
    """Share of valid queries whose predicted point of B lies within each threshold (metres) of
    the true one, per pair: ``(B, T)`` from ``predicted``/``truth``/``valid`` ``(B, Q)``,
    ``points_b`` ``(B, N, 3)`` and thresholds ``(B, T)``."""
    error = (gather_points(points_b, predicted) - gather_points(points_b, truth)).norm(dim=-1)
    hits = (error[..., None] <= thresholds[:, None, :]) & valid[..., None]
    return hits.sum(1).float() / valid.sum(1, keepdim=True).clamp_min(1).float()


def match_accuracy(features_a: Tensor, features_b: Tensor, points_b: Tensor, anchor: Tensor, positive: Tensor,
                   valid: Tensor, thresholds: Tensor) -> Tensor:
    """:func:`match_share` of the best feature matches of the ``anchor`` points."""
    return match_share(nearest_by_features(features_a, features_b, anchor), positive, points_b, valid, thresholds)


class FeaturePretrainer(L.LightningModule):
    """Self-supervised pre-training of F_feat with L_CD and L_CO (paper, "Dense Geometric
    Feature Extraction"). Trained on ``GarmentDataModule(mode="deformations")``.

    Args:
        network: The PointNet++ of F_feat (its head's last width is D).
        use_rgb: Feed rgb beside xyz.
        principal_frame: Turn each cloud into its principal-axes frame first
            (:class:`FeatureExtractor`); our choice, off by default.
        temperature: InfoNCE tau; our choice 0.1 (as UniGarmentManip; the paper gives none).
        negatives: Negatives per anchor, M - 1, drawn at random from the other cloud; ``None``:
            every point of the other cloud (the matching task the evaluation poses). Default 150
            as UniGarmentManip; the configs say which they use.
        anchors: Anchor points per pair and step; our choice.
        lambda_cd, lambda_co: Weights of L_CD and L_CO; our choice 1, 1.
        match_max_distance: Canonical distance within which a correspondence counts as visible
            in the other cloud (u, v are in [0, 1] over the flat pattern); our choice 0.03.
        match_tolerance: Canonical radius of tolerant matching (:func:`matched_anchors`): an
            anchor whose part is hidden in the other cloud is matched to the nearest visible
            point of the flat garment within it instead of being dropped (as UniGarmentManip's
            cross-deformation pairs), and negatives are also kept that far from that stand-in.
            ``None`` (default): hidden anchors are dropped. Validation accuracy counts exact
            matches only either way, so it compares across settings.
        negative_min_distance: Negatives nearer than this (canonical) are left out; our choice 0.1.
        side_weight: Scale of the front/back canonical axis; 1 keeps the layers apart.
        lambda_canonical: Weight of L_can (:func:`canonical_regression_loss`): a linear probe
            ``D -> 3`` on the features regresses each point's canonical ``(u, v, side)``, on
            both clouds of every pair. ``0`` (default, the paper's recipe): no probe. The probe
            is dropped on export; the features keep what it taught them.
        accuracy_distance: Validation: a match within this many metres is correct (3 cm).
        lr, weight_decay: Adam; our choice (the paper gives the policy's, not the pre-trainer's).
        init_features: An F_feat export (``fcbv features export``) to start from instead of
            random weights (a later curriculum stage, e.g. drag-only pools first); its network
            must equal ``network``.
    """

    def __init__(
        self,
        network: PointNet2Config = PointNet2Config(),
        use_rgb: bool = False,
        principal_frame: bool = False,
        temperature: float = 0.1,
        negatives: int | None = 150,
        anchors: int = 256,
        lambda_cd: float = 1.0,
        lambda_co: float = 1.0,
        match_max_distance: float = 0.03,
        match_tolerance: float | None = None,
        negative_min_distance: float = 0.1,
        side_weight: float = 1.0,
        lambda_canonical: float = 0.0,
        accuracy_distance: float = 0.03,
        lr: float = 1e-3,
        weight_decay: float = 1e-6,
        init_features: str | None = None,
    ) -> None:
        super().__init__()
        if match_tolerance is not None and match_tolerance < match_max_distance:
            raise ValueError(f"match_tolerance ({match_tolerance}) must be at least match_max_distance ({match_max_distance}) or null")
        if lambda_canonical < 0:
            raise ValueError(f"lambda_canonical must be >= 0, got {lambda_canonical}")
        # the network config is stored as plain data so that checkpoints load with weights_only
        self.save_hyperparameters(ignore=["network"])
        self.hparams["network"] = asdict(network)
        self.features = FeatureExtractor(network, use_rgb, principal_frame)
        # the L_can probe exists only when its term does, so checkpoints without it load as before
        self.canonical_probe = nn.Linear(network.out_channels, 3) if lambda_canonical > 0 else None
        if init_features is not None:
            start = load_frozen_features(init_features).extractor
            if start.settings() != self.features.settings():
                raise ValueError(f"{init_features}: its F_feat network ({start.settings()}) differs from this "
                                 f"pre-trainer's ({self.features.settings()})")
            self.features.load_state_dict(start.state_dict())

    def forward(self, points: Tensor, colors: Tensor | None = None) -> Tensor:
        return self.features(points, colors)

    def _pair_features(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        points = torch.cat([batch["points_a"], batch["points_b"]])
        colors = torch.cat([batch["colors_a"], batch["colors_b"]]) if self.hparams.use_rgb else None
        f = self.features(points, colors)
        return f[: len(batch["points_a"])], f[len(batch["points_a"]) :]

    def _losses(self, batch: dict[str, Tensor], stage: str) -> Tensor:
        h = self.hparams
        fa, fb = self._pair_features(batch)
        c = sample_correspondences(
            batch["canonical_a"], batch["canonical_b"], h.anchors, h.negatives, h.match_max_distance,
            h.negative_min_distance, h.side_weight, match_tolerance=h.match_tolerance,
        )
        anchor = gather_points(fa, c["anchor"])
        size = batch["points_a"].shape[0]
        if h.negatives is None:
            per_anchor = info_nce_dense(anchor, fb, c["positive"], c["negative_valid"], h.temperature)
        else:
            positive = gather_points(fb, c["positive"])
            negatives = gather_points(fb, c["negative"])
            per_anchor = info_nce(
                anchor.reshape(-1, fa.shape[-1]), positive.reshape(-1, fa.shape[-1]),
                negatives.reshape(-1, h.negatives, fa.shape[-1]), c["negative_valid"].reshape(-1, h.negatives), h.temperature,
            ).reshape(size, h.anchors)
        valid = c["anchor_valid"]
        same = batch["same_garment"].bool()
        terms = {}
        for name, rows in (("lcd", same), ("lco", ~same)):
            mask = valid & rows[:, None]
            terms[name] = (per_anchor * mask).sum() / mask.sum().clamp_min(1)
        loss = h.lambda_cd * terms["lcd"] + h.lambda_co * terms["lco"]
        if self.canonical_probe is not None:
            canonical = torch.cat([batch["canonical_a"], batch["canonical_b"]])
            terms["lcan"], uv_error = canonical_regression_loss(self.canonical_probe(torch.cat([fa, fb])), canonical,
                                                                h.side_weight)
            loss = loss + h.lambda_canonical * terms["lcan"]
            self.log(f"{stage}/canonical_uv_error", uv_error, batch_size=size)
        self.log_dict({f"{stage}/{k}": v for k, v in terms.items()}, batch_size=size)
        self.log(f"{stage}/loss", loss, prog_bar=True, batch_size=size)
        if h.match_tolerance is not None:  # share of trained anchors that are stand-ins
            self.log(f"{stage}/stand_ins", (valid & ~c["anchor_exact"]).sum() / valid.sum().clamp_min(1), batch_size=size)
        if stage == "val":
            threshold = batch["points_b"].new_full((size, 1), h.accuracy_distance)
            acc = match_accuracy(fa, fb, batch["points_b"], c["anchor"], c["positive"], c["anchor_exact"], threshold)[:, 0]
            for name, rows in (("acc_same", same), ("acc_cross", ~same)):
                if rows.any():
                    self.log(f"val/{name}", acc[rows].mean(), batch_size=int(rows.sum()))
        return loss

    def training_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        return self._losses(batch, "train")

    def validation_step(self, batch: dict[str, Tensor], batch_idx: int) -> None:
        self._losses(batch, "val")

    def configure_optimizers(self):
        return torch.optim.Adam(self.parameters(), lr=self.hparams.lr, weight_decay=self.hparams.weight_decay)

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        """The run's latest logged scalars (``val/loss``, ``val/acc_same``, ...) go into the
        checkpoint under :data:`LOGGED_METRICS_KEY`, as plain floats (it still loads with
        ``weights_only``): what ``fcbv zoo add-features`` puts in a zoo entry's card."""
        metrics = self.trainer.callback_metrics
        checkpoint[LOGGED_METRICS_KEY] = {k: float(v) for k, v in metrics.items()
                                          if isinstance(v, (int, float)) or (torch.is_tensor(v) and v.numel() == 1)}


#: The checkpoint key under which :class:`FeaturePretrainer` keeps the metrics logged when it was written.
LOGGED_METRICS_KEY = "fcbv_logged_metrics"


# ------------------------------------------------------------------ export and freezing
def export_features(module: FeaturePretrainer | FeatureExtractor, path: str | Path) -> Path:
    """Write F_feat alone (its config and weights, plain tensors and numbers only, so it loads
    with ``weights_only=True``), atomically."""
    extractor = module.features if isinstance(module, FeaturePretrainer) else module
    payload = {
        "format": "fcbv-features/1",
        **extractor.settings(),
        "state_dict": {k: v.detach().cpu() for k, v in extractor.state_dict().items()},
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, lambda f: torch.save(payload, f))
    return path


class FrozenFeatures(nn.Module):
    """A loaded F_feat that never trains: no parameter requires grad, and it stays in eval mode
    (batch-norm statistics fixed) even inside a module put in training mode."""

    def __init__(self, extractor: FeatureExtractor) -> None:
        super().__init__()
        self.extractor = extractor
        for p in self.extractor.parameters():
            p.requires_grad_(False)
        self.extractor.eval()

    @property
    def dim(self) -> int:
        return self.extractor.dim

    @property
    def use_rgb(self) -> bool:
        return self.extractor.use_rgb

    def train(self, mode: bool = True) -> "FrozenFeatures":
        return super().train(False)

    @torch.no_grad()
    def forward(self, points: Tensor, colors: Tensor | None = None, sample_indices: list[Tensor] | None = None) -> Tensor:
        return self.extractor(points, colors, sample_indices)


def read_lightning_checkpoint(path: str | Path, kind: str, map_location: str | torch.device = "cpu") -> tuple[dict, dict]:
    """``(hyper_parameters, state_dict)`` of a Lightning checkpoint, read with ``weights_only``
    (no code runs on load); the hyper-parameters lose LightningCLI's private ``_`` keys. Errors
    name the file and the ``kind`` of module expected."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such checkpoint")
    try:
        checkpoint = torch.load(path, map_location=map_location, weights_only=True)
        hparams = {k: v for k, v in dict(checkpoint["hyper_parameters"]).items() if not k.startswith("_")}
        state = checkpoint["state_dict"]
    except Exception as error:  # unreadable, or not a Lightning checkpoint
        raise ValueError(f"{path}: not a readable Lightning checkpoint of {kind} ({error})") from error
    return hparams, state


def load_pretrainer(path: str | Path) -> FeaturePretrainer:
    """A :class:`FeaturePretrainer` from a Lightning checkpoint (:func:`read_lightning_checkpoint`)."""
    hparams, state = read_lightning_checkpoint(path, "FeaturePretrainer")
    network = hparams.pop("network", None)
    if isinstance(network, dict):
        network = PointNet2Config(**network)
    hparams.pop("init_features", None)  # the checkpoint's own weights follow
    model = FeaturePretrainer(network=network or PointNet2Config(), **hparams)
    model.load_state_dict(state)
    return model


def load_frozen_features(path: str | Path, map_location: str | torch.device = "cpu") -> FrozenFeatures:
    """Load an :func:`export_features` file frozen; the checks name the file when it is not one.
    ``path`` may also name a zoo entry, ``zoo:NAME`` or ``zoo:NAME@VERSION`` (a ``features``
    entry, e.g. ``zoo:f-feat-tops``): its export is downloaded and verified once
    (:func:`fcbv.zoo.resolve_features`)."""
    from fcbv.zoo.hub import resolve_features

    path = resolve_features(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such F_feat export (write one with `fcbv features export`)")
    try:
        payload = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as error:  # pickle/zip errors differ by torch version; name the file
        raise ValueError(f"{path}: not a readable F_feat export ({error})") from error
    if not isinstance(payload, dict) or payload.get("format") != "fcbv-features/1":
        raise ValueError(f"{path}: not an F_feat export (format {payload.get('format') if isinstance(payload, dict) else None!r})")
    extractor = FeatureExtractor.from_settings(payload)
    missing, unexpected = extractor.load_state_dict(payload["state_dict"], strict=False)
    if missing or unexpected:
        raise ValueError(f"{path}: weights do not fit its network (missing {missing[:3]}, unexpected {unexpected[:3]})")
    frozen = FrozenFeatures(extractor).to(map_location)
    trainable = [n for n, p in frozen.named_parameters() if p.requires_grad]
    if trainable or frozen.extractor.training:
        raise RuntimeError(f"{path}: F_feat did not freeze ({trainable[:3]} still train)")
    return frozen
