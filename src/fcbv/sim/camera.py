"""Overhead pinhole RGB-D camera rendered by Warp ray casting, and the point cloud it observes.

One camera looks straight down at every environment of a :class:`~fcbv.sim.batch.GarmentBatch`.
All environments are ray cast in one launch against one ``wp.Mesh``: each environment's particles
are shifted by its own offset (environments sit on a square grid whose pitch is far larger than
any garment), so a ray cast from environment ``b``'s camera can only hit environment ``b``'s
garment. The same code runs on ``"cpu"`` and ``"cuda:0"``; host <-> device copies are limited to
the positions (when given as numpy), the per-environment bounds (``6 B`` floats), the rays that
the host samples and the images / points that are returned.

Conventions:

* world frame: metres, z up, the table is the plane z = 0 (see :mod:`fcbv.sim.garments`);
* the camera sits at ``(0, 0, height)`` of every environment and looks along -z. Image column
  ``u`` grows with world +x, image row ``v`` grows downwards with world -y, so the top of the
  image is +y (the collar side). In OpenCV terms the camera frame is (x, y, z)_cam =
  (x, -y, height - z)_world;
* pixel ``(column i, row j)`` covers the square ``[i, i + 1) x [j, j + 1)`` of continuous pixel
  coordinates ``(u, v)``; its centre is ``(i + 0.5, j + 0.5)``, and images are indexed
  ``image[row, column]``;
* depth is the distance along the optical axis, ``height - z``; where no garment is hit the
  table is seen, at depth ``height``.
"""

from __future__ import annotations

import math
import weakref
import zlib
from dataclasses import dataclass
from typing import Sequence, Union

import numpy as np
import warp as wp

from fcbv.config import check_ranges
from fcbv.sim.batch import GarmentBatch
from fcbv.sim.garments import Garment

#: Particle positions as numpy ``(P, 3)`` float32 or a ``wp.array(dtype=wp.vec3)`` of length P.
Positions = Union[np.ndarray, wp.array]

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class CameraConfig:
    """Camera geometry, appearance and point-cloud sampling."""

    # paper: 192x192 projected plane for the heatmaps, so observation pixels ARE action pixels
    image_size: int = 192
    # our choice: high enough to keep perspective mild (a 1 cm fold moves a point < 0.5 px)
    height: float = 2.0
    # None (the policy's camera): overhead, `height` m above the origin, image rows along -y.
    # Else the centre of a second view in world metres, e.g. a robot's depth camera beside the
    # table, looking at `look_at` with the image's top towards +y (rendering and re-projection
    # tests; the policy always observes through the overhead camera)
    position: tuple[float, float, float] | None = None
    look_at: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # our choice: vertical (= horizontal) field of view covering 2 * 2.0 * tan(25.64 deg) = 1.92 m of
    # table, i.e. 1 cm per pixel: the widest flat top of the registry (a long sleeve, 1.71 m
    # sleeve to sleeve) fits with margin
    fov_deg: float = 51.28
    # paper: N = 10,000 points per observation
    num_points: int = 10_000
    # our choice: rounds of re-sampling rays that slipped past a silhouette edge before the
    # remainder is filled with repeated hits
    max_resample_rounds: int = 4
    # our choice: garment particles that sink up to this far into the table (solver tolerance)
    # are still seen; metres
    below_table_depth: float = 0.02
    # our choice: smallest pitch of the environment grid in the shared ray-casting mesh, metres;
    # it grows automatically when a garment strays further (see build_env_scene)
    env_spacing: float = 10.0
    # our choice: light grey-brown table, distinct from every garment colour below
    table_color: RGB = (0.62, 0.55, 0.47)
    # our choice: saturated, mid-dark outside colours; garment i uses entry
    # (garment_id or crc32(name)) % len(palette)
    outside_palette: tuple[RGB, ...] = (
        (0.70, 0.12, 0.12),  # red
        (0.12, 0.30, 0.70),  # blue
        (0.10, 0.50, 0.22),  # green
        (0.75, 0.45, 0.05),  # ochre
        (0.45, 0.15, 0.60),  # purple
        (0.05, 0.50, 0.55),  # teal
        (0.20, 0.20, 0.25),  # charcoal
        (0.70, 0.20, 0.45),  # magenta
    )
    # our choice: the inside (lining / reverse of the fabric) is the outside colour mixed towards a
    # pale tint, so inside and outside differ clearly in both brightness and saturation
    inside_tint: RGB = (0.95, 0.93, 0.85)
    inside_mix: float = 0.65
    # our choice: check texture period in canonical (u, v) units (u, v in [0, 1]): ~12 checks
    # across a garment, so local appearance tells positions apart
    texture_period: float = 0.08
    # our choice: relative darkening of every other check
    texture_contrast: float = 0.25
    # our choice: Lambert shading, light from above and slightly front-left, plus ambient term
    light_direction: tuple[float, float, float] = (-0.3, 0.2, 1.0)
    ambient: float = 0.35

    def __post_init__(self) -> None:
        check_ranges(
            self,
            image_size=">=1",
            height=">0",
            fov_deg=">0 and <180",
            num_points=">=1",
            max_resample_rounds=">=0",
            below_table_depth=">=0",
            env_spacing=">0",
            inside_mix="0..1",
            texture_period=">0",
            texture_contrast="0..1",
            ambient="0..1",
        )
        for name in ("position", "look_at"):
            value = getattr(self, name)
            if value is not None and (len(value) != 3 or not all(math.isfinite(float(v)) for v in value)):
                raise ValueError(f"CameraConfig.{name} must be three finite numbers (metres), got {value!r}")


@dataclass(frozen=True)
class Observation:
    """What the camera sees of one environment.

    Attributes:
        points: Garment surface points in world metres, shape ``(N, 3)``, float32.
        colors: Their shaded colours, shape ``(N, 3)``, float32 in [0, 1].
        pixels: Continuous pixel coordinates ``(u, v)`` of each point, shape ``(N, 2)``, float32.
        depth: Depth along the optical axis, shape ``(H, W)``, float32, metres.
        rgb: Colour image, shape ``(H, W, 3)``, uint8.
        mask: Garment mask (pixel centre ray hits the garment), shape ``(H, W)``, bool.
        garment_name: Name of the garment observed.
        canonical: Privileged: the garment's canonical coordinates ``(u, v, side)`` at each
            point, interpolated on the hit triangle, shape ``(N, 3)``, float32. Two clouds are
            matched point to point through them (deformation pools, feature pre-training);
            policies must not read them.
    """

    points: np.ndarray
    colors: np.ndarray
    pixels: np.ndarray
    depth: np.ndarray
    rgb: np.ndarray
    mask: np.ndarray
    garment_name: str
    canonical: np.ndarray | None = None


@dataclass(frozen=True)
class RenderedImages:
    """Images of all B environments (pixel centre rays).

    Attributes:
        depth: Shape ``(B, H, W)``, float32, metres along the optical axis.
        rgb: Shape ``(B, H, W, 3)``, uint8.
        mask: Shape ``(B, H, W)``, bool, True where the garment is hit.
    """

    depth: np.ndarray
    rgb: np.ndarray
    mask: np.ndarray


class EmptyViewError(RuntimeError):
    """No pixel of the image sees the garment, so there is nothing to observe."""


# ----------------------------------------------------------------------------------------------
# Warp kernels
# ----------------------------------------------------------------------------------------------


@wp.kernel
def offset_env_positions(
    # input
    positions: wp.array(dtype=wp.vec3),
    vertex_env: wp.array(dtype=wp.int32),
    env_offset: wp.array(dtype=wp.vec3),
    # output
    shifted: wp.array(dtype=wp.vec3),
):
    """Shift every particle by its environment's offset: (P,), (P,), (B,) -> (P,)."""
    p = wp.tid()
    shifted[p] = positions[p] + env_offset[vertex_env[p]]


@wp.kernel
def accumulate_env_bounds(
    # input
    positions: wp.array(dtype=wp.vec3),
    vertex_env: wp.array(dtype=wp.int32),
    # output
    lower: wp.array(dtype=wp.vec3),
    upper: wp.array(dtype=wp.vec3),
):
    """Per-environment axis-aligned bounds: (P,), (P,) -> (B,), (B,) (pre-filled with +-inf)."""
    p = wp.tid()
    env = vertex_env[p]
    wp.atomic_min(lower, env, positions[p])
    wp.atomic_max(upper, env, positions[p])


@wp.kernel
def fill_pixel_centre_rays(
    # input
    image_width: int,
    image_height: int,
    # output
    ray_env: wp.array(dtype=wp.int32),
    ray_pixel: wp.array(dtype=wp.vec2),
):
    """One ray through each pixel centre of each environment: launch (B, H, W) -> (B*H*W,)."""
    env, row, column = wp.tid()
    r = (env * image_height + row) * image_width + column
    ray_env[r] = env
    ray_pixel[r] = wp.vec2(float(column) + 0.5, float(row) + 0.5)


@wp.kernel
def cast_camera_rays(
    # input
    mesh: wp.uint64,
    ray_env: wp.array(dtype=wp.int32),
    ray_pixel: wp.array(dtype=wp.vec2),
    env_offset: wp.array(dtype=wp.vec3),
    origin: wp.vec3,
    world_from_camera: wp.mat33,
    focal: float,
    principal: wp.vec2,
    max_depth: float,
    # output
    hit_face: wp.array(dtype=wp.int32),
    hit_bary: wp.array(dtype=wp.vec2),
    hit_front: wp.array(dtype=wp.int32),
    hit_normal: wp.array(dtype=wp.vec3),
    hit_point: wp.array(dtype=wp.vec3),
    hit_depth: wp.array(dtype=wp.float32),
):
    """Cast R camera rays, each in its own environment: (R,) rays -> (R,) hit records.

    ``hit_face`` is -1 where the ray misses the garment and sees the table (z = 0; a ray that
    never reaches it reports ``max_depth``). The direction has a unit component along the optical
    axis, so the ray parameter is the depth along it. ``hit_point`` is in the environment's own
    (un-shifted) world frame.
    """
    r = wp.tid()
    pixel = ray_pixel[r]
    direction = world_from_camera * wp.vec3((pixel[0] - principal[0]) / focal, (pixel[1] - principal[1]) / focal, 1.0)
    query = wp.mesh_query_ray(mesh, origin + env_offset[ray_env[r]], direction, max_depth)
    depth = max_depth
    if direction[2] < 0.0:
        depth = -origin[2] / direction[2]
    face = int(-1)
    front = int(1)
    normal = wp.vec3(0.0, 0.0, 1.0)
    bary = wp.vec2(0.0, 0.0)
    if query.result:
        depth = query.t
        face = query.face
        normal = query.normal
        bary = wp.vec2(query.u, query.v)
        if query.sign < 0.0:
            front = 0
    hit_face[r] = face
    hit_bary[r] = bary
    hit_front[r] = front
    hit_normal[r] = normal
    hit_point[r] = origin + depth * direction
    hit_depth[r] = depth


@wp.kernel
def shade_hits(
    # input
    ray_env: wp.array(dtype=wp.int32),
    hit_face: wp.array(dtype=wp.int32),
    hit_bary: wp.array(dtype=wp.vec2),
    hit_front: wp.array(dtype=wp.int32),
    hit_normal: wp.array(dtype=wp.vec3),
    face_indices: wp.array(dtype=wp.int32),
    canonical: wp.array(dtype=wp.vec3),
    env_outside: wp.array(dtype=wp.vec3),
    env_inside: wp.array(dtype=wp.vec3),
    table_color: wp.vec3,
    light_direction: wp.vec3,
    ambient: float,
    texture_period: float,
    texture_contrast: float,
    # output
    color: wp.array(dtype=wp.vec3),
):
    """Lambert-shaded, check-textured colour of R hit records: (R,) -> (R,) RGB in [0, 1].

    A front-side hit shows the environment's outside colour, a back-side hit its inside colour;
    the check texture is taken from the canonical (u, v) interpolated at the hit.
    """
    r = wp.tid()
    face = hit_face[r]
    if face < 0:
        table_light = ambient + (1.0 - ambient) * wp.max(light_direction[2], 0.0)
        color[r] = table_color * table_light
        return
    env = ray_env[r]
    base = env_inside[env]
    visible_normal = -hit_normal[r]
    if hit_front[r] == 1:
        base = env_outside[env]
        visible_normal = hit_normal[r]
    bary = hit_bary[r]
    uvw = (
        bary[0] * canonical[face_indices[3 * face + 0]]
        + bary[1] * canonical[face_indices[3 * face + 1]]
        + (1.0 - bary[0] - bary[1]) * canonical[face_indices[3 * face + 2]]
    )
    check_u = int(wp.floor(uvw[0] / texture_period))
    check_v = int(wp.floor(uvw[1] / texture_period))
    check = wp.abs(check_u + check_v) % 2
    texture = 1.0 - texture_contrast * float(check)
    light = ambient + (1.0 - ambient) * wp.max(wp.dot(visible_normal, light_direction), 0.0)
    color[r] = base * (texture * light)


# ----------------------------------------------------------------------------------------------
# Device-side batch data shared by the camera and coverage
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BatchArrays:
    """The static (topology) part of a batch, uploaded once per device.

    Attributes:
        face_indices: Global particle indices of all triangles, flat, shape ``(3 F,)``, int32.
        face_env: Environment of each triangle, shape ``(F,)``, int32.
        vertex_env: Environment of each particle, shape ``(P,)``, int32.
        canonical: Canonical ``(u, v, side)`` of each particle, shape ``(P,)``, vec3.
    """

    face_indices: wp.array
    face_env: wp.array
    vertex_env: wp.array
    canonical: wp.array


_batch_arrays_cache: "weakref.WeakKeyDictionary[GarmentBatch, dict[str, BatchArrays]]" = (
    weakref.WeakKeyDictionary()
)


def batch_arrays(batch: GarmentBatch, device: str) -> BatchArrays:
    """Device copies of the batch's topology, cached per batch object and device."""
    per_device = _batch_arrays_cache.setdefault(batch, {})
    key = str(wp.get_device(device))
    if key not in per_device:
        per_device[key] = BatchArrays(
            face_indices=wp.array(batch.faces.reshape(-1), dtype=wp.int32, device=device),
            face_env=wp.array(batch.face_env, dtype=wp.int32, device=device),
            vertex_env=wp.array(batch.vertex_env, dtype=wp.int32, device=device),
            canonical=wp.array(batch.canonical, dtype=wp.vec3, device=device),
        )
    return per_device[key]


def device_positions(batch: GarmentBatch, positions: Positions, device: str) -> wp.array:
    """Positions as a ``wp.array(dtype=wp.vec3)`` of length P on ``device`` (copied only if numpy).

    Raises:
        ValueError: Wrong shape, dtype or device.
    """
    expected = batch.num_particles
    if isinstance(positions, wp.array):
        if positions.dtype != wp.vec3 or positions.ndim != 1 or positions.shape[0] != expected:
            raise ValueError(
                f"positions must be a wp.array(dtype=wp.vec3) of length {expected}, "
                f"got dtype {positions.dtype} shape {positions.shape}"
            )
        if positions.device != wp.get_device(device):
            raise ValueError(f"positions live on {positions.device}, expected {device}")
        return positions
    array = np.asarray(positions, dtype=np.float32)
    if array.shape != (expected, 3):
        raise ValueError(f"positions must have shape ({expected}, 3), got {array.shape}")
    return wp.array(np.ascontiguousarray(array), dtype=wp.vec3, device=device)


def env_bounds(batch: GarmentBatch, positions: wp.array, device: str) -> np.ndarray:
    """Axis-aligned bounds of every environment's particles, shape ``(B, 2, 3)`` (lower, upper)."""
    arrays = batch_arrays(batch, device)
    num_envs = batch.num_envs
    lower = wp.array(np.full((num_envs, 3), np.inf, np.float32), dtype=wp.vec3, device=device)
    upper = wp.array(np.full((num_envs, 3), -np.inf, np.float32), dtype=wp.vec3, device=device)
    wp.launch(
        accumulate_env_bounds,
        dim=batch.num_particles,
        inputs=[positions, arrays.vertex_env],
        outputs=[lower, upper],
        device=device,
    )
    return np.stack([lower.numpy(), upper.numpy()], axis=1)


@dataclass
class EnvScene:
    """All environments in one ray-casting mesh, each shifted by its own offset.

    Attributes:
        mesh: The shared mesh over the shifted particles (keeps ``shifted`` alive).
        shifted: Shifted particle positions, shape ``(P,)``, vec3.
        env_offset: Offset of each environment, shape ``(B,)``, vec3.
        arrays: The batch's static device arrays.
    """

    mesh: wp.Mesh
    shifted: wp.array
    env_offset: wp.array
    arrays: BatchArrays


def env_grid_offsets(num_envs: int, spacing: float) -> np.ndarray:
    """Offsets that lay environments on a square grid, shape ``(B, 3)``, float32.

    A grid rather than a line keeps coordinates (and hence float32 round-off) small for large B.
    """
    columns = math.ceil(math.sqrt(num_envs))
    index = np.arange(num_envs)
    offsets = np.zeros((num_envs, 3), dtype=np.float32)
    offsets[:, 0] = (index % columns) * spacing
    offsets[:, 1] = (index // columns) * spacing
    return offsets


def build_env_scene(
    batch: GarmentBatch, positions: wp.array, device: str, min_spacing: float, view_radius: float
) -> EnvScene:
    """Shift each environment by a grid offset and build one mesh over all of them.

    The grid pitch is at least ``min_spacing`` and, so that no ray of environment ``b`` (which
    stays within ``view_radius`` of b's origin in x and y) can reach another environment's
    garment, at least ``max |x|, |y|`` over all particles plus ``view_radius``.
    The BVH is rebuilt from scratch on every call: a crumpled garment would make a refitted
    flat-state BVH slow, and building is cheap (a few ms for 10k triangles on one CPU core).
    """
    arrays = batch_arrays(batch, device)
    bounds = env_bounds(batch, positions, device)
    reach = float(np.max(np.abs(bounds[:, :, :2])))
    if not np.isfinite(reach):
        raise ValueError("particle positions contain NaN or infinity")
    spacing = max(min_spacing, reach + view_radius)
    env_offset = wp.array(env_grid_offsets(batch.num_envs, spacing), dtype=wp.vec3, device=device)
    shifted = wp.empty(batch.num_particles, dtype=wp.vec3, device=device)
    wp.launch(
        offset_env_positions,
        dim=batch.num_particles,
        inputs=[positions, arrays.vertex_env, env_offset],
        outputs=[shifted],
        device=device,
    )
    mesh = wp.Mesh(points=shifted, indices=arrays.face_indices)
    return EnvScene(mesh=mesh, shifted=shifted, env_offset=env_offset, arrays=arrays)


def garment_colors(garment: Garment, config: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    """Outside and inside colour of a garment, each shape ``(3,)``, float32 in [0, 1].

    Deterministic: palette entry ``garment_id % len(palette)`` for registry garments, else
    ``crc32(name) % len(palette)`` (stable across processes, unlike ``hash``).
    """
    key = garment.garment_id
    if key is None:
        key = zlib.crc32(garment.name.encode())
    outside = np.asarray(config.outside_palette[key % len(config.outside_palette)], np.float32)
    tint = np.asarray(config.inside_tint, np.float32)
    inside = (1.0 - config.inside_mix) * outside + config.inside_mix * tint
    return outside, inside.astype(np.float32)


# ----------------------------------------------------------------------------------------------
# Camera
# ----------------------------------------------------------------------------------------------


@dataclass
class _RayHits:
    """Device hit records of R rays (see :func:`cast_camera_rays`)."""

    ray_env: wp.array
    face: wp.array
    bary: wp.array
    front: wp.array
    normal: wp.array
    point: wp.array
    depth: wp.array


def look_at_rotation(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``(3, 3)`` rotation taking OpenCV camera axes (x right, y down, z forward) to world for a
    camera at ``position`` looking at ``target``, the image's top towards world +y (as the
    overhead camera's) or, for a camera looking along y, towards +z."""
    forward = target - position
    if not np.linalg.norm(forward) > 0:
        raise ValueError(f"a camera cannot look at its own position {tuple(position)}")
    forward = forward / np.linalg.norm(forward)
    top = np.array([0.0, 1.0, 0.0]) if abs(forward[1]) < 0.99 else np.array([0.0, 0.0, 1.0])
    down = -(top - forward * (top @ forward))
    down /= np.linalg.norm(down)
    return np.column_stack([np.cross(down, forward), down, forward])


class Camera:
    """Pinhole RGB-D camera over every environment of a batch: overhead by default (the policy's
    view), or posed (``CameraConfig.position``) for a second view.

    Args:
        config: Geometry, appearance and sampling settings.
        device: Warp device the ray casting runs on (``"cpu"``, ``"cuda:0"``, ...).
    """

    def __init__(self, config: CameraConfig | None = None, device: str = "cpu") -> None:
        self.config = config or CameraConfig()
        self.device = str(wp.get_device(device))
        size = self.config.image_size
        self.focal = 0.5 * size / math.tan(math.radians(self.config.fov_deg) / 2.0)
        self.principal = np.array([0.5 * size, 0.5 * size])
        if self.config.position is None:
            self._position, self._rotation = np.array([0.0, 0.0, self.config.height]), np.diag([1.0, -1.0, -1.0])
        else:
            self._position = np.asarray(self.config.position, np.float64)
            self._rotation = look_at_rotation(self._position, np.asarray(self.config.look_at, np.float64))
        light = np.asarray(self.config.light_direction, np.float64)
        self._light = light / np.linalg.norm(light)

    # ----- geometry --------------------------------------------------------------------------

    @property
    def K(self) -> np.ndarray:
        """Intrinsic matrix, shape ``(3, 3)``: fx = fy, principal point at the image centre."""
        return np.array(
            [
                [self.focal, 0.0, self.principal[0]],
                [0.0, self.focal, self.principal[1]],
                [0.0, 0.0, 1.0],
            ]
        )

    @property
    def position(self) -> np.ndarray:
        """Camera centre in the world frame, shape ``(3,)``."""
        return self._position.copy()

    @property
    def world_from_camera(self) -> np.ndarray:
        """Rotation taking OpenCV camera axes (x right, y down, z forward) to world, ``(3, 3)``
        (overhead: ``diag(1, -1, -1)``)."""
        return self._rotation.copy()

    @property
    def world_from_camera_pose(self) -> np.ndarray:
        """The camera's pose, ``(4, 4)``: camera-frame points (OpenCV axes) to world."""
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = self._rotation, self._position
        return pose

    @property
    def table_half_extent(self) -> float:
        """Half the side of the square of table (z = 0) the image covers, metres."""
        return 0.5 * self.config.image_size * self.config.height / self.focal

    def project(self, points: np.ndarray) -> np.ndarray:
        """Continuous pixel coordinates of world points.

        Args:
            points: Shape ``(N, 3)``, world metres, below the camera (z < height).

        Returns:
            ``(u, v)``, shape ``(N, 2)``, float64; pixel ``(i, j)`` spans ``[i, i+1) x [j, j+1)``.
        """
        points = np.asarray(points, np.float64).reshape(-1, 3)
        in_camera = (points - self.position) @ self.world_from_camera  # rows: R^T (p - c)
        if np.any(in_camera[:, 2] <= 0.0):
            raise ValueError("points at or above the camera height cannot be projected")
        return in_camera[:, :2] / in_camera[:, 2:3] * self.focal + self.principal

    def pixel_rays(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rays through continuous pixel coordinates.

        Args:
            uv: Shape ``(N, 2)``.

        Returns:
            origins ``(N, 3)`` (the camera centre) and unit directions ``(N, 3)``, world frame.
        """
        directions = self._ray_directions(uv)
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        return np.broadcast_to(self.position, directions.shape).copy(), directions

    def unproject(self, uv: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """World points at ``depth`` along the optical axis behind pixels: (N, 2), (N,) -> (N, 3)."""
        return self.position + np.asarray(depth, np.float64)[:, None] * self._ray_directions(uv)

    def _ray_directions(self, uv: np.ndarray) -> np.ndarray:
        """World ray directions with unit depth (z component -1), shape ``(N, 3)``."""
        uv = np.asarray(uv, np.float64).reshape(-1, 2)
        normalised = (uv - self.principal) / self.focal
        in_camera = np.concatenate([normalised, np.ones((len(uv), 1))], axis=1)
        return in_camera @ self.world_from_camera.T

    # ----- rendering -------------------------------------------------------------------------

    def render(self, batch: GarmentBatch, positions: Positions) -> RenderedImages:
        """Depth, colour and garment mask of every environment (one ray per pixel centre)."""
        return self._render_scene(batch, self._scene(batch, positions))

    def observe(
        self,
        batch: GarmentBatch,
        positions: Positions,
        rng: np.random.Generator | Sequence[np.random.Generator],
    ) -> list[Observation]:
        """Images plus an N-point coloured cloud of every environment's garment.

        ``rng`` is one generator shared by all environments or one per environment (then an
        environment's cloud does not depend on which other environments share the batch).

        Points are drawn at continuous sub-pixel positions, uniformly over the garment mask;
        rays that slip past a silhouette edge are re-drawn for ``max_resample_rounds`` rounds,
        and any remainder repeats hits drawn with replacement.

        Raises:
            EmptyViewError: An environment's garment covers no pixel (names the garment).
        """
        scene = self._scene(batch, positions)
        images = self._render_scene(batch, scene)
        self._require_visible(batch, images.mask)
        rngs = [rng] * batch.num_envs if isinstance(rng, np.random.Generator) else list(rng)
        if len(rngs) != batch.num_envs:
            raise ValueError(f"need one random generator per environment ({batch.num_envs}), got {len(rngs)}")
        points, attributes, pixels = self._sample_cloud(batch, scene, images.mask, rngs)
        return [
            Observation(
                points=points[b],
                colors=np.ascontiguousarray(attributes[b, :, :3]),
                pixels=pixels[b],
                depth=images.depth[b],
                rgb=images.rgb[b],
                mask=images.mask[b],
                garment_name=batch.garments[b].name,
                canonical=np.ascontiguousarray(attributes[b, :, 3:]),
            )
            for b in range(batch.num_envs)
        ]

    def raycast_pixels(
        self, batch: GarmentBatch, positions: Positions, env_pixels: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """3D garment points behind pixels, each pixel cast into its own environment.

        Args:
            env_pixels: Continuous ``(u, v)`` per environment, shape ``(B, K, 2)``.

        Returns:
            points ``(B, K, 3)`` float32 world metres (the table point where the garment is
            missed) and hit ``(B, K)`` bool.

        Raises:
            ValueError: A pixel is non-finite or outside ``[0, image_size)``.
        """
        env_pixels = np.asarray(env_pixels, np.float64)
        if env_pixels.ndim != 3 or env_pixels.shape[::2] != (batch.num_envs, 2):
            raise ValueError(
                f"env_pixels must have shape ({batch.num_envs}, K, 2), got {env_pixels.shape}"
            )
        self.validate_pixels(env_pixels)
        num_envs, count = env_pixels.shape[:2]
        ray_env = np.repeat(np.arange(num_envs, dtype=np.int32), count)
        scene = self._scene(batch, positions)
        hits = self._cast(scene, ray_env, env_pixels.reshape(-1, 2))
        points = hits.point.numpy().reshape(num_envs, count, 3)
        hit = (hits.face.numpy() >= 0).reshape(num_envs, count)
        return points, hit

    # ----- internals -------------------------------------------------------------------------

    def _scene(self, batch: GarmentBatch, positions: Positions) -> EnvScene:
        positions = device_positions(batch, positions, self.device)
        # rays reach at most max_depth along the axis, where the view is widest
        if self.config.position is None:
            view_radius = math.sqrt(2.0) * self.table_half_extent * self._max_depth / self.config.height
        else:
            reach = self._position + self._max_depth * self._ray_directions(self._image_corners())
            view_radius = float(np.linalg.norm(reach[:, :2], axis=1).max())
        return build_env_scene(batch, positions, self.device, self.config.env_spacing, view_radius)

    @property
    def _max_depth(self) -> float:
        """How far along the optical axis a ray is cast: to the plane ``below_table_depth`` under
        the table, at the image corner that reaches it last."""
        if self.config.position is None:
            return self.config.height + self.config.below_table_depth
        down = -self._ray_directions(self._image_corners())[:, 2]  # unit depth: the descent per metre of depth
        if (down <= 0).any():
            raise ValueError(f"camera at {tuple(self._position)} looking at {tuple(self.config.look_at)}: the corners of its "
                             "image see above the horizon; look further down at the table")
        return float(((self._position[2] + self.config.below_table_depth) / down).max())

    def _image_corners(self) -> np.ndarray:
        size = float(self.config.image_size)
        return np.array([[0.0, 0.0], [size, 0.0], [0.0, size], [size, size]])

    def _cast(
        self, scene: EnvScene, ray_env: np.ndarray | wp.array, ray_pixel: np.ndarray | wp.array
    ) -> _RayHits:
        """Cast R rays (environment index ``(R,)`` and continuous pixel ``(R, 2)``) into the scene."""
        if not isinstance(ray_env, wp.array):
            ray_env = wp.array(
                np.ascontiguousarray(ray_env, np.int32), dtype=wp.int32, device=self.device
            )
            ray_pixel = wp.array(
                np.ascontiguousarray(ray_pixel, np.float32), dtype=wp.vec2, device=self.device
            )
        count = ray_env.shape[0]
        hits = _RayHits(
            ray_env=ray_env,
            face=wp.empty(count, dtype=wp.int32, device=self.device),
            bary=wp.empty(count, dtype=wp.vec2, device=self.device),
            front=wp.empty(count, dtype=wp.int32, device=self.device),
            normal=wp.empty(count, dtype=wp.vec3, device=self.device),
            point=wp.empty(count, dtype=wp.vec3, device=self.device),
            depth=wp.empty(count, dtype=wp.float32, device=self.device),
        )
        wp.launch(
            cast_camera_rays,
            dim=count,
            inputs=[
                scene.mesh.id,
                ray_env,
                ray_pixel,
                scene.env_offset,
                wp.vec3(*self._position),
                wp.mat33(*self._rotation.ravel()),
                float(self.focal),
                wp.vec2(*self.principal),
                float(self._max_depth),
            ],
            outputs=[hits.face, hits.bary, hits.front, hits.normal, hits.point, hits.depth],
            device=self.device,
        )
        return hits

    def _shade(self, batch: GarmentBatch, scene: EnvScene, hits: _RayHits) -> wp.array:
        """Colours of the hit records, shape ``(R,)`` vec3 on the device."""
        colors = [garment_colors(g, self.config) for g in batch.garments]
        outside = wp.array(np.stack([c[0] for c in colors]), dtype=wp.vec3, device=self.device)
        inside = wp.array(np.stack([c[1] for c in colors]), dtype=wp.vec3, device=self.device)
        color = wp.empty(hits.face.shape[0], dtype=wp.vec3, device=self.device)
        wp.launch(
            shade_hits,
            dim=hits.face.shape[0],
            inputs=[
                hits.ray_env,
                hits.face,
                hits.bary,
                hits.front,
                hits.normal,
                scene.arrays.face_indices,
                scene.arrays.canonical,
                outside,
                inside,
                wp.vec3(*self.config.table_color),
                wp.vec3(*self._light),
                float(self.config.ambient),
                float(self.config.texture_period),
                float(self.config.texture_contrast),
            ],
            outputs=[color],
            device=self.device,
        )
        return color

    def _render_scene(self, batch: GarmentBatch, scene: EnvScene) -> RenderedImages:
        size = self.config.image_size
        num_envs = batch.num_envs
        count = num_envs * size * size
        ray_env = wp.empty(count, dtype=wp.int32, device=self.device)
        ray_pixel = wp.empty(count, dtype=wp.vec2, device=self.device)
        wp.launch(
            fill_pixel_centre_rays,
            dim=(num_envs, size, size),
            inputs=[size, size],
            outputs=[ray_env, ray_pixel],
            device=self.device,
        )
        hits = self._cast(scene, ray_env, ray_pixel)
        color = self._shade(batch, scene, hits).numpy()
        rgb = np.clip(np.rint(color * 255.0), 0, 255).astype(np.uint8)
        return RenderedImages(
            depth=hits.depth.numpy().reshape(num_envs, size, size),
            rgb=rgb.reshape(num_envs, size, size, 3),
            mask=(hits.face.numpy() >= 0).reshape(num_envs, size, size),
        )

    def _require_visible(self, batch: GarmentBatch, mask: np.ndarray) -> None:
        for b in range(batch.num_envs):
            if not mask[b].any():
                side = 2.0 * self.table_half_extent
                raise EmptyViewError(
                    f"garment {batch.garments[b].name!r} (environment {b}) is not visible: no pixel "
                    f"of the {self.config.image_size}x{self.config.image_size} image hits it "
                    f"(the camera sees {side:.2f} m x {side:.2f} m of table around the origin)"
                )

    def _sample_cloud(
        self, batch: GarmentBatch, scene: EnvScene, mask: np.ndarray, rngs: Sequence[np.random.Generator]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exactly N hits per environment.

        Returns:
            points ``(B, N, 3)``, attributes ``(B, N, 6)`` (colour, then canonical coordinates)
            and pixels ``(B, N, 2)``, float32.
        """
        shape = (batch.num_envs, self.config.num_points)
        pixels = np.zeros((*shape, 2), np.float32)
        points = np.zeros((*shape, 3), np.float32)
        colors = np.zeros((*shape, 6), np.float32)
        hit = np.zeros(shape, bool)
        for _ in range(1 + self.config.max_resample_rounds):
            todo = ~hit
            if not todo.any():
                break
            for b in range(batch.num_envs):
                pixels[b, todo[b]] = sample_mask_pixels(mask[b], int(todo[b].sum()), rngs[b])
            env, index = np.nonzero(todo)  # all environments' rays in one launch
            hit[env, index], points[env, index], colors[env, index] = self._cast_and_shade(
                batch, scene, env, pixels[env, index]
            )
        for b in range(batch.num_envs):
            self._fill_misses(
                batch, scene, b, mask[b], rngs[b], hit[b], pixels[b], points[b], colors[b]
            )
        return points, colors, pixels

    def _fill_misses(
        self,
        batch: GarmentBatch,
        scene: EnvScene,
        env: int,
        mask: np.ndarray,
        rng: np.random.Generator,
        hit: np.ndarray,
        pixels: np.ndarray,
        points: np.ndarray,
        colors: np.ndarray,
    ) -> None:
        """Replace one environment's remaining misses, in place, by its hits drawn with replacement.

        Without a single sub-pixel hit it falls back to pixel centres of the mask, which hit by
        definition of the mask. ``hit (N,)``, ``pixels (N, 2)``, ``points (N, 3)``, ``colors (N, 6)``
        (colour and canonical coordinates).
        """
        missed = np.flatnonzero(~hit)
        if missed.size == 0:
            return
        pool = np.flatnonzero(hit)
        if pool.size > 0:
            source = rng.choice(pool, size=missed.size, replace=True)
            pixels[missed], points[missed] = pixels[source], points[source]
            colors[missed] = colors[source]
            return
        rows, columns = np.nonzero(mask)
        pick = rng.integers(0, rows.size, size=missed.size)
        pixels[missed] = np.stack([columns[pick], rows[pick]], axis=1) + 0.5
        ray_env = np.full(missed.size, env, np.int32)
        _, points[missed], colors[missed] = self._cast_and_shade(
            batch, scene, ray_env, pixels[missed]
        )

    def _cast_and_shade(
        self, batch: GarmentBatch, scene: EnvScene, ray_env: np.ndarray, pixels: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hit flags ``(R,)``, points ``(R, 3)`` and attributes ``(R, 6)`` (colour, then the
        canonical coordinates interpolated on the hit triangle) of host-side rays."""
        hits = self._cast(scene, ray_env, pixels)
        colors = self._shade(batch, scene, hits)
        face, bary = hits.face.numpy(), hits.bary.numpy()
        hit = face >= 0
        corners = batch.faces[np.where(hit, face, 0)]
        weights = np.stack([bary[:, 0], bary[:, 1], 1.0 - bary[:, 0] - bary[:, 1]], axis=1)
        canonical = np.einsum("rk,rkc->rc", weights, batch.canonical[corners]).astype(np.float32)
        canonical[~hit] = 0.0
        return hit, hits.point.numpy(), np.concatenate([colors.numpy(), canonical], axis=1)

    def validate_pixels(self, env_pixels: np.ndarray) -> None:
        """Raise ``ValueError`` naming the first non-finite or out-of-image pixel of ``(B, K, 2)``."""
        size = self.config.image_size
        bad_value = ~np.isfinite(env_pixels).all(axis=-1)
        outside = ~bad_value & ((env_pixels < 0.0) | (env_pixels >= size)).any(axis=-1)
        for problem, reason in ((bad_value, "is not finite"), (outside, f"lies outside [0, {size})")):
            if problem.any():
                env, index = (int(i) for i in np.argwhere(problem)[0])
                raise ValueError(
                    f"pixel {tuple(env_pixels[env, index].tolist())} (environment {env}, "
                    f"index {index}) {reason}; the image is {size}x{size} pixels"
                )


def sample_mask_pixels(mask: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Continuous ``(u, v)`` drawn uniformly over the area of the True pixels of ``mask``.

    Args:
        mask: Shape ``(H, W)``, bool, at least one True pixel.
        count: Number of samples.

    Returns:
        Shape ``(count, 2)``, float32; every sample lies inside its pixel's ``[i, i+1)`` square.
    """
    rows, columns = np.nonzero(mask)
    pick = rng.integers(0, rows.size, size=count)
    corner = np.stack([columns[pick], rows[pick]], axis=1).astype(np.float32)
    samples = (corner + rng.random((count, 2))).astype(np.float32)
    # float32 rounding could push corner + 0.99999999 onto the next pixel's edge
    return np.minimum(samples, np.nextafter(corner + 1.0, np.float32(0.0)))
