"""Shared coarse garments and configs for the simulator and environment tests.

Coarse garments (5 cm edges, 300-500 vertices instead of 2-3k) keep the physics tests fast on
a couple of CPU cores; numbers that depend on resolution say so where they are asserted.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import warp as wp

from fcbv.policy.exploration import RandomPolicy
from fcbv.sim.camera import CameraConfig
from fcbv.sim.env import SimConfig
from fcbv.sim.garments import GarmentConfig, GarmentRegistry
from fcbv.sim.primitives import PrimitiveConfig

wp.config.quiet = True

COARSE_EDGE = 0.05  # m; a few hundred vertices per top
COARSE_GARMENTS = GarmentConfig(edge_length=COARSE_EDGE)
#: A 2.5 cm grasp radius can miss every vertex of a 5 cm mesh; 4 cm (0.8 edge) always finds one.
COARSE_PRIMITIVES = PrimitiveConfig(grasp_radius=0.04)


@pytest.fixture(autouse=True)
def no_wandb_runs(monkeypatch) -> None:
    """The commands the tests run log nothing to W&B (each would start a W&B process and write an
    offline run); a test of the logging sets ``WANDB_MODE`` itself."""
    monkeypatch.setenv("WANDB_MODE", "disabled")


def coarse_sim_config(**overrides) -> SimConfig:
    kwargs = dict(garments=COARSE_GARMENTS, camera=CameraConfig(num_points=2000), primitives=COARSE_PRIMITIVES)
    kwargs.update(overrides)
    return SimConfig(**kwargs)


@pytest.fixture(scope="session")
def coarse_registry() -> GarmentRegistry:
    return GarmentRegistry(COARSE_GARMENTS)


@pytest.fixture(scope="session")
def coarse_config() -> SimConfig:
    return coarse_sim_config()


def corner_vertex(garment, label: str) -> int:
    """The vertex of a hem/shoulder label farthest from the garment centre (the corner itself)."""
    idx = garment.labels[label]
    xy = garment.vertices[idx, :2]
    return int(idx[np.argmax(np.linalg.norm(xy - garment.vertices[:, :2].mean(axis=0), axis=1))])



class InterruptedPolicy(RandomPolicy):
    """The collector's random policy, hit by Ctrl-C (``KeyboardInterrupt``) on its
    ``interrupt_at``-th call, like a collector killed mid-run."""

    def __init__(self, interrupt_at: int) -> None:
        super().__init__(seed=0)
        self.calls, self.interrupt_at = 0, interrupt_at

    def act(self, observations):
        self.calls += 1
        if self.calls == self.interrupt_at:
            raise KeyboardInterrupt("interrupted")
        return super().act(observations)


@pytest.fixture(scope="module")
def features_file(tmp_path_factory) -> Path:
    """A tiny random F_feat export (``fakes.tiny_network``), the same in every module."""
    import torch

    from fakes import tiny_network
    from fcbv.models.features import FeatureExtractor, export_features

    torch.manual_seed(0)
    return export_features(FeatureExtractor(tiny_network(out=16)), tmp_path_factory.mktemp("f") / "f_feat.pt")


@pytest.fixture(scope="module")
def framed_features_file(tmp_path_factory) -> Path:
    """:func:`features_file` in its principal frame."""
    import torch

    from fakes import tiny_network
    from fcbv.models.features import FeatureExtractor, export_features

    torch.manual_seed(0)
    return export_features(FeatureExtractor(tiny_network(out=16), principal_frame=True), tmp_path_factory.mktemp("f") / "framed.pt")
