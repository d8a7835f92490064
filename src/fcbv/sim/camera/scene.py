"""The batch's device arrays that the camera and coverage share: its topology, uploaded once per
device (:func:`batch_arrays`), particle positions on the device, per-environment bounds, and
:class:`EnvScene`, every environment in one ray-casting mesh on a grid of offsets.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import Union

import numpy as np
import warp as wp

from fcbv.sim.batch import GarmentBatch
from fcbv.sim.camera.kernels import accumulate_env_bounds, offset_env_positions


#: Particle positions as numpy ``(P, 3)`` float32 or a ``wp.array(dtype=wp.vec3)`` of length P.
Positions = Union[np.ndarray, wp.array]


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
