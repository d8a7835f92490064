"""The torch back ends: a trained :class:`~fcbv.models.fcbv_net.FCBVNet` scoring clouds, and a
trained :class:`~fcbv.models.sim_sf.SimSF` scoring images."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from torch.utils.data import default_collate

from fcbv.policy.select import COVERAGE, SCORES, ImageSelectingPolicy, PolicyConfig, ScoringBackend, SelectingPolicy


class TorchBackend:
    """Scores with an FCBVNet in eval mode on ``device``.

    With ``sampling_plans`` (our choice, the default) the farthest-point samples of every level
    are drawn on the CPU by the model's own plan (:meth:`FCBVNet.sampling_plan`, the numpy FPS
    that returns torch's indices) and handed to the networks, as the ONNX policy does outside its
    graph: a sequential loop of one small step per sampled point otherwise runs on ``device``
    (86 % of a decision on a GPU, docs/benchmarks.md). The indices are the model's own, so the
    scores are those of the model sampling itself (to the device's float rounding)."""

    def __init__(self, model, device: str | torch.device = "cpu", sampling_plans: bool = True) -> None:
        self.model = model.eval().to(device)
        self.device = torch.device(device)
        self.plan = model.sampling_plan() if sampling_plans else None
        #: the model reads the points' canonical coordinates (privileged): the policy passes them
        self.needs_canonical = bool(getattr(model, "needs_canonical", False))

    @torch.no_grad()
    def scores(self, points: np.ndarray, colors: np.ndarray, pixels: np.ndarray,
               canonical: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """``points``, ``colors`` ``(B, N, 3)``, ``pixels`` ``(B, N, 2)`` [, ``canonical`` ``(B, N, 3)``
        for a model that reads them] -> ``logits`` ``(B, 4)``, ``q`` ``(B, N, H)``, ``descriptors``."""
        t = [torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32)) for a in (points, colors, pixels)]
        samples = {} if self.plan is None else self._samples(t[0])
        if canonical is not None:
            samples["canonical"] = torch.from_numpy(np.ascontiguousarray(canonical, dtype=np.float32)).to(self.device)
        out = self.model(*(a.to(self.device) for a in t), **samples)
        return {k: out[k].cpu().numpy() for k in (*SCORES, COVERAGE) if k in out}

    def _samples(self, points: torch.Tensor) -> dict[str, list[torch.Tensor]]:
        """The plan's samples of each cloud of ``points`` ``(B, N, 3)`` (CPU), stacked per level
        and moved to the device: ``{"feature_samples": [(B, S_0), ...], "decoder_samples": ...}``."""
        batch = default_collate([self.plan.item({"points": cloud}) for cloud in points])  # as a DataLoader stacks them
        return {key: [index.to(self.device) for index in levels] for key, levels in batch.items()}

    @torch.no_grad()
    def pair_values(self, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        a, b = (torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)).to(self.device) for x in (first, second))
        return self.model.pair_values(a, b).cpu().numpy()


class EnsembleBackend:
    r"""Scores with ``M`` back ends and averages them (our choice; the paper decides with one
    network): for a cloud the members' primitive logits and Q maps are averaged,

    .. math::
        \bar z = \frac{1}{M}\sum_m z_m, \qquad \bar Q(p) = \frac{1}{M}\sum_m Q_m(p),

    and a candidate pair's NN_Q value is the mean of the members' values, each member scoring
    its own descriptors: ``descriptors`` are the members' side by side, ``(B, 4, N, D_1 + ... +
    D_M)``, and :meth:`pair_values` splits them again. Every member sees the same cloud, so an
    ensemble of networks trained alike averages out what one training run's noise adds to the
    values that selection then maximises over.

    Args:
        members: At least one back end, each with ``scores`` and ``pair_values``.
    """

    def __init__(self, members: Sequence[ScoringBackend]) -> None:
        if not members:
            raise ValueError("an ensemble needs at least one member")
        self.members = list(members)
        self.widths: list[int] | None = None
        #: some member reads the points' canonical coordinates: the policy passes them, and they go to those members
        self.needs_canonical = any(getattr(m, "needs_canonical", False) for m in self.members)

    def scores(self, points: np.ndarray, colors: np.ndarray, pixels: np.ndarray,
               canonical: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """As one member's (``logits (B, 4)``, ``q (B, 4, N)``, ``coverage (B,)`` where every
        member has a coverage head), averaged; ``descriptors`` ``(B, 4, N, sum D_m)``.
        ``canonical`` goes to the members that read it (``needs_canonical``)."""
        outs = [m.scores(points, colors, pixels, canonical) if getattr(m, "needs_canonical", False)
                else m.scores(points, colors, pixels) for m in self.members]
        self.widths = [o["descriptors"].shape[-1] for o in outs]
        out = {"logits": np.mean([o["logits"] for o in outs], axis=0), "q": np.mean([o["q"] for o in outs], axis=0),
               "descriptors": np.concatenate([o["descriptors"] for o in outs], axis=-1)}
        if all(COVERAGE in o for o in outs):  # the members' mean estimate, where every member has a coverage head
            out[COVERAGE] = np.mean([o[COVERAGE] for o in outs], axis=0)
        return out

    def pair_values(self, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        """Descriptor pairs ``(P, sum D_m)`` as :meth:`scores` gave them -> the members' mean
        NN_Q value ``(P,)``."""
        if self.widths is None:
            raise RuntimeError("EnsembleBackend.pair_values needs the descriptors of a scores call")
        if first.shape[-1] != sum(self.widths) or second.shape[-1] != sum(self.widths):
            raise ValueError(f"descriptors of width {sum(self.widths)} expected (members {self.widths}), "
                             f"got {first.shape[-1]} and {second.shape[-1]}")
        cuts = np.cumsum(self.widths)[:-1]
        values = [m.pair_values(a, b) for m, a, b in zip(self.members, np.split(first, cuts, axis=-1), np.split(second, cuts, axis=-1))]
        return np.mean(values, axis=0)


def torch_policy(checkpoint: str | Path, config: PolicyConfig | None = None, device: str = "cpu",
                 points: bool = False, ensemble: Sequence[str | Path] = ()) -> SelectingPolicy:
    """The FCBV-Net policy of a checkpoint (loaded with ``weights_only``) on the torch back end;
    ``points``: its actions carry their 3D points (:class:`SelectingPolicy`); ``ensemble``: more
    FCBV-Net checkpoints whose scores are averaged with ``checkpoint``'s (:class:`EnsembleBackend`)."""
    from fcbv.models.fcbv_net import FCBVNet

    backends = [TorchBackend(FCBVNet.load_checkpoint(c), device) for c in [checkpoint, *ensemble]]
    backend = backends[0] if len(backends) == 1 else EnsembleBackend(backends)
    return SelectingPolicy(backend, config, points=points)


class ImageTorchBackend(TorchBackend):
    """Scores observation images with a SimSF in eval mode on ``device`` (an image network: no
    point sampling, so no sampling plan)."""

    def __init__(self, model, device: str | torch.device = "cpu") -> None:
        super().__init__(model, device, sampling_plans=False)

    @torch.no_grad()
    def scores_images(self, rgb: np.ndarray, depth: np.ndarray, mask: np.ndarray) -> dict[str, np.ndarray]:
        """``rgb (B, S, S, 3)`` uint8, ``depth (B, S, S)`` metres, ``mask (B, S, S)`` ->
        ``logits (B, 4)``, ``q (B, 4, S * S)``, ``descriptors (B, 4, S * S, 11)``."""
        rgb_t = torch.from_numpy(np.ascontiguousarray(rgb)).to(self.device).permute(0, 3, 1, 2).float() / 255.0
        depth_t, mask_t = (torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32))[:, None].to(self.device) for a in (depth, mask))
        out = self.model(rgb_t, depth_t, mask_t)
        return {k: out[k].cpu().numpy() for k in SCORES}


def sim_sf_policy(checkpoint: str | Path, config: PolicyConfig | None = None, device: str = "cpu") -> ImageSelectingPolicy:
    """The Sim-SF baseline's policy of a checkpoint (loaded with ``weights_only``)."""
    from fcbv.models.sim_sf import SimSF

    return ImageSelectingPolicy(ImageTorchBackend(SimSF.load_checkpoint(checkpoint), device), config)

