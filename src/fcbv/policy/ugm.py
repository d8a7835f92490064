"""The UGM-PolicyTransfer baseline of the paper's table (after UniGarmentManip).

It uses the frozen F_feat, one fixed primitive (Fling), and
grasp points found by feature matching to template points, the shoulders of a flat template
garment: in every observation the point whose feature is most similar to the template's left
(right) shoulder feature is grasped by the left (right) gripper.
"""

from __future__ import annotations

import numpy as np
import torch

from fcbv.models.features import load_frozen_features
from fcbv.policy.base import PrivilegedPolicy
from fcbv.policy.select import observation_rng, resample_points
from fcbv.vocabulary import Action, Primitive

#: The template points: landmarks of the flat template garment.
TEMPLATE_LANDMARKS: tuple[str, str] = ("left_shoulder", "right_shoulder")


class UGMPolicyTransfer(PrivilegedPolicy):
    """``act(observations) -> list[Action]``: Fling by the two points matching the template.

    Privileged only for the template: on its first action it renders the template garment with
    the settings of the environment of :meth:`reset` (:meth:`make_template`); its grasps read the
    observations alone.

    Args:
        features: Path of the frozen F_feat export.
        template_garment: Registry id of the flat template garment (a training garment).
        num_points: Clouds are resampled to this many points before F_feat (None: as observed).
        device: Where F_feat runs.
        points: Actions carry the two matched cloud points in 3D (:attr:`~fcbv.vocabulary.Action.points`),
            for a caller that executes them itself; off, the simulator casts the pixels' rays
            (as :class:`~fcbv.policy.select.SelectingPolicy` explains).
    """

    name = "ugm-policy-transfer"
    source = "self_supervised"

    def __init__(self, features: str, template_garment: int = 0, num_points: int | None = None, device: str = "cpu", seed: int = 0,
                 points: bool = False) -> None:
        self.features = load_frozen_features(features, device)
        self.template_garment, self.num_points, self.device = template_garment, num_points, device
        self.seed, self.points = seed, points
        self.template: torch.Tensor | None = None  # (2, D) shoulder features, made on first use

    def _features(self, points: np.ndarray, colors: np.ndarray) -> torch.Tensor:
        p = torch.from_numpy(np.ascontiguousarray(points, np.float32))[None].to(self.device)
        c = torch.from_numpy(np.ascontiguousarray(colors, np.float32))[None].to(self.device)
        return self.features(p, c if self.features.use_rgb else None)[0]

    def _resample(self, obs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return resample_points(self.num_points, observation_rng(self.seed, 17, obs.points), obs.points, obs.colors, obs.pixels)

    def make_template(self, env) -> torch.Tensor:
        """Render the flat template garment in a one-environment copy of ``env``'s settings and
        take the features of the observed points nearest to its shoulder landmarks."""
        from fcbv.sim.env import GarmentEnv

        template_env = GarmentEnv(env.config)
        obs = template_env.reset(self.template_garment, seed=0, crumpled=False)
        garment = template_env.batch.garments[0]
        points, colors, _ = self._resample(obs)
        f = self._features(points, colors)
        rest = template_env.sim.positions()
        rows = []
        for name in TEMPLATE_LANDMARKS:
            landmark = rest[garment.labels[name]].mean(axis=0)
            rows.append(f[int(np.argmin(np.linalg.norm(points - landmark, axis=1)))])
        return torch.stack(rows)

    @torch.no_grad()
    def act(self, observations):
        if self.template is None:
            self.template = self.make_template(self.env)
        actions = []
        for obs in observations:
            points, colors, pixels = self._resample(obs)
            similarity = self._features(points, colors) @ self.template.T  # (N, 2)
            first, second = similarity.argmax(dim=0).tolist()
            chosen = (tuple(points[first]), tuple(points[second])) if self.points else None
            actions.append(Action(Primitive.FLING, tuple(pixels[first]), tuple(pixels[second]), points=chosen))
        return actions
