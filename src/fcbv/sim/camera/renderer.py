"""The camera: :class:`CameraConfig`, :class:`Camera` (rendering, point-cloud sampling, pixel ray
casting), what it returns (:class:`Observation`, :class:`RenderedImages`, :class:`EmptyViewError`),
the garments' colours (:func:`garment_colors`) and the sampling of mask pixels.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import warp as wp

from fcbv.config import check_ranges
from fcbv.sim.batch import GarmentBatch
from fcbv.sim.camera.kernels import cast_camera_rays, fill_pixel_centre_rays, shade_hits
from fcbv.sim.camera.pinhole import PinholeGeometry, look_at_rotation
from fcbv.sim.camera.scene import EnvScene, Positions, build_env_scene, device_positions
from fcbv.sim.garments import Garment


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


#: A batched ray cast for :func:`draw_hits`: environment indices ``(R,)`` and continuous pixels
#: ``(R, 2)`` -> whether each ray hits the garment ``(R,)`` and what it finds there ``(R, C)``.
RayCast = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def draw_hits(masks: np.ndarray, count: int, rngs: Sequence[np.random.Generator], cast: RayCast,
              rounds: int) -> tuple[np.ndarray, np.ndarray]:
    """Exactly ``count`` hits per environment, drawn as the camera draws every observation:
    continuous pixels uniformly over the mask's pixels (:func:`sample_mask_pixels`), the rays
    that slip past a silhouette edge drawn again for ``rounds`` rounds, and those that still
    miss replaced by hits drawn with replacement (without a single hit: pixel centres of the
    mask, which hit by the mask's definition).

    Args:
        masks: ``(B, H, W)`` bool, each with a True pixel (pixel centre rays that hit).
        count: Hits per environment.
        rngs: One generator per environment.
        cast: Casts rays (all environments' of a round in one call).
        rounds: How often misses are drawn again.

    Returns:
        ``pixels`` ``(B, count, 2)`` and what ``cast`` found there, ``(B, count, C)``, float32.
    """
    num_envs = len(masks)
    pixels = np.zeros((num_envs, count, 2), np.float32)
    found = np.zeros((num_envs, count, 0), np.float32)
    hit = np.zeros((num_envs, count), bool)
    for _ in range(1 + rounds):
        todo = ~hit
        if not todo.any():
            break
        for b in range(num_envs):
            pixels[b, todo[b]] = sample_mask_pixels(masks[b], int(todo[b].sum()), rngs[b])
        env, index = np.nonzero(todo)  # all environments' rays in one cast
        hit[env, index], values = cast(env, pixels[env, index])
        if not found.shape[-1]:
            found = np.zeros((num_envs, count, values.shape[-1]), np.float32)
        found[env, index] = values
    for b in range(num_envs):
        missed = np.flatnonzero(~hit[b])
        if missed.size == 0:
            continue
        pool = np.flatnonzero(hit[b])
        if pool.size > 0:
            source = rngs[b].choice(pool, size=missed.size, replace=True)
            pixels[b, missed], found[b, missed] = pixels[b, source], found[b, source]
            continue
        rows, columns = np.nonzero(masks[b])
        pick = rngs[b].integers(0, rows.size, size=missed.size)
        pixels[b, missed] = np.stack([columns[pick], rows[pick]], axis=1) + 0.5
        _, found[b, missed] = cast(np.full(missed.size, b, np.int32), pixels[b, missed])
    return pixels, found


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


class Camera(PinholeGeometry):
    """Pinhole RGB-D camera over every environment of a batch: overhead by default (the policy's
    view), or posed (``CameraConfig.position``) for a second view.

    Args:
        config: Geometry, appearance and sampling settings.
        device: Warp device the ray casting runs on (``"cpu"``, ``"cuda:0"``, ...).
    """

    #: The rule the camera draws its observations by, reachable through a camera by code that
    #: must not import the simulator (``fcbv infer`` draws a depth view's observation with it).
    draw_hits = staticmethod(draw_hits)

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

    # ----- rendering -------------------------------------------------------------------------

    def render(self, batch: GarmentBatch, positions: Positions, scene: EnvScene | None = None) -> RenderedImages:
        """Depth, colour and garment mask of every environment (one ray per pixel centre);
        ``scene``: the batch's :meth:`scene` of ``positions`` if already built."""
        return self._render_scene(batch, scene if scene is not None else self.scene(batch, positions))

    def observe(
        self,
        batch: GarmentBatch,
        positions: Positions,
        rng: np.random.Generator | Sequence[np.random.Generator],
        scene: EnvScene | None = None,
    ) -> list[Observation]:
        """Images plus an N-point coloured cloud of every environment's garment.

        ``rng`` is one generator shared by all environments or one per environment (then an
        environment's cloud does not depend on which other environments share the batch).

        Points are drawn at continuous sub-pixel positions, uniformly over the garment mask;
        rays that slip past a silhouette edge are re-drawn for ``max_resample_rounds`` rounds,
        and any remainder repeats hits drawn with replacement. ``scene``: the batch's
        :meth:`scene` of ``positions`` if already built.

        Raises:
            EmptyViewError: An environment's garment covers no pixel (names the garment).
        """
        scene = scene if scene is not None else self.scene(batch, positions)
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
        self, batch: GarmentBatch, positions: Positions, env_pixels: np.ndarray, scene: EnvScene | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """3D garment points behind pixels, each pixel cast into its own environment.

        Args:
            env_pixels: Continuous ``(u, v)`` per environment, shape ``(B, K, 2)``.
            scene: The batch's :meth:`scene` of ``positions`` if already built.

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
        scene = scene if scene is not None else self.scene(batch, positions)
        hits = self._cast(scene, ray_env, env_pixels.reshape(-1, 2))
        points = hits.point.numpy().reshape(num_envs, count, 3)
        hit = (hits.face.numpy() >= 0).reshape(num_envs, count)
        return points, hit

    def scene(self, batch: GarmentBatch, positions: Positions) -> EnvScene:
        """The ray-casting scene of ``positions`` (every environment of ``batch`` in one mesh,
        :func:`~fcbv.sim.camera.scene.build_env_scene`): what :meth:`render`, :meth:`observe`
        and :meth:`raycast_pixels` cast into, built anew unless they are handed one."""
        positions = device_positions(batch, positions, self.device)
        # rays reach at most max_depth along the axis, where the view is widest
        if self.config.position is None:
            view_radius = math.sqrt(2.0) * self.table_half_extent * self._max_depth / self.config.height
        else:
            reach = self._position + self._max_depth * self._ray_directions(self._image_corners())
            view_radius = float(np.linalg.norm(reach[:, :2], axis=1).max())
        return build_env_scene(batch, positions, self.device, self.config.env_spacing, view_radius)

    # ----- internals -------------------------------------------------------------------------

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
        """Exactly N hits per environment (:func:`draw_hits`).

        Returns:
            points ``(B, N, 3)``, attributes ``(B, N, 6)`` (colour, then canonical coordinates)
            and pixels ``(B, N, 2)``, float32.
        """

        def cast(ray_env: np.ndarray, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            hit, points, attributes = self._cast_and_shade(batch, scene, ray_env, pixels)
            return hit, np.concatenate([points, attributes], axis=1)

        pixels, found = draw_hits(mask, self.config.num_points, rngs, cast, self.config.max_resample_rounds)
        return np.ascontiguousarray(found[..., :3]), np.ascontiguousarray(found[..., 3:]), pixels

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
