"""A robot's depth camera as the policy's input: a depth image with its intrinsics and the
camera's pose over the table becomes the table-frame garment cloud the policy reads, and the
chosen points go back into the camera's frame and image.

Frames (docs/inference.md has the figure):

* **camera frame**: OpenCV axes, x right, y down, z forward along the optical axis, metres; a
  depth image holds z per pixel (``depth * depth_scale``; 0 or NaN where the camera has no reading).
* **table frame**: the policy's, the table top at z = 0, z up, the garment near the origin,
  the policy's overhead camera above it (``CameraConfig``). ``table_from_camera`` (4 x 4) takes
  camera-frame points to it; a hand-eye calibration gives it.

>>> view = load_depth_view("view.npz")          # depth, K, table_from_camera [, rgb, mask, depth_scale]
>>> points, colors = garment_cloud(view)          # (M, 3) table frame, the table removed
>>> camera_points(view.table_from_camera, points[:2]), image_pixels(view.K, view.table_from_camera, points[:2])
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fcbv.config import check_ranges


class DepthViewError(ValueError):
    """A depth view (image, intrinsics, pose) that cannot be used, named with what is wrong."""


@dataclass(frozen=True)
class SegmentationConfig:
    """How the garment is told from the table in a depth view without a ``mask``."""

    # our choice: half the simulator's cloth resting height (ClothConfig.table_thickness, 4 mm);
    # with a real camera set it above the camera's depth noise at the table's distance
    min_height: float = 0.002
    # our choice: points higher than this above the table are not the garment (an arm, a wall)
    max_height: float = 0.5

    def __post_init__(self) -> None:
        check_ranges(self, min_height=">=0", max_height=">0")
        if not self.max_height > self.min_height:
            raise ValueError(f"max_height ({self.max_height}) must exceed min_height ({self.min_height})")


@dataclass(frozen=True)
class DepthView:
    """One depth camera image and where the camera is.

    Attributes:
        depth: ``(H, W)`` metres along the optical axis (0 or NaN: no reading).
        K: ``(3, 3)`` intrinsics in OpenCV's convention (pixel ``(u, v)``'s centre at ``(u, v)``).
        table_from_camera: ``(4, 4)`` rigid transform, camera frame to table frame.
        rgb: Optional ``(H, W, 3)`` uint8 colours registered to the depth.
        mask: Optional ``(H, W)`` bool: the garment's pixels (a segmentation of the user's);
            without it the garment is what lies above the table (:class:`SegmentationConfig`).
    """

    depth: np.ndarray
    K: np.ndarray
    table_from_camera: np.ndarray
    rgb: np.ndarray | None = None
    mask: np.ndarray | None = None


def _rigid(transform: np.ndarray, name: str) -> np.ndarray:
    transform = np.asarray(transform, np.float64)
    if transform.shape != (4, 4) or not np.isfinite(transform).all():
        raise DepthViewError(f"{name}: table_from_camera must be a finite (4, 4) matrix, got shape {transform.shape}")
    rotation = transform[:3, :3]
    if not (np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-4) and np.linalg.det(rotation) > 0) \
            or not np.allclose(transform[3], [0, 0, 0, 1]):
        raise DepthViewError(f"{name}: table_from_camera must be a rigid transform (a rotation and a translation, "
                             "last row 0 0 0 1), e.g. a hand-eye calibration in metres")
    return transform


def make_depth_view(depth, K, table_from_camera, rgb=None, mask=None, depth_scale: float = 1.0,
                    name: str = "depth view") -> DepthView:
    """A checked :class:`DepthView`; ``depth * depth_scale`` is metres (0.001 for millimetre
    images)."""
    depth = np.asarray(depth, np.float64)
    if depth.ndim != 2 or min(depth.shape) < 2:
        raise DepthViewError(f"{name}: depth must be an (H, W) image, got shape {depth.shape}")
    if not depth_scale > 0:
        raise DepthViewError(f"{name}: depth_scale must be > 0 (metres per depth unit), got {depth_scale}")
    K = np.asarray(K, np.float64)
    if K.shape != (3, 3) or not np.isfinite(K).all() or not (K[0, 0] > 0 and K[1, 1] > 0):
        raise DepthViewError(f"{name}: K must be (3, 3) intrinsics with fx, fy > 0, got {K.tolist() if K.size == 9 else K.shape}")
    if rgb is not None:
        rgb = np.asarray(rgb)
        if rgb.shape != (*depth.shape, 3):
            raise DepthViewError(f"{name}: rgb must be (H, W, 3) like the depth {depth.shape}, got {rgb.shape}")
        rgb = rgb.astype(np.float64) / 255.0 if rgb.dtype == np.uint8 or rgb.max() > 1.0 else rgb.astype(np.float64)
    if mask is not None:
        mask = np.asarray(mask).astype(bool)
        if mask.shape != depth.shape:
            raise DepthViewError(f"{name}: mask must be (H, W) like the depth {depth.shape}, got {mask.shape}")
    return DepthView(depth * depth_scale, K, _rigid(table_from_camera, name), rgb, mask)


def load_depth_view(path: str | Path) -> DepthView:
    """A depth view from an ``.npz`` with ``depth`` ``(H, W)``, ``K`` ``(3, 3)`` and
    ``table_from_camera`` ``(4, 4)``, optionally ``rgb``, ``mask`` and ``depth_scale``."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except Exception as error:  # not a zip, truncated, pickled objects
        raise DepthViewError(f"{path}: not a readable .npz archive of arrays ({error})") from None
    missing = [k for k in ("depth", "K", "table_from_camera") if k not in arrays]
    if missing:
        raise DepthViewError(f"{path}: a depth view needs arrays depth (H, W), K (3, 3) and table_from_camera (4, 4); "
                             f"missing {', '.join(missing)}")
    scale = float(arrays["depth_scale"]) if "depth_scale" in arrays else 1.0
    return make_depth_view(arrays["depth"], arrays["K"], arrays["table_from_camera"], arrays.get("rgb"), arrays.get("mask"),
                           scale, path.name)


def to_table(table_from_camera: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Camera-frame points ``(N, 3)`` in the table frame."""
    return np.asarray(points, np.float64) @ table_from_camera[:3, :3].T + table_from_camera[:3, 3]


def camera_points(table_from_camera: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Table-frame points ``(N, 3)`` in the camera's frame (the inverse of :func:`to_table`)."""
    rotation, translation = table_from_camera[:3, :3], table_from_camera[:3, 3]
    return (np.asarray(points, np.float64) - translation) @ rotation


def image_pixels(K: np.ndarray, table_from_camera: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Table-frame points ``(N, 3)`` as pixels ``(N, 2)`` of the camera's image (OpenCV's
    convention, as ``K``: pixel ``(u, v)``'s centre at ``(u, v)``)."""
    p = camera_points(table_from_camera, points)
    if (p[:, 2] <= 0).any():
        raise DepthViewError("a point lies behind the depth camera")
    uvw = p @ np.asarray(K, np.float64).T
    return uvw[:, :2] / uvw[:, 2:3]


def depth_points(view: DepthView) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Every pixel with a reading as a table-frame point: ``points (M, 3)``, their ``pixels``
    ``(M, 2)`` and ``colors`` ``(M, 3)`` in [0, 1] (``None`` without ``rgb``)."""
    height, width = view.depth.shape
    v, u = np.mgrid[0:height, 0:width]
    valid = np.isfinite(view.depth) & (view.depth > 0)
    pixels = np.column_stack([u[valid], v[valid]]).astype(np.float64)
    z = view.depth[valid]
    rays = np.column_stack([pixels, np.ones(len(pixels))]) @ np.linalg.inv(view.K).T  # unit depth
    points = to_table(view.table_from_camera, rays * z[:, None])
    colors = None if view.rgb is None else view.rgb[valid]
    if view.mask is not None:
        keep = view.mask[valid]
        return points[keep], pixels[keep], None if colors is None else colors[keep]
    return points, pixels, colors


def garment_cloud(view: DepthView, config: SegmentationConfig | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """The garment's table-frame points ``(M, 3)`` float32 and colours (or ``None``): the
    view's ``mask`` when it has one, else the points between ``min_height`` and
    ``max_height`` above the table."""
    config = config or SegmentationConfig()
    points, _, colors = depth_points(view)
    if view.mask is None:
        keep = (points[:, 2] > config.min_height) & (points[:, 2] < config.max_height)
        points, colors = points[keep], None if colors is None else colors[keep]
    if not len(points):
        raise DepthViewError("no garment in the depth view: no pixel lies above the table "
                             f"(min_height {config.min_height} m); check table_from_camera and depth_scale")
    return points.astype(np.float32), None if colors is None else colors.astype(np.float32)


def is_depth_view(path: str | Path) -> bool:
    """Whether ``path`` is an ``.npz`` holding a depth image (``depth``), not a cloud."""
    path = Path(path)
    if path.suffix.lower() != ".npz" or not path.is_file():
        return False
    try:
        with np.load(path, allow_pickle=False) as data:
            return "depth" in data.files
    except Exception:  # load_cloud names what is wrong with it
        return False


def in_camera_frame(decision: dict, table_from_camera: np.ndarray, K: np.ndarray | None = None) -> dict:
    """A decision's points in the caller's camera frame (``p1_xyz``, ``p2_xyz``) and, with
    ``K``, as pixels of its image (``p1_pixel``, ``p2_pixel``); empty for Done."""
    if decision.get("p1_xyz") is None:
        return {}
    table = np.array([decision["p1_xyz"], decision["p2_xyz"]], np.float64)
    pose = np.asarray(table_from_camera, np.float64)
    out = {f"{key}_xyz": tuple(map(float, p)) for key, p in zip(("p1", "p2"), camera_points(pose, table))}
    if K is not None:
        out.update({f"{key}_pixel": tuple(map(float, p)) for key, p in zip(("p1", "p2"), image_pixels(K, pose, table))})
    return out
