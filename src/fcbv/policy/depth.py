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
>>> obs = view_observation(view, camera, np.random.default_rng(0))  # as the policy's camera observes the garment
>>> camera_points(view.table_from_camera, points[:2]), image_pixels(view.K, view.table_from_camera, points[:2])

The policy was trained on its overhead camera's observations: points drawn uniformly over the
garment's pixels of that camera's image, each where the camera's ray through it first meets the
cloth. A camera at another pose samples the garment differently (denser where it is near, the
sides of folds, parts the overhead camera does not see), so :func:`view_observation` observes
the view's garment surface (:func:`garment_surface`: each garment pixel a patch of the tangent
plane it sees) with the overhead camera's rays (:func:`surface_hits`: the topmost patch a ray
meets), drawn by the simulator camera's own rule.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from fcbv.config import check_ranges
from fcbv.policy.cloud import NO_COLOR
from fcbv.policy.select import pixel_centres


class DepthViewError(ValueError):
    """A depth view (image, intrinsics, pose) that cannot be used, named with what is wrong."""


@dataclass(frozen=True)
class SegmentationConfig:
    """How the garment is told from the table in a depth view without a ``mask``
    (``min_height``, ``max_height``), and how its surface is rebuilt from the view's pixels
    (``max_edge``, ``patch_side``; :func:`garment_surface`)."""

    # our choice: half the simulator's cloth resting height (ClothConfig.table_thickness, 4 mm);
    # with a real camera set it above the camera's depth noise at the table's distance
    min_height: float = 0.002
    # our choice: points higher than this above the table are not the garment (an arm, a wall)
    max_height: float = 0.5
    # metres, our choice: neighbouring pixels whose points lie farther apart than this are not one
    # surface but a fold's edge before what lies behind it: 2 cm, two of the policy camera's pixels
    # on the table, several times the spacing of a depth camera's pixels there
    max_edge: float = 0.02
    # view pixels, our choice: the side of a pixel's patch of surface; 1.2 overlaps each neighbour
    # by a tenth of a pixel, so a crease, where two tangent planes meet, leaves no crack for the
    # policy camera's rays to slip through (measured: a third fewer garment pixels unseen than
    # with 1.0, the points' 90th-percentile height error 0.1 mm higher)
    patch_side: float = 1.2

    def __post_init__(self) -> None:
        check_ranges(self, min_height=">=0", max_height=">0", max_edge=">0", patch_side=">0")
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
    """Camera-frame points ``(..., 3)`` in the table frame."""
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


def unit_depth_rays(K: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Camera-frame rays ``(..., 3)`` through continuous pixels ``uv`` ``(..., 2)`` (``K``'s
    convention), scaled to unit depth: the point at depth ``z`` is ``z`` times the ray."""
    uv = np.asarray(uv, np.float64)
    return np.concatenate([uv, np.ones((*uv.shape[:-1], 1))], axis=-1) @ np.linalg.inv(K).T


def pixel_rays(view: DepthView, uv: np.ndarray) -> np.ndarray:
    """:func:`unit_depth_rays` as table-frame directions ``(..., 3)``: the point at depth ``z``
    is ``camera centre + z * direction``."""
    return unit_depth_rays(view.K, uv) @ view.table_from_camera[:3, :3].T


def pixel_points(view: DepthView) -> np.ndarray:
    """The table-frame point behind every pixel, ``(H, W, 3)`` (NaN where there is no reading)."""
    height, width = view.depth.shape
    v, u = np.mgrid[0:height, 0:width]
    depth = np.where(np.isfinite(view.depth) & (view.depth > 0), view.depth, np.nan)[..., None]
    return to_table(view.table_from_camera, depth * unit_depth_rays(view.K, np.stack([u, v], axis=-1)))


def depth_points(view: DepthView) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Every pixel with a reading as a table-frame point: ``points (M, 3)``, their ``pixels``
    ``(M, 2)`` and ``colors`` ``(M, 3)`` in [0, 1] (``None`` without ``rgb``)."""
    points = pixel_points(view)
    valid = np.isfinite(points[..., 2]) if view.mask is None else np.isfinite(points[..., 2]) & view.mask
    v, u = np.nonzero(valid)
    return points[valid], np.column_stack([u, v]).astype(np.float64), None if view.rgb is None else view.rgb[valid]


def garment_pixels(view: DepthView, points: np.ndarray, config: SegmentationConfig | None = None) -> np.ndarray:
    """``(H, W)`` bool: the pixels that show the garment, of the view's ``points``
    (:func:`pixel_points`): its ``mask`` when it has one, else the points between
    ``min_height`` and ``max_height`` above the table."""
    config = config or SegmentationConfig()
    valid = np.isfinite(points[..., 2])
    if view.mask is not None:
        return valid & view.mask
    with np.errstate(invalid="ignore"):
        return valid & (points[..., 2] > config.min_height) & (points[..., 2] < config.max_height)


def garment_points(view: DepthView, config: SegmentationConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The view's :func:`pixel_points` ``(H, W, 3)`` and its :func:`garment_pixels` ``(H, W)``;
    a view without a garment pixel is refused, named."""
    points = pixel_points(view)
    garment = garment_pixels(view, points, config)
    if not garment.any():
        raise DepthViewError("no garment in the depth view: no pixel lies above the table "
                             f"(min_height {(config or SegmentationConfig()).min_height} m); check table_from_camera and depth_scale")
    return points, garment


def garment_cloud(view: DepthView, config: SegmentationConfig | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """The garment's table-frame points ``(M, 3)`` float32 and colours (or ``None``): the
    points of :func:`garment_pixels`, in the view's row-major pixel order."""
    points, garment = garment_points(view, config)
    return points[garment].astype(np.float32), None if view.rgb is None else view.rgb[garment].astype(np.float32)


def surface_normals(view: DepthView, points: np.ndarray, garment: np.ndarray,
                    max_edge: float = SegmentationConfig.max_edge) -> np.ndarray:
    """Unit normals ``(H, W, 3)`` of the garment's surface at the view's pixels, from the
    differences to the neighbouring garment pixels on the same surface (at most ``max_edge``
    metres away; central where both sides are, else one-sided); where a pixel has no
    such neighbour across or down, the view's optical axis (the surface taken as facing the
    camera)."""
    tangents = []
    for axis in (1, 0):  # across (u), then down (v)
        count = garment.shape[axis]
        step = np.diff(points, axis=axis)  # from each pixel to the next
        same_surface = np.take(garment, range(count - 1), axis=axis) & np.take(garment, range(1, count), axis=axis)
        same_surface &= np.linalg.norm(step, axis=-1) <= max_edge
        step = np.where(same_surface[..., None], step, np.nan)
        before, after = (np.pad(step, [(0, 0)] * axis + [pad] + [(0, 0)] * (2 - axis), constant_values=np.nan)
                         for pad in ((1, 0), (0, 1)))  # the step into each pixel, and out of it
        tangents.append(np.where(np.isnan(before), after, np.where(np.isnan(after), before, 0.5 * (before + after))))
    normal = np.cross(tangents[0], tangents[1])
    length = np.linalg.norm(normal, axis=-1, keepdims=True)
    facing = view.table_from_camera[:3, 2]  # the optical axis
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(np.isfinite(length) & (length > 0), normal / length, facing)


def garment_surface(view: DepthView, config: SegmentationConfig | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """The garment's surface as the view sees it: each garment pixel (:func:`garment_pixels`)
    as the patch of its surface's tangent plane (:func:`surface_normals`) that the pixel's
    square of rays (``config.patch_side`` pixels a side) meets, two triangles; a patch whose
    corners would lie more than ``config.max_edge`` from its point (a surface seen edge-on)
    faces the camera instead.
    Neighbouring patches of one plane meet edge to edge, the patches end at the garment's
    outline in the view, and nothing spans the gap behind a fold's edge.

    Returns:
        ``corners`` ``(T, 3, 3)`` table frame, metres, and their ``colors`` ``(T, 3, 3)`` in
        [0, 1] (each patch its pixel's colour), or ``None`` without ``rgb``.
    """
    config = config or SegmentationConfig()
    points, garment = garment_points(view, config)
    normal = surface_normals(view, points, garment, config.max_edge)[garment]  # (M, 3)
    centre = points[garment]
    v, u = np.nonzero(garment)
    square = 0.5 * config.patch_side * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])  # round the pixel's centre
    rays = pixel_rays(view, np.column_stack([u, v])[:, None, :] + square)  # (M, 4, 3)
    origin = view.table_from_camera[:3, 3]
    along = ((centre - origin) * normal).sum(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        corners = origin + rays * (along / (rays * normal[:, None, :]).sum(axis=-1))[..., None]
    edge_on = ~(np.linalg.norm(corners - centre[:, None, :], axis=-1) <= config.max_edge).all(axis=1)
    depth = view.depth[garment][edge_on]
    corners[edge_on] = origin + rays[edge_on] * depth[:, None, None]  # the patch facing the camera at its depth
    triangles = np.concatenate([corners[:, [0, 1, 2]], corners[:, [0, 2, 3]]])
    if view.rgb is None:
        return triangles, None
    colors = np.repeat(view.rgb[garment][:, None, :], 3, axis=1).astype(np.float32)  # each corner its pixel's colour
    return triangles, np.concatenate([colors, colors])


class PolicyCamera(Protocol):
    """What the depth path needs of the policy's overhead camera (the simulator's ``Camera``
    built from an export's ``policy.json`` camera is one), so that it imports no simulator."""

    config: Any  # image_size (pixels a side), num_points (an observation's), max_resample_rounds
    world_from_camera_pose: np.ndarray  # (4, 4): camera frame (OpenCV axes) to the table frame

    def project(self, points: np.ndarray) -> np.ndarray:
        """Table-frame points ``(N, 3)`` as continuous pixels ``(N, 2)`` (pixel ``(i, j)`` spans
        ``[i, i + 1) x [j, j + 1)``)."""

    def unproject(self, uv: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """The table-frame points ``(N, 3)`` at ``depth`` ``(N,)`` along the optical axis behind
        continuous pixels ``uv`` ``(N, 2)``."""

    def draw_hits(self, masks: np.ndarray, count: int, rngs: Sequence[np.random.Generator], cast: Callable,
                  rounds: int) -> tuple[np.ndarray, np.ndarray]:
        """The rule the camera draws its observations by: ``count`` continuous pixels per mask
        ``(B, H, W)``, uniformly over its pixels, misses of ``cast`` drawn again ``rounds``
        times, then replaced by hits -> ``pixels`` ``(B, count, 2)`` and what ``cast`` found."""


#: Queries whose candidate triangles :func:`surface_hits` tests at once (memory: about 200 bytes each).
_CANDIDATES_AT_ONCE = 1 << 20


def surface_hits(corners: np.ndarray, camera: PolicyCamera, pixels: np.ndarray,
                 colors: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Where the camera's rays through continuous pixels first meet a surface of triangles:
    of the triangles whose projection holds a pixel, the nearest one along the ray.

    Args:
        corners: ``(T, 3, 3)`` the triangles' corners, table frame, below the camera.
        camera: The policy's camera.
        pixels: ``(R, 2)`` continuous pixels inside its image.
        colors: ``(T, 3, 3)`` the corners' colours, or ``None``.

    Returns:
        ``hit`` ``(R,)`` bool, ``depth`` ``(R,)`` along the optical axis (NaN where missed) and
        ``colors`` ``(R, 3)`` there (0 where missed; ``None`` without ``colors``), depth and
        colours interpolated perspective-correctly on the triangle hit.
    """
    pixels = np.asarray(pixels, np.float64).reshape(-1, 2)
    size, count = camera.config.image_size, len(corners)
    uv = camera.project(corners.reshape(-1, 3)).reshape(count, 3, 2)
    inverse_depth = 1.0 / camera_points(camera.world_from_camera_pose, corners.reshape(-1, 3))[:, 2].reshape(count, 3)
    cells, owners = _triangle_cells(uv, size)
    query_cell = (np.floor(pixels[:, 1]) * size + np.floor(pixels[:, 0])).astype(np.int64)
    start, stop = np.searchsorted(cells, query_cell, "left"), np.searchsorted(cells, query_cell, "right")
    hit, depth = np.zeros(len(pixels), bool), np.full(len(pixels), np.nan)
    out_colors = None if colors is None else np.zeros((len(pixels), 3), np.float32)
    per_chunk = max(1, int(_CANDIDATES_AT_ONCE / max(1.0, float(np.mean(stop - start)) if len(pixels) else 1.0)))
    for first in range(0, len(pixels), per_chunk):
        chunk = slice(first, first + per_chunk)
        n = stop[chunk] - start[chunk]
        query = np.repeat(np.arange(first, first + len(n)), n)
        triangle = owners[np.repeat(start[chunk], n) + np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)]
        weights = _barycentric(uv[triangle], pixels[query])
        inside = (weights >= 0).all(axis=1)
        query, triangle, weights = query[inside], triangle[inside], weights[inside]
        perspective = weights * inverse_depth[triangle]  # 1 / depth is linear in the image
        along = 1.0 / perspective.sum(axis=1)
        order = np.lexsort((along, query))  # per query, the nearest first
        nearest = order[np.r_[True, query[order][1:] != query[order][:-1]]] if len(order) else order
        hit[query[nearest]], depth[query[nearest]] = True, along[nearest]
        if colors is not None:
            blend = perspective[nearest] * along[nearest, None]
            out_colors[query[nearest]] = np.einsum("rk,rkc->rc", blend, colors[triangle[nearest]])
    return hit, depth, out_colors


def _triangle_cells(uv: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The image pixels each projected triangle ``(T, 3, 2)`` may cover (those its bounding
    box spans): flat pixel indices, sorted, and the triangle of each."""
    low, high = np.floor(uv.min(axis=1)).astype(np.int64), np.floor(uv.max(axis=1)).astype(np.int64)
    span = high - low + 1
    cells, owners = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
    for dv in range(int(span[:, 1].max(initial=0))):
        for du in range(int(span[:, 0].max(initial=0))):
            owner = np.flatnonzero((du < span[:, 0]) & (dv < span[:, 1]))
            u, v = low[owner, 0] + du, low[owner, 1] + dv
            inside = (u >= 0) & (u < size) & (v >= 0) & (v < size)
            cells.append((v * size + u)[inside])
            owners.append(owner[inside])
    cells, owners = np.concatenate(cells), np.concatenate(owners)
    order = np.argsort(cells, kind="stable")
    return cells[order], owners[order]


def _barycentric(triangles: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Barycentric weights ``(R, 3)`` of 2D ``points`` ``(R, 2)`` in ``triangles``
    ``(R, 3, 2)``; -1 for triangles seen edge-on (no area)."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    e1, e2, p = b - a, c - a, points - a
    area = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    flat = np.abs(area) < 1e-12
    area = np.where(flat, 1.0, area)
    w1 = (p[:, 0] * e2[:, 1] - p[:, 1] * e2[:, 0]) / area
    w2 = (e1[:, 0] * p[:, 1] - e1[:, 1] * p[:, 0]) / area
    weights = np.column_stack([1.0 - w1 - w2, w1, w2])
    weights[flat] = -1.0
    return weights


def view_observation(view: DepthView, camera: PolicyCamera, rng: np.random.Generator,
                     config: SegmentationConfig | None = None) -> SimpleNamespace:
    """The observation the policy's camera would make of the garment a depth view shows.

    As the simulator's camera observes its cloth, with the view's garment surface
    (:func:`garment_surface`) for the cloth: the garment's pixels are those whose centre ray
    meets the surface (:func:`surface_hits`), ``camera.config.num_points`` continuous pixels
    are drawn uniformly over them, rays that slip past the surface's outline drawn again
    (``camera.draw_hits``, the camera's own rule), and each becomes the point where its ray
    meets the surface. What the view did not see of the garment's top (behind a fold, outside
    its image) the policy's camera does not see either: those pixels stay empty.

    Returns:
        ``points`` ``(N, 3)`` float32 (table frame), ``colors`` ``(N, 3)`` float32 in [0, 1]
        (grey without ``rgb``), ``pixels`` ``(N, 2)`` float32 (the camera's projection of the
        points) and ``mask`` ``(S, S)`` bool (the garment's pixels), ``N = camera.config.num_points``.
    """
    corners, colors = garment_surface(view, config)
    size = camera.config.image_size
    mask = surface_hits(corners, camera, pixel_centres(size))[0].reshape(size, size)
    if not mask.any():
        raise DepthViewError("the garment the depth view shows covers no pixel of the policy camera's image "
                             "(check table_from_camera: the table frame's origin lies under that camera)")

    def cast(_: np.ndarray, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        hit, depth, rgb = surface_hits(corners, camera, pixels, colors)
        points = camera.unproject(pixels, np.where(hit, depth, 0.0))
        return hit, np.column_stack([points, np.full_like(points, NO_COLOR) if rgb is None else rgb])

    pixels, found = camera.draw_hits(mask[None], camera.config.num_points, [rng], cast, camera.config.max_resample_rounds)
    return SimpleNamespace(points=np.ascontiguousarray(found[0, :, :3]), colors=np.ascontiguousarray(found[0, :, 3:]),
                           pixels=pixels[0], mask=mask)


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
