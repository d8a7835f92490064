"""Overhead RGB-D camera: geometry, rendering, point-cloud sampling and pixel ray casting."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from cloth_fixtures import LAYER_GAP, SIDE, rotate_z, single_sheet, two_layer_square
from fcbv.sim.batch import GarmentBatch
from fcbv.sim.camera import Camera, CameraConfig, EmptyViewError, garment_colors
from fcbv.sim.garments import Garment

wp.config.quiet = True


@pytest.fixture(scope="module")
def camera() -> Camera:
    return Camera(CameraConfig(), device="cpu")


@pytest.fixture(scope="module")
def square_batch() -> GarmentBatch:
    return GarmentBatch.from_garments([two_layer_square(garment_id=0)])


def chromaticity(rgb: np.ndarray) -> np.ndarray:
    """Colour with brightness (shading, texture) divided out, shape ``(..., 3)``."""
    rgb = np.asarray(rgb, np.float64)
    return rgb / rgb.sum(axis=-1, keepdims=True)


def interior_pixels(mask: np.ndarray, margin: int = 3) -> np.ndarray:
    """Mask pixels at least ``margin`` pixels away from the mask's bounding box edges."""
    rows, columns = np.nonzero(mask)
    inner = np.zeros_like(mask)
    inner[rows.min() + margin : rows.max() - margin, columns.min() + margin : columns.max() - margin] = True
    return inner & mask


def test_intrinsics_and_axes(camera: Camera) -> None:
    size = camera.config.image_size
    assert camera.K[0, 0] == camera.K[1, 1]
    np.testing.assert_allclose(camera.K[:2, 2], [size / 2, size / 2])
    uv = camera.project(np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0, 0.3, 0.0]]))
    np.testing.assert_allclose(uv[0], [size / 2, size / 2])
    assert uv[1, 0] > size / 2 and uv[1, 1] == pytest.approx(size / 2)  # +x -> right
    assert uv[2, 1] < size / 2 and uv[2, 0] == pytest.approx(size / 2)  # +y -> top row
    # the view covers the 1.92 m table square (1 cm per pixel) the config promises
    assert 2 * camera.table_half_extent == pytest.approx(1.92, abs=0.01)


def test_project_unproject_round_trip(camera: Camera) -> None:
    rng = np.random.default_rng(1)
    points = np.column_stack([rng.uniform(-0.7, 0.7, (200, 2)), rng.uniform(0.0, 0.5, 200)])
    uv = camera.project(points)
    np.testing.assert_allclose(camera.unproject(uv, camera.config.height - points[:, 2]), points, atol=1e-9)
    origins, directions = camera.pixel_rays(uv)
    np.testing.assert_allclose(np.linalg.norm(directions, axis=1), 1.0)
    along = np.einsum("ij,ij->i", points - origins, directions)
    np.testing.assert_allclose(origins + along[:, None] * directions, points, atol=1e-9)


def test_flat_square_mask_area_matches_analytic(camera: Camera, square_batch: GarmentBatch) -> None:
    images = camera.render(square_batch, square_batch.rest_positions)
    side_px = SIDE * camera.focal / (camera.config.height - LAYER_GAP)
    assert images.mask[0].sum() == pytest.approx(side_px**2, rel=0.03)
    assert images.rgb.shape == (1, 192, 192, 3) and images.rgb.dtype == np.uint8
    assert images.depth.dtype == np.float32 and images.mask.dtype == bool


def test_depth_is_distance_along_the_optical_axis(camera: Camera, square_batch: GarmentBatch) -> None:
    images = camera.render(square_batch, square_batch.rest_positions)
    centre = camera.config.image_size // 2
    assert images.depth[0, centre, centre] == pytest.approx(camera.config.height - LAYER_GAP, abs=1e-5)
    assert not images.mask[0, 0, 0]
    assert images.depth[0, 0, 0] == pytest.approx(camera.config.height)  # the table, z = 0


def test_outside_seen_from_above_and_inside_when_flipped(camera: Camera) -> None:
    square = two_layer_square(garment_id=0)
    sheet = single_sheet(garment_id=0)
    outside, inside = garment_colors(square, camera.config)
    assert np.linalg.norm(chromaticity(outside) - chromaticity(inside)) > 0.2  # clearly different

    square_images = camera.render(GarmentBatch.from_garments([square]), square.vertices)
    seen = square_images.rgb[0][interior_pixels(square_images.mask[0])]
    np.testing.assert_allclose(chromaticity(seen), np.broadcast_to(chromaticity(outside), seen.shape), atol=0.02)

    flipped = sheet.vertices * np.float32([1.0, -1.0, -1.0]) + np.float32([0.0, 0.0, 0.05])  # 180 deg about x
    sheet_images = camera.render(GarmentBatch.from_garments([sheet]), flipped)
    seen = sheet_images.rgb[0][interior_pixels(sheet_images.mask[0])]
    np.testing.assert_allclose(chromaticity(seen), np.broadcast_to(chromaticity(inside), seen.shape), atol=0.02)


def test_texture_varies_over_the_garment(camera: Camera, square_batch: GarmentBatch) -> None:
    images = camera.render(square_batch, square_batch.rest_positions)
    brightness = images.rgb[0][interior_pixels(images.mask[0])].sum(axis=1)
    assert brightness.max() > 1.2 * brightness.min()


def test_observation_has_exactly_n_points_on_the_garment(camera: Camera, square_batch: GarmentBatch) -> None:
    # slanted, so that silhouette pixels are only partly covered and some rays must be re-drawn
    slanted = rotate_z(square_batch.rest_positions, 0.5)
    (obs,) = camera.observe(square_batch, slanted, np.random.default_rng(0))
    n = camera.config.num_points
    assert obs.points.shape == (n, 3) and obs.colors.shape == (n, 3) and obs.pixels.shape == (n, 2)
    assert obs.points.dtype == obs.colors.dtype == obs.pixels.dtype == np.float32
    assert obs.garment_name == "square"
    np.testing.assert_allclose(camera.project(obs.points), obs.pixels, atol=0.01)
    columns, rows = np.floor(obs.pixels).astype(int).T
    assert obs.mask[rows, columns].all()
    # every point lies on the top layer of the square, none on the table
    assert np.all(np.abs(rotate_z(obs.points, -0.5)[:, :2]) <= SIDE / 2 + 1e-5)
    assert np.all((obs.points[:, 2] >= LAYER_GAP / 2 - 1e-5) & (obs.points[:, 2] <= LAYER_GAP + 1e-5))
    assert np.all((obs.colors >= 0.0) & (obs.colors <= 1.0))
    # samples are spread over the whole garment, not bunched on a few pixels
    assert len(np.unique(obs.pixels, axis=0)) > 0.99 * n
    assert len(np.unique(rows * 1000 + columns)) > 0.9 * obs.mask.sum()


def test_misses_are_filled_with_repeated_hits(square_batch: GarmentBatch) -> None:
    # without re-sampling rounds, rays that slip past the (slanted) silhouette are replaced by
    # repeated hits
    camera = Camera(CameraConfig(max_resample_rounds=0), device="cpu")
    slanted = rotate_z(square_batch.rest_positions, 0.5)
    (obs,) = camera.observe(square_batch, slanted, np.random.default_rng(0))
    assert obs.points.shape == (camera.config.num_points, 3)
    assert np.all(obs.points[:, 2] >= LAYER_GAP / 2 - 1e-5)  # none on the table
    assert len(np.unique(obs.pixels, axis=0)) < camera.config.num_points  # some are repeats


def test_tiny_garment_falls_back_to_pixel_centres() -> None:
    # a 0.1 mm patch around one pixel centre: the centre ray hits, sub-pixel samples almost never do
    camera = Camera(CameraConfig(num_points=50, max_resample_rounds=1), device="cpu")
    centre = camera.unproject(np.array([[100.5, 90.5]]), np.array([camera.config.height]))[0]
    half = 5e-5
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    vertices = np.column_stack([centre[:2] + corners, np.zeros(4)]).astype(np.float32)
    patch = Garment(
        name="patch",
        vertices=vertices,
        faces=np.array([[0, 1, 2], [0, 2, 3]], np.int32),
        canonical=np.column_stack([corners / (2 * half) + 0.5, np.ones(4)]).astype(np.float32),
    )
    (obs,) = camera.observe(GarmentBatch.from_garments([patch]), vertices, np.random.default_rng(0))
    assert obs.mask.sum() == 1
    np.testing.assert_allclose(obs.pixels, np.broadcast_to([100.5, 90.5], (50, 2)))
    np.testing.assert_allclose(obs.points, np.broadcast_to(centre, (50, 3)), atol=1e-5)


def test_same_seed_gives_identical_observation(camera: Camera, square_batch: GarmentBatch) -> None:
    first, second, other = (
        camera.observe(square_batch, square_batch.rest_positions, np.random.default_rng(seed))[0]
        for seed in (7, 7, 8)
    )
    for name in ("points", "colors", "pixels", "depth", "rgb", "mask"):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
    assert not np.array_equal(first.pixels, other.pixels)


def test_environments_are_independent(camera: Camera) -> None:
    square = two_layer_square(name="square", garment_id=0)
    sheet = single_sheet(name="sheet", garment_id=1)
    batch = GarmentBatch.from_garments([square, sheet])
    shift = np.float32([0.3, 0.2, 0.0])
    positions = np.concatenate([square.vertices, sheet.vertices + shift])
    together = camera.render(batch, positions)
    alone = camera.render(GarmentBatch.from_garments([square]), square.vertices)
    np.testing.assert_array_equal(together.rgb[0], alone.rgb[0])
    np.testing.assert_array_equal(together.depth[0], alone.depth[0])

    rows, columns = np.nonzero(together.mask[1])
    centre = camera.project(shift[None].astype(np.float64))[0]
    assert np.mean(columns) + 0.5 == pytest.approx(centre[0], abs=0.5)
    assert np.mean(rows) + 0.5 == pytest.approx(centre[1], abs=0.5)
    colour_0 = chromaticity(together.rgb[0][interior_pixels(together.mask[0])]).mean(axis=0)
    colour_1 = chromaticity(together.rgb[1][interior_pixels(together.mask[1])]).mean(axis=0)
    np.testing.assert_allclose(colour_0, chromaticity(garment_colors(square, camera.config)[0]), atol=0.02)
    np.testing.assert_allclose(colour_1, chromaticity(garment_colors(sheet, camera.config)[0]), atol=0.02)

    observations = camera.observe(batch, positions, np.random.default_rng(0))
    assert [o.garment_name for o in observations] == ["square", "sheet"]
    np.testing.assert_allclose(observations[1].points[:, :2].mean(axis=0), shift[:2], atol=0.01)


def test_raycast_pixels_finds_garment_points(camera: Camera) -> None:
    square = two_layer_square(garment_id=0)
    sheet = single_sheet(garment_id=1)
    batch = GarmentBatch.from_garments([square, sheet])
    shift = np.float32([-0.4, 0.1, 0.02])
    positions = np.concatenate([square.vertices, sheet.vertices + shift])
    targets = np.array(
        [
            [[0.1, -0.05, LAYER_GAP], [0.5, 0.5, 0.0]],  # on the square; off it (table)
            [[-0.45, 0.15, 0.02], [0.1, -0.05, 0.0]],  # on the shifted sheet; where env 0's square is
        ]
    )
    pixels = camera.project(targets.reshape(-1, 3)).reshape(2, 2, 2)
    points, hit = camera.raycast_pixels(batch, positions, pixels)
    assert points.shape == (2, 2, 3) and hit.shape == (2, 2)
    np.testing.assert_array_equal(hit, [[True, False], [True, False]])
    np.testing.assert_allclose(points[hit], targets[hit], atol=1e-4)
    np.testing.assert_allclose(points[~hit][:, 2], 0.0, atol=1e-5)  # misses report the table point


@pytest.mark.parametrize(
    "bad, expected",
    [
        ((192.0, 10.0), r"192\.0, 10\.0.*outside \[0, 192\).*192x192"),
        ((-0.5, 3.0), r"-0\.5"),
        ((np.nan, 3.0), r"nan.*not finite"),
    ],
)
def test_raycast_pixels_rejects_bad_pixels(
    camera: Camera, square_batch: GarmentBatch, bad: tuple[float, float], expected: str
) -> None:
    pixels = np.array([[[96.0, 96.0], bad]])
    with pytest.raises(ValueError, match=expected):
        camera.raycast_pixels(square_batch, square_batch.rest_positions, pixels)


def test_empty_view_raises_naming_the_garment(camera: Camera, square_batch: GarmentBatch) -> None:
    far_away = square_batch.rest_positions + np.float32([5.0, 0.0, 0.0])
    with pytest.raises(EmptyViewError, match="'square'"):
        camera.observe(square_batch, far_away, np.random.default_rng(0))


def test_warp_array_positions_match_numpy(camera: Camera, square_batch: GarmentBatch) -> None:
    device_positions = wp.array(square_batch.rest_positions, dtype=wp.vec3, device="cpu")
    from_numpy = camera.render(square_batch, square_batch.rest_positions)
    from_warp = camera.render(square_batch, device_positions)
    np.testing.assert_array_equal(from_numpy.rgb, from_warp.rgb)
    with pytest.raises(ValueError, match="shape"):
        camera.render(square_batch, square_batch.rest_positions[:-1])
