"""A depth camera at any pose over the table: the simulator renders it, the policy reads its
image as a table-frame garment cloud, and the chosen points go back into its frame and image."""

from __future__ import annotations

import numpy as np
import pytest

from fcbv.policy.depth import (
    DepthViewError, SegmentationConfig, camera_points, depth_points, garment_cloud, image_pixels, in_camera_frame,
    load_depth_view, make_depth_view,
)
from fcbv.sim.camera import Camera, CameraConfig
from fcbv.sim.env import GarmentEnv

#: A camera beside the table, as a robot's wrist or head camera would be.
SIDE = dict(position=(0.9, -0.7, 1.2), look_at=(0.0, 0.0, 0.0))


def posed_view(env: GarmentEnv, size: int = 160, fov_deg: float = 50.0, **pose):
    """The simulator's render from a camera at ``pose``, as a depth view (OpenCV intrinsics:
    a pixel's centre at its integer coordinates, half a pixel from the simulator's)."""
    camera = Camera(CameraConfig(image_size=size, fov_deg=fov_deg, **pose))
    images = camera.render(env.batch, env.sim.particle_q)
    K = camera.K.copy()
    K[:2, 2] -= 0.5
    return camera, images, make_depth_view(images.depth[0], K, camera.world_from_camera_pose, images.rgb[0])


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
