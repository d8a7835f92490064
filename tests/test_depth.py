"""A depth camera at any pose over the table: the simulator renders it, the policy reads its
image as a table-frame garment cloud, and the chosen points go back into its frame and image."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fcbv.policy.cloud import cloud_observation
from fcbv.policy.depth import (
    DepthView, DepthViewError, SegmentationConfig, camera_points, depth_points, garment_cloud, garment_surface, image_pixels,
    in_camera_frame, load_depth_view, make_depth_view, surface_hits, view_observation,
)
from fcbv.policy.select import pixel_centres
from fcbv.sim.camera import Camera, CameraConfig
from fcbv.sim.env import GarmentEnv

#: A camera beside the table, as a robot's wrist or head camera would be.
SIDE = dict(position=(0.9, -0.7, 1.2), look_at=(0.0, 0.0, 0.0))


def tilted(degrees: float, azimuth: float, distance: float, look_at=(0.0, 0.0, 0.0)) -> dict:
    """A pose ``distance`` metres from ``look_at``, ``degrees`` from the vertical, turned
    ``azimuth`` degrees about it (0: from +x)."""
    t, a = np.radians(degrees), np.radians(azimuth)
    offset = distance * np.array([np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), np.cos(t)])
    return dict(position=tuple(float(x) for x in np.add(look_at, offset)), look_at=look_at)


#: Cameras at other poses than the policy's that see the garment's top, with how much of the
#: overhead camera's garment they may miss (measured on the crumpled garment: 2.3, 7.0, 12.2 %).
TOP_VIEWS = {
    "tilted 20 degrees, 1.4 m up": (tilted(20, -90, 1.5), 0.04),
    "tilted 30 degrees, turned 120 degrees about the vertical, 1.7 m up": (tilted(30, 120, 2.0), 0.10),
    "tilted 45 degrees, off-centre, 0.9 m up": (tilted(45, 200, 1.3, (0.1, -0.05, 0.0)), 0.15),
}


def posed_view(env: GarmentEnv, size: int = 160, fov_deg: float = 50.0, **pose):
    """The simulator's render from a camera at ``pose``, as a depth view (OpenCV intrinsics:
    a pixel's centre at its integer coordinates, half a pixel from the simulator's)."""
    camera = Camera(CameraConfig(image_size=size, fov_deg=fov_deg, **pose))
    images = camera.render(env.batch, env.sim.particle_q)
    K = camera.K.copy()
    K[:2, 2] -= 0.5
    return camera, images, make_depth_view(images.depth[0], K, camera.world_from_camera_pose, images.rgb[0])


def rolled(view: DepthView) -> DepthView:
    """The same view from the camera turned 90 degrees about its optical axis: the images
    rotated by ``np.rot90``, ``K`` and the pose to match (pixel ``(u, v)`` becomes
    ``(v, W - 1 - u)``)."""
    width = view.depth.shape[1]
    K = view.K.copy()
    K[0, 2], K[1, 2] = view.K[1, 2], width - 1 - view.K[0, 2]
    turn = np.eye(4)
    turn[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    return make_depth_view(np.rot90(view.depth), K, view.table_from_camera @ turn, np.rot90(view.rgb))


def density_difference(a: np.ndarray, b: np.ndarray, size: int, block: int = 8) -> float:
    """Total variation distance between where two clouds' pixels ``(N, 2)`` fall on a ``size``
    image cut into ``block``-pixel squares: 0 for the same density, 1 for disjoint ones."""
    counts = [np.histogram2d(p[:, 0], p[:, 1], bins=size // block, range=[[0, size], [0, size]])[0] for p in (a, b)]
    return 0.5 * float(np.abs(counts[0] / counts[0].sum() - counts[1] / counts[1].sum()).sum())


@pytest.fixture(scope="module")
def crumpled(coarse_config) -> GarmentEnv:
    env = GarmentEnv(coarse_config)
    env.reset([2], seed=[5])
    return env


def test_the_overhead_pose_is_the_default_camera(crumpled) -> None:
    default = Camera(CameraConfig(image_size=64))
    posed = Camera(CameraConfig(image_size=64, position=(0.0, 0.0, 2.0)))
    np.testing.assert_array_equal(posed.world_from_camera, default.world_from_camera)
    a, b = (c.render(crumpled.batch, crumpled.sim.particle_q) for c in (default, posed))
    np.testing.assert_array_equal(a.depth, b.depth)
    np.testing.assert_array_equal(a.mask, b.mask)
    with pytest.raises(ValueError, match="above the horizon"):
        Camera(CameraConfig(position=(3.0, 0.0, 0.2), look_at=(0.0, 0.0, 0.2))).render(crumpled.batch, crumpled.sim.particle_q)


def test_a_side_view_gives_the_garment_surface_without_the_table(crumpled) -> None:
    camera, images, view = posed_view(crumpled, **SIDE)
    points, colors = garment_cloud(view)
    assert len(points) == images.mask[0].sum() > 500  # every garment pixel, no table pixel
    all_points, pixels, _ = depth_points(view)
    garment_pixels = pixels[all_points[:, 2] > SegmentationConfig().min_height]
    # the simulator's own rays through those pixels (its pixel centres sit half a pixel further)
    hits, hit = camera.raycast_pixels(crumpled.batch, crumpled.sim.particle_q, (garment_pixels + 0.5)[None])
    assert hit.all()
    np.testing.assert_allclose(points, hits[0], atol=1e-4)  # metres: unprojected onto the cloth where its rays hit
    np.testing.assert_allclose(image_pixels(view.K, view.table_from_camera, all_points), pixels, atol=1e-6)  # back into the image
    seen = camera_points(view.table_from_camera, points[:5])
    np.testing.assert_allclose(seen @ camera.world_from_camera.T + camera.position, points[:5], atol=1e-5)
    assert colors.shape == points.shape and 0 <= colors.min() and colors.max() <= 1


def test_a_mask_or_heights_tell_the_garment_from_the_table(crumpled) -> None:
    _, images, view = posed_view(crumpled, **SIDE)
    masked = make_depth_view(view.depth, view.K, view.table_from_camera, mask=images.mask[0] & (np.arange(160) < 80)[None, :])
    assert len(garment_cloud(masked)[0]) == (images.mask[0][:, :80]).sum()
    with pytest.raises(DepthViewError, match="no garment in the depth view"):
        garment_cloud(view, SegmentationConfig(min_height=0.3))
    with pytest.raises(ValueError, match="max_height"):
        SegmentationConfig(min_height=0.5, max_height=0.4)


def test_bad_depth_views_are_named(tmp_path) -> None:
    depth, K, pose = np.ones((4, 4)), np.diag([100.0, 100.0, 1.0]), np.eye(4)
    with pytest.raises(DepthViewError, match="must be a rigid transform"):
        make_depth_view(depth, K, np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(DepthViewError, match="depth_scale must be > 0"):
        make_depth_view(depth, K, pose, depth_scale=0.0)
    with pytest.raises(DepthViewError, match=r"K must be \(3, 3\) intrinsics"):
        make_depth_view(depth, np.eye(2), pose)
    with pytest.raises(DepthViewError, match=r"rgb must be \(H, W, 3\)"):
        make_depth_view(depth, K, pose, rgb=np.zeros((4, 4)))
    np.savez(tmp_path / "v.npz", depth=depth, K=K)
    with pytest.raises(DepthViewError, match="missing table_from_camera"):
        load_depth_view(tmp_path / "v.npz")
    np.savez(tmp_path / "mm.npz", depth=depth * 1000, K=K, table_from_camera=pose, depth_scale=0.001)
    np.testing.assert_allclose(load_depth_view(tmp_path / "mm.npz").depth, depth)


def test_points_go_back_to_the_callers_frame_and_image() -> None:
    pose = np.eye(4)
    pose[:3, :3] = [[1, 0, 0], [0, -1, 0], [0, 0, -1]]
    pose[:3, 3] = [0.1, 0.0, 1.0]  # looking down from 1 m, 10 cm off the origin
    K = np.array([[200.0, 0, 64], [0, 200.0, 48], [0, 0, 1]])
    out = in_camera_frame({"p1_xyz": (0.1, 0.0, 0.0), "p2_xyz": (0.2, -0.1, 0.0)}, pose, K)
    np.testing.assert_allclose(out["p1_xyz"], (0.0, 0.0, 1.0))
    np.testing.assert_allclose(out["p2_xyz"], (0.1, 0.1, 1.0))
    np.testing.assert_allclose(out["p1_pixel"], (64.0, 48.0))
    np.testing.assert_allclose(out["p2_pixel"], (84.0, 68.0))
    assert in_camera_frame({"p1_xyz": None}, pose, K) == {}
    assert "p1_pixel" not in in_camera_frame({"p1_xyz": (0.1, 0, 0), "p2_xyz": (0.1, 0, 0)}, pose)


def flat_garment_view(height: float = 0.05, half: tuple[float, float] = (0.3, 0.2), size: int = 240, **pose) -> DepthView:
    """A depth view of a flat rectangular garment ``height`` above the table (``|x| <
    half[0]``, ``|y| < half[1]``), worked out ray by ray, from a camera at ``pose``."""
    camera = Camera(CameraConfig(image_size=size, fov_deg=50.0, **pose))
    K = camera.K.copy()
    K[:2, 2] -= 0.5
    v, u = np.mgrid[0:size, 0:size]
    rays = np.stack([u, v, np.ones_like(u)], axis=-1) @ np.linalg.inv(K).T @ camera.world_from_camera.T  # unit depth
    depth = (height - camera.position[2]) / rays[..., 2]  # to the garment's plane
    xy = camera.position[:2] + depth[..., None] * rays[..., :2]
    off = (np.abs(xy) >= half).any(axis=-1)
    depth[off] = -camera.position[2] / rays[..., 2][off]  # to the table
    return make_depth_view(depth, K, camera.world_from_camera_pose)


def test_a_flat_garment_seen_tilted_is_observed_where_the_overhead_camera_sees_it() -> None:
    """Patches of the view's surface tile the plane, end at its outline and lie on it: the
    policy camera's garment pixels are those whose centres see the rectangle (up to the pixels
    its outline passes within half a view pixel of), every point on the plane."""
    height, half = 0.05, np.array([0.3, 0.2])
    view = flat_garment_view(height, tuple(half), **tilted(35, 60, 1.4))
    overhead = Camera(CameraConfig(num_points=2000))
    corners, colors = garment_surface(view)
    assert colors is None and corners.shape[1:] == (3, 3)
    np.testing.assert_allclose(corners[..., 2], height, atol=1e-9)  # every patch in the plane
    seen = view_observation(view, overhead, np.random.default_rng(0))
    np.testing.assert_allclose(seen.points[:, 2], height, atol=1e-6)
    assert (np.abs(seen.points[:, :2]) < half + 0.005).all()
    np.testing.assert_allclose(seen.colors, 0.5)  # no rgb: grey
    size = overhead.config.image_size
    centres = pixel_centres(size)
    inside = (np.abs(overhead.unproject(centres, np.full(len(centres), overhead.config.height - height))[:, :2]) < half).all(axis=1)
    inside = inside.reshape(size, size)
    assert (seen.mask != inside).sum() <= 0.03 * inside.sum()  # the outline's pixels
    hit, depth, _ = surface_hits(corners, overhead, np.array([[96.5, 96.5], [5.5, 5.5]]))
    assert hit.tolist() == [True, False] and depth[0] == pytest.approx(overhead.config.height - height)
    # a patch spans patch_side view pixels: half the side, a quarter of the area, on the same plane
    small, _ = garment_surface(view, SegmentationConfig(patch_side=0.6))

    def area(triangles: np.ndarray) -> float:
        return 0.5 * float(np.linalg.norm(np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1).sum())
    assert area(small) == pytest.approx(area(corners) / 4, rel=1e-4)  # up to the perspective across a patch
    np.testing.assert_allclose(small[..., 2], height, atol=1e-9)
    with pytest.raises(ValueError, match="max_edge"):
        SegmentationConfig(max_edge=0.0)


@pytest.mark.parametrize("name", list(TOP_VIEWS))
def test_a_posed_view_is_observed_as_the_policy_camera_observes_the_garment(crumpled, name) -> None:
    """A camera that sees the garment's top gives (nearly) the simulator's own observation:
    as many points, drawn at the same density over the overhead image, on the surface the
    overhead camera's rays hit; the garment cloud taken as it is has another density."""
    pose, may_miss = TOP_VIEWS[name]
    _, _, view = posed_view(crumpled, size=320, **pose)
    overhead = Camera(CameraConfig())
    own = overhead.observe(crumpled.batch, crumpled.sim.particle_q, np.random.default_rng(0))[0]
    points, colors = garment_cloud(view)
    seen = view_observation(view, overhead, np.random.default_rng(0))
    assert seen.points.shape == own.points.shape and seen.colors.shape == own.colors.shape
    np.testing.assert_allclose(overhead.project(seen.points), seen.pixels, atol=1e-3)
    assert (own.mask & ~seen.mask).sum() <= may_miss * own.mask.sum()  # what this pose does not see of the top
    grown = own.mask.copy()  # the simulator's garment and the pixels beside it
    for axis in (0, 1):
        for step in (-1, 1):
            grown |= np.roll(own.mask, step, axis=axis)
    assert not (seen.mask & ~grown).any()  # nothing but the garment, up to a pixel at its outline
    size = overhead.config.image_size
    with pytest.warns(UserWarning, match="resampled"):
        as_cloud = cloud_observation(points, colors, len(own.points), overhead)
    near, far = density_difference(seen.pixels, own.pixels, size), density_difference(as_cloud.pixels, own.pixels, size)
    assert near < 0.12 and near < 0.6 * far  # measured 0.05, 0.08, 0.10 against 0.13, 0.15, 0.22
    hits, hit = overhead.raycast_pixels(crumpled.batch, crumpled.sim.particle_q, seen.pixels[None].astype(np.float64))
    assert hit.mean() > 0.98  # measured 99.5 %; the rest within a view's pixel of the outline
    error = np.abs(hits[0, hit[0], 2] - seen.points[hit[0], 2])
    assert np.median(error) < 0.0005 and np.mean(error < 0.002) > 0.95  # metres: where the overhead camera's rays hit the cloth


def test_infer_on_a_posed_view_acts_on_the_policy_cameras_observation(crumpled, tmp_path, capsys) -> None:
    """``fcbv infer view.npz`` from a tilted camera, and from the same camera turned about its
    optical axis: the zoo model's action on the view's overhead re-rendering, the same for both,
    its points on the garment where the overhead camera sees them."""
    from fcbv.cli import main
    from fcbv.policy.onnx import onnx_policy
    from fcbv.zoo import onnx_folder

    folder = onnx_folder("fcbv-cpu", cache=tmp_path / "cache", version="6", offline=True)  # shipped in checkpoints/
    _, _, view = posed_view(crumpled, size=320, **TOP_VIEWS["tilted 20 degrees, 1.4 m up"][0])
    decisions = []
    for key, v in (("view", view), ("rolled", rolled(view))):
        np.savez(tmp_path / f"{key}.npz", depth=v.depth, K=v.K, table_from_camera=v.table_from_camera,
                 rgb=np.rint(v.rgb * 255).astype(np.uint8))
        assert main(["infer", str(tmp_path / f"{key}.npz"), "--model", str(folder), "--seed", "3"]) == 0
        decisions.append(json.loads(capsys.readouterr().out))
    from_view, from_rolled = decisions
    policy = onnx_policy(folder)
    overhead = Camera(CameraConfig(**policy.backend.spec["camera"]))
    expected = policy.decide([view_observation(load_depth_view(tmp_path / "view.npz"), overhead, np.random.default_rng(3))])[0]
    assert {k: from_view[k] for k in ("primitive", "p1", "p2", "p1_xyz", "p2_xyz")} == \
        {k: (list(expected[k]) if isinstance(expected[k], tuple) else expected[k]) for k in ("primitive", "p1", "p2", "p1_xyz", "p2_xyz")}
    assert {k: v for k, v in from_rolled.items() if k != "camera"} == {k: v for k, v in from_view.items() if k != "camera"}
    own = policy.decide(overhead.observe(crumpled.batch, crumpled.sim.particle_q, np.random.default_rng(3)))[0]
    assert from_view["primitive"] == own["primitive"] != "done"  # the pixels: see docs/inference.md for how near
    width = view.depth.shape[1]
    for key in ("p1", "p2"):
        u, v = from_view["camera"][f"{key}_pixel"]
        np.testing.assert_allclose(from_rolled["camera"][f"{key}_pixel"], (v, width - 1 - u), atol=1e-6)  # the view's pixel, turned
        xyz = np.array(from_view[f"{key}_xyz"])
        hit, _ = overhead.raycast_pixels(crumpled.batch, crumpled.sim.particle_q, np.array([[from_view[key]]]))
        if not (from_view["primitive"] == "pick_place" and key == "p2"):  # a place is a table point
            assert np.linalg.norm(hit[0, 0] - xyz) < 0.005  # the point the overhead camera sees at that pixel
