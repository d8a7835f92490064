"""Garment coverage: top-down projected area relative to the flat rest state, and the paper's reward.

The projected area is measured by rasterising every triangle's xy projection onto a grid of
``cell_size`` cells laid over each environment's own xy bounding box, counting a cell once when
its centre lies inside at least one triangle (orthographic view along -z, so lifting a garment
does not change it and overlapping layers count once).

Why rasterisation rather than downward ray casts: the cost is proportional to the triangles'
projected area plus their number (~6k triangles touching ~10 cells each for a 3k-vertex top),
needs no BVH, and one launch over all triangles of all environments serves B garments; ray
casting pays a BVH build plus one BVH traversal per cell of the bounding box. Cells are claimed
with ``atomic_max`` (which returns the old value), so each covered cell is counted exactly once
on CPU and GPU alike and only ``B`` counts travel back to the host.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import warp as wp

from fcbv.config import check_ranges
from fcbv.sim.batch import GarmentBatch
from fcbv.sim.camera import Positions, batch_arrays, device_positions, env_bounds
from fcbv.sim.garments import Garment


@dataclass(frozen=True)
class CoverageConfig:
    """Discretisation of the area measurement and the reward shaping."""

    # our choice: 4 mm cells. Cell-centre sampling errs only along the outline: about
    # perimeter * cell_size / 4 in absolute terms, i.e. < 0.5 % for a 0.4 m square (typically
    # far less: errors of opposite sign cancel) and less for a full-size top
    cell_size: float = 0.004
    # paper: reward r = max(tanh(alpha * delta_coverage), 0) with alpha = 2
    reward_alpha: float = 2.0

    def __post_init__(self) -> None:
        check_ranges(self, cell_size=">0", reward_alpha=">0")


#: Barycentric slack of the point-in-triangle test. A cell centre that lies on an edge shared by
#: two triangles must be claimed by at least one of them, but float32 round-off can put it
#: outside both; 1e-5 of a triangle's height (~0.1 um for 1 cm triangles) adds no visible area.
BARYCENTRIC_SLACK = wp.constant(1.0e-5)


@wp.func
def edge_function(a: wp.vec2, b: wp.vec2, p: wp.vec2) -> float:
    """Twice the signed area of triangle (a, b, p): positive when p lies left of a -> b."""
    return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])


@wp.func
def covers_point(a: wp.vec2, b: wp.vec2, c: wp.vec2, p: wp.vec2, doubled_area: float) -> bool:
    """Whether p lies inside triangle abc (signed doubled area given), boundary included."""
    slack = -BARYCENTRIC_SLACK * wp.abs(doubled_area)
    winding = wp.sign(doubled_area)
    return (
        edge_function(a, b, p) * winding >= slack
        and edge_function(b, c, p) * winding >= slack
        and edge_function(c, a, p) * winding >= slack
    )


@wp.func
def first_cell(lowest: float, origin: float, cell_size: float) -> int:
    """Index of the first cell whose centre ``origin + (i + 0.5) * cell_size`` may be >= lowest.

    One cell early: round-off must not drop a centre lying exactly on the bound.
    """
    return wp.max(int(wp.floor((lowest - origin) / cell_size - 0.5)), 0)


@wp.func
def last_cell(highest: float, origin: float, cell_size: float, count: int) -> int:
    """Index of the last cell whose centre may be <= highest (one cell late, as for first_cell)."""
    return wp.min(int(wp.ceil((highest - origin) / cell_size - 0.5)), count - 1)


@wp.kernel
def rasterize_top_view(
    # input
    positions: wp.array(dtype=wp.vec3),
    face_indices: wp.array(dtype=wp.int32),
    face_env: wp.array(dtype=wp.int32),
    grid_origin: wp.array(dtype=wp.vec2),
    grid_columns: wp.array(dtype=wp.int32),
    grid_rows: wp.array(dtype=wp.int32),
    grid_start: wp.array(dtype=wp.int32),
    cell_size: float,
    # output
    occupied: wp.array(dtype=wp.int32),
    covered_cells: wp.array(dtype=wp.int32),
):
    """Claim the cells whose centres triangle f's xy projection covers: (F,) -> cells, (B,).

    ``occupied`` holds every environment's grid back to back (environment b's cell (row, column)
    at ``grid_start[b] + row * grid_columns[b] + column``); ``covered_cells[b]`` counts b's
    claimed cells, each once.
    """
    f = wp.tid()
    env = face_env[f]
    a3 = positions[face_indices[3 * f + 0]]
    b3 = positions[face_indices[3 * f + 1]]
    c3 = positions[face_indices[3 * f + 2]]
    a = wp.vec2(a3[0], a3[1])
    b = wp.vec2(b3[0], b3[1])
    c = wp.vec2(c3[0], c3[1])
    doubled_area = edge_function(a, b, c)
    if doubled_area == 0.0:
        return  # seen edge-on from above: no projected area
    origin = grid_origin[env]
    columns = grid_columns[env]
    lower = wp.min(wp.min(a, b), c)
    upper = wp.max(wp.max(a, b), c)
    first_column = first_cell(lower[0], origin[0], cell_size)
    last_column = last_cell(upper[0], origin[0], cell_size, columns)
    first_row = first_cell(lower[1], origin[1], cell_size)
    last_row = last_cell(upper[1], origin[1], cell_size, grid_rows[env])
    for row in range(first_row, last_row + 1):
        for column in range(first_column, last_column + 1):
            p = origin + wp.vec2((float(column) + 0.5) * cell_size, (float(row) + 0.5) * cell_size)
            if covers_point(a, b, c, p, doubled_area):
                if wp.atomic_max(occupied, grid_start[env] + row * columns + column, 1) == 0:
                    wp.atomic_add(covered_cells, env, 1)


@dataclass(frozen=True)
class _Grids:
    """Per-environment raster grids (host copies for sizing, device copies for the kernel)."""

    origin: np.ndarray  # (B, 2) float32, lower-left corner of each bounding box
    columns: np.ndarray  # (B,) int32
    rows: np.ndarray  # (B,) int32
    start: np.ndarray  # (B + 1,) int64, offsets into the concatenated cells


def _grids_over_bounds(bounds: np.ndarray, cell_size: float) -> _Grids:
    """One grid per environment covering its xy bounding box ``bounds (B, 2, 3)``."""
    lower, upper = bounds[:, 0, :2], bounds[:, 1, :2]
    if not np.isfinite(bounds).all():
        raise ValueError("particle positions contain NaN or infinity")
    # one cell more than the span needs, so float round-off can never drop the last centre
    shape = np.floor((upper - lower) / cell_size).astype(np.int64) + 1
    cells = shape[:, 0] * shape[:, 1]
    start = np.concatenate([[0], np.cumsum(cells)])
    if start[-1] > np.iinfo(np.int32).max:
        raise ValueError(f"{start[-1]} raster cells exceed int32 indexing; use a larger cell_size")
    return _Grids(
        origin=lower.astype(np.float32),
        columns=shape[:, 0].astype(np.int32),
        rows=shape[:, 1].astype(np.int32),
        start=start,
    )


def projected_area(
    batch: GarmentBatch, positions: Positions, config: CoverageConfig, device: str = "cpu"
) -> np.ndarray:
    """Top-down (orthographic, along -z) projected area of each environment's garment.

    Args:
        batch: The B garments.
        positions: Current particle positions, numpy ``(P, 3)`` or ``wp.array(dtype=wp.vec3)``.
        config: Raster cell size.
        device: Warp device to compute on.

    Returns:
        Areas in square metres, shape ``(B,)``, float64.
    """
    positions = device_positions(batch, positions, device)
    arrays = batch_arrays(batch, device)
    grids = _grids_over_bounds(env_bounds(batch, positions, device), config.cell_size)
    occupied = wp.zeros(int(grids.start[-1]), dtype=wp.int32, device=device)
    covered_cells = wp.zeros(batch.num_envs, dtype=wp.int32, device=device)
    wp.launch(
        rasterize_top_view,
        dim=int(batch.face_start[-1]),
        inputs=[
            positions,
            arrays.face_indices,
            arrays.face_env,
            wp.array(grids.origin, dtype=wp.vec2, device=device),
            wp.array(grids.columns, dtype=wp.int32, device=device),
            wp.array(grids.rows, dtype=wp.int32, device=device),
            wp.array(grids.start[:-1].astype(np.int32), dtype=wp.int32, device=device),
            float(config.cell_size),
        ],
        outputs=[occupied, covered_cells],
        device=device,
    )
    return covered_cells.numpy().astype(np.float64) * config.cell_size**2


#: Flat area per garment object (dropped with the garment) and cell size.
_flat_area_cache: "weakref.WeakKeyDictionary[Garment, dict[float, float]]" = (
    weakref.WeakKeyDictionary()
)


def flat_area(garment: Garment, config: CoverageConfig, device: str = "cpu") -> float:
    """Projected area of the garment's flat rest state (``garment.vertices``), square metres.

    Cached per garment object and cell size, and measured with exactly the grid that
    :func:`projected_area` lays over the same vertices, so the coverage of the flat state is
    1.0 up to round-off whatever the cell size.

    Raises:
        ValueError: The rest state has no projected area.
    """
    per_cell_size = _flat_area_cache.setdefault(garment, {})
    if config.cell_size not in per_cell_size:
        single = GarmentBatch.from_garments([garment])
        area = float(projected_area(single, single.rest_positions, config, device)[0])
        if area <= 0.0:
            raise ValueError(f"garment {garment.name!r} has no projected area in its rest state")
        per_cell_size[config.cell_size] = area
    return per_cell_size[config.cell_size]


def coverage(
    batch: GarmentBatch, positions: Positions, config: CoverageConfig, device: str = "cpu"
) -> np.ndarray:
    """Projected area of each garment over its flat area, shape ``(B,)`` (1.0 when flat).

    Not clipped: a garment that covers table its flat state does not (an open front's panels
    beside its back, a little stretch) measures above 1 (docs/simulator.md, "Coverage").
    """
    flat = np.array([flat_area(g, config, device) for g in batch.garments])
    return projected_area(batch, positions, config, device) / flat


def reward(
    coverage_before: np.ndarray,
    coverage_after: np.ndarray,
    alpha: float = CoverageConfig.reward_alpha,
) -> np.ndarray:
    """Paper reward ``max(tanh(alpha * (after - before)), 0)``, elementwise over any shape."""
    delta = np.asarray(coverage_after, np.float64) - np.asarray(coverage_before, np.float64)
    return np.maximum(np.tanh(alpha * delta), 0.0)
