"""Coverage (top-down projected area over flat area) and the paper's reward."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from cloth_fixtures import SIDE, rotate_z, two_layer_square
from fcbv.sim.batch import GarmentBatch
from fcbv.sim.coverage import CoverageConfig, coverage, flat_area, projected_area, reward

wp.config.quiet = True

CONFIG = CoverageConfig()


@pytest.fixture(scope="module")
def batch() -> GarmentBatch:
    return GarmentBatch.from_garments([two_layer_square(cells=24)])


def folded_in_half(positions: np.ndarray) -> np.ndarray:
    """Fold the left half (x < 0) over the right half, landing on top of it."""
    folded = positions.copy()
    left = folded[:, 0] < 0.0
    folded[left, 0] *= -1.0
    folded[left, 2] = 0.03 - folded[left, 2]
    return folded


def test_flat_state_has_full_coverage(batch: GarmentBatch) -> None:
    assert coverage(batch, batch.rest_positions, CONFIG)[0] == pytest.approx(1.0, abs=1e-6)
    assert projected_area(batch, batch.rest_positions, CONFIG)[0] == pytest.approx(SIDE**2, rel=0.01)


def test_flat_area_is_cached_and_independent_of_cell_size(batch: GarmentBatch) -> None:
    garment = batch.garments[0]
    assert flat_area(garment, CONFIG) == flat_area(garment, CONFIG)
    coarse = CoverageConfig(cell_size=0.013)
    assert coverage(batch, batch.rest_positions, coarse)[0] == pytest.approx(1.0, abs=1e-6)


def test_folded_in_half_covers_half(batch: GarmentBatch) -> None:
    assert coverage(batch, folded_in_half(batch.rest_positions), CONFIG)[0] == pytest.approx(0.5, rel=0.02)


@pytest.mark.parametrize("angle", [0.3, np.pi / 4, 2.0])
def test_rigid_motion_in_the_plane_keeps_coverage(batch: GarmentBatch, angle: float) -> None:
    moved = rotate_z(batch.rest_positions, angle) + np.float32([0.37, -1.21, 0.0])
    assert coverage(batch, moved, CONFIG)[0] == pytest.approx(1.0, rel=0.01)


def test_lifting_keeps_coverage_and_edge_on_has_none(batch: GarmentBatch) -> None:
    lifted = batch.rest_positions + np.float32([0.0, 0.0, 0.8])
    assert coverage(batch, lifted, CONFIG)[0] == pytest.approx(1.0, abs=1e-6)
    # stood on its edge (rotated 90 degrees about x): seen edge-on from above, almost no area
    upright = batch.rest_positions[:, [0, 2, 1]]
    assert coverage(batch, upright, CONFIG)[0] < 0.05


def test_environments_are_measured_independently() -> None:
    square, small = two_layer_square(cells=24, name="a"), two_layer_square(cells=10, name="b")
    batch = GarmentBatch.from_garments([square, small])
    positions = np.concatenate([folded_in_half(square.vertices), small.vertices + np.float32([3.0, 2.0, 0.0])])
    np.testing.assert_allclose(coverage(batch, positions, CONFIG), [0.5, 1.0], rtol=0.02)
    device_positions = wp.array(positions, dtype=wp.vec3, device="cpu")
    np.testing.assert_array_equal(coverage(batch, device_positions, CONFIG), coverage(batch, positions, CONFIG))


def test_reward_hand_cases() -> None:
    assert reward(0.5, 0.6, alpha=2.0) == pytest.approx(np.tanh(0.2))
    assert reward(0.6, 0.5, alpha=2.0) == 0.0
    np.testing.assert_allclose(
        reward(np.array([0.2, 0.9, 0.4]), np.array([0.7, 0.5, 0.4])), [np.tanh(1.0), 0.0, 0.0]
    )
    assert CoverageConfig().reward_alpha == 2.0
