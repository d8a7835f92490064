"""The torch back end: a trained :class:`~fcbv.models.fcbv_net.FCBVNet` scoring clouds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from fcbv.policy.select import PolicyConfig, SelectingPolicy


class TorchBackend:
    """Scores with an FCBVNet in eval mode on ``device``."""

    def __init__(self, model, device: str | torch.device = "cpu") -> None:
        self.model = model.eval().to(device)
        self.device = torch.device(device)

    @torch.no_grad()
    def scores(self, points: np.ndarray, colors: np.ndarray, pixels: np.ndarray) -> dict[str, np.ndarray]:
        t = [torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32)).to(self.device) for a in (points, colors, pixels)]
        out = self.model(*t)
        return {k: out[k].cpu().numpy() for k in ("logits", "q", "descriptors")}

    @torch.no_grad()
    def pair_values(self, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        a, b = (torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)).to(self.device) for x in (first, second))
        return self.model.pair_values(a, b).cpu().numpy()


def torch_policy(checkpoint: str | Path, config: PolicyConfig | None = None, device: str = "cpu") -> SelectingPolicy:
    """The FCBV-Net policy of a checkpoint (loaded with ``weights_only``) on the torch back end."""
    from fcbv.models.fcbv_net import FCBVNet

    return SelectingPolicy(TorchBackend(FCBVNet.load_checkpoint(checkpoint), device), config)


class ModelCollectPolicy:
    """A policy as the collector runs it (``act(env, observations)``), for the self-supervised
    rounds of the iterative recipe."""

    name = "fcbv"
    source = "self_supervised"

    def __init__(self, policy: SelectingPolicy) -> None:
        self.policy = policy

    def act(self, env, observations):
        return self.policy.act_batch(observations)
