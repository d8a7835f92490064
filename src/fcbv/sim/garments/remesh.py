"""Re-triangulation of a loaded garment: the outline of the flattened mesh, split into openings and
seams, resampled and filled as the generator builds a top (:func:`_remesh`; an open front is cut
open again by :mod:`~fcbv.sim.garments.openings`), and the map from the file's vertices to the
new mesh.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import shapely
import shapely.geometry
import shapely.ops
import shapely.validation
from scipy.spatial import cKDTree

from fcbv.sim.garments.mesh import GarmentError, _unique_edges
from fcbv.sim.garments.openings import inner_openings, inner_pslg, open_layers, outline_ends, split_sides
from fcbv.sim.garments.params import GarmentConfig
from fcbv.sim.garments.procedural import (
    _Piece,
    _resample_pieces,
    _signed_areas,
    _split_sewn_chords,
    _triangulate_pslg,
    _two_layers,
    _TwoLayers,
)


_SLIVER_AREA_REL = 1e-9  # a projected face smaller than this * size^2 adds nothing to an outline
_ON_BOUNDARY_REL = 1e-6  # an outline segment this close (* size) to a file boundary edge lies on it


def _needs_remesh(flat: np.ndarray, faces: np.ndarray, config: GarmentConfig) -> bool:
    """Whether ``config.remesh`` asks to re-triangulate this flat mesh (``"auto"``: unless at least
    ``remesh_keep_fraction`` of its edges are ``remesh_keep_edge_range`` edge lengths long)."""
    if config.remesh != "auto":
        return config.remesh == "always"
    edges = _unique_edges(faces, len(flat))[0]
    lengths = np.linalg.norm(flat[edges[:, 0]] - flat[edges[:, 1]], axis=1) / config.edge_length
    low, high = config.remesh_keep_edge_range
    return float(np.mean((lengths >= low) & (lengths <= high))) < config.remesh_keep_fraction


def _flat_outline(xy: np.ndarray, faces: np.ndarray, side: np.ndarray, config: GarmentConfig, path: Path):
    """The region the flattened garment covers (the union of its projected faces).

    Each side (faces mostly on the front, mostly on the back) must exist and cover its own
    outline no more than ``max_side_overlap`` times over; holes smaller than one target
    triangle are filled.

    Returns:
        A :class:`shapely.geometry.Polygon`.
    """
    areas = np.abs(_signed_areas(xy, faces))
    size = float(np.ptp(xy, axis=0).max())
    seen = areas > _SLIVER_AREA_REL * size**2
    face_side = side[faces].sum(axis=1)
    for name, on_side in (("front", face_side > 0), ("back", face_side < 0)):
        mine = on_side & seen
        if not mine.any():
            raise GarmentError(
                f"{path}: it has no {name} side when flattened along its thinnest axis, so it is a single sheet, "
                "not a two-layer top (fcbv garments have a front and a back joined at seams)"
            )
        covered = shapely.unary_union([shapely.geometry.Polygon(t) for t in xy[faces[mine]]]).area
        overlap = float(areas[mine].sum() / covered)
        if overlap > config.max_side_overlap:
            raise GarmentError(
                f"{path}: flattened along its thinnest axis, its {name} side covers its own outline {overlap:.2f} times "
                f"over (max_side_overlap = {config.max_side_overlap:g}): the mesh folds over itself, which no flat "
                "state can hold; pass up_axis if the orientation is wrong, else lay the garment flat in a modelling tool first"
            )
    region = shapely.unary_union([shapely.geometry.Polygon(t) for t in xy[faces[seen]]])
    if isinstance(region, shapely.geometry.MultiPolygon):
        parts = sorted((p.area for p in region.geoms), reverse=True)
        raise GarmentError(
            f"{path}: flattened, it falls apart into {len(parts)} regions ({', '.join(f'{a:.3g}' for a in parts[:4])} m^2) "
            "joined only by faces seen edge-on; fcbv needs one flat garment"
        )
    holes = [ring for ring in region.interiors if shapely.geometry.Polygon(ring).area > config.edge_length**2]
    return shapely.geometry.Polygon(region.exterior, holes)


def _runs(flags: np.ndarray, lengths: np.ndarray, min_length: float) -> list[tuple[int, int, bool]]:
    """Maximal runs of equal ``flags`` around a closed loop of segments, as ``(first, count, flag)``;
    a run shorter than ``min_length`` takes its neighbours' flag (the shortest first), except the
    last sewn (True) run."""
    flags = flags.copy()
    while True:
        n = len(flags)
        change = np.flatnonzero(flags != np.roll(flags, 1))
        if len(change) == 0:
            return [(0, n, bool(flags[0]))]
        bounds = np.append(change, change[0] + n)
        runs = [(int(a), int(b - a), bool(flags[a % n])) for a, b in zip(bounds[:-1], bounds[1:])]
        sewn_runs = sum(flag for _, _, flag in runs)
        short = [
            (lengths[np.arange(a, a + k) % n].sum(), a, k, flag)
            for a, k, flag in runs
            if lengths[np.arange(a, a + k) % n].sum() < min_length and not (flag and sewn_runs == 1)
        ]
        if not short:
            return runs
        _, a, k, flag = min(short)
        flags[np.arange(a, a + k) % n] = not flag


def _corner_split(points: np.ndarray, max_turn_deg: float, min_length: float) -> list[np.ndarray]:
    """Split a polyline ``(k, 2)`` at the interior points where it turns more than
    ``max_turn_deg``, sharpest first, skipping a corner closer than ``min_length`` (along the
    line) to an end or a corner already kept."""
    d = np.diff(points, axis=0)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(d, axis=1))])
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs((np.diff(heading) + np.pi) % (2 * np.pi) - np.pi)
    cuts = [0, len(points) - 1]
    for k in np.argsort(-turn):
        if turn[k] <= math.radians(max_turn_deg):
            break
        if np.min(np.abs(arc[cuts] - arc[k + 1])) >= min_length:
            cuts.append(int(k + 1))
    cuts.sort()
    return [points[a : b + 1] for a, b in zip(cuts[:-1], cuts[1:])]


def _split_at(points: np.ndarray, marks: np.ndarray, min_length: float) -> list[np.ndarray]:
    """Split a polyline ``(k, 2)`` where it passes the points ``marks`` ``(M, 2)`` (those within
    ``min_length`` of it), skipping a split closer than ``min_length`` (along the line) to an end
    or a split already made."""
    line = shapely.geometry.LineString(points)
    if not len(marks):
        return [points]
    close = marks[shapely.distance(line, shapely.points(marks)) <= min_length]
    cuts: list[float] = []
    for along in sorted(line.project(shapely.geometry.Point(m)) for m in close):
        if min_length <= along <= line.length - min_length and all(abs(along - c) >= min_length for c in cuts):
            cuts.append(along)
    if not cuts:
        return [points]
    bounds = [0.0, *cuts, line.length]
    return [np.asarray(shapely.ops.substring(line, a, b).coords) for a, b in zip(bounds[:-1], bounds[1:])]


def _ring_pieces(ring: np.ndarray, openings, size: float, config: GarmentConfig, marks: np.ndarray | None = None) -> list[_Piece]:
    """A closed outline ring ``(N, 2)`` (no closing point) as sewn and open pieces.

    A segment lies on an opening when it runs along a boundary edge of the file's mesh
    (``openings``, their projection); seams are the rest of the outline, where the flattened
    garment folds from front to back. Pieces are also split where they pass one of ``marks``
    ``(M, 2)`` (where an inner opening meets the outline), so that a vertex sits there.
    """
    marks = np.zeros((0, 2)) if marks is None else marks
    n = len(ring)
    nxt = np.roll(ring, -1, axis=0)
    lengths = np.linalg.norm(nxt - ring, axis=1)
    on_opening = shapely.distance(openings, shapely.points(0.5 * (ring + nxt))) <= _ON_BOUNDARY_REL * size
    pieces: list[_Piece] = []
    min_length = config.min_opening_ratio * config.edge_length
    for first, count, sewn in _runs(~on_opening, lengths, min_length):
        run = ring[np.arange(first, first + count + 1) % n]
        line = shapely.geometry.LineString(run).simplify(config.outline_simplify_ratio * config.edge_length)
        for corner_part in _corner_split(np.asarray(line.coords), config.outline_corner_deg, min_length):
            for part in _split_at(corner_part, marks, min_length):
                pieces.append(_Piece(part, sewn, "seam" if sewn else "opening"))
    return pieces


def _remesh(xy: np.ndarray, faces: np.ndarray, side: np.ndarray, config: GarmentConfig, path: Path) -> _TwoLayers:
    """Re-triangulate a flattened garment at ``edge_length``, as the generator builds a top.

    The outline (see :func:`_flat_outline`) is split into openings and seams (see
    :func:`_ring_pieces`) and resampled at the edge length; Triangle fills it, and the two layers
    are built from that one triangulation, sharing the seam vertices (:func:`_two_layers`).
    Openings of the file that lie inside the outline on a side made of several panels (an open
    front, :mod:`~fcbv.sim.garments.openings`) are constraint segments of the triangulation, and
    that layer is cut open along them, so the seams stay where the file has them.

    Args:
        xy: Flat positions of the file's (cleaned) vertices, shape ``(V, 2)``, metres.
        faces: Its triangles, shape ``(F, 3)``.
        side: Its vertices' sides, shape ``(V,)``: +1 front, -1 back, 0 seam.
    """
    region = _flat_outline(xy, faces, side, config, path)
    unique, _, counts = _unique_edges(faces, len(xy))
    rim = unique[counts == 1]
    openings = shapely.geometry.MultiLineString([xy[e] for e in rim]) if len(rim) else shapely.geometry.MultiLineString()
    size = float(np.ptp(xy, axis=0).max())
    openings_inside = inner_openings(xy, faces, side, region, split_sides(xy, faces, side), config)
    marks = outline_ends(openings_inside, region, config)
    rings = [region.exterior, *region.interiors]
    chunks, sewn, segments, start = [], [], [], 0
    for ring in rings:
        pieces = _ring_pieces(np.asarray(ring.coords)[:-1], openings, size, config, marks)
        points, flags, _ = _resample_pieces(pieces, config.edge_length)
        chunks.append(points)
        sewn.append(flags)
        k = np.arange(len(points))
        segments.append(start + np.stack([k, (k + 1) % len(points)], axis=1))
        start += len(points)
    boundary = np.concatenate(chunks)
    if not np.concatenate(sewn).any():
        raise GarmentError(
            f"{path}: its whole flattened outline is open (the file's boundary edges), so no seam joins front and back: "
            "a single sheet, not a two-layer top"
        )
    resampled = shapely.geometry.Polygon(chunks[0], chunks[1:])
    if not resampled.is_valid:
        raise GarmentError(
            f"{path}: its flattened outline comes closer to itself than one edge ({config.edge_length:g} m; "
            f"{shapely.validation.explain_validity(resampled)}); a smaller --sim.garments.edge_length resolves it"
        )
    holes = np.array([shapely.geometry.Polygon(r).representative_point().coords[0] for r in region.interiors]).reshape(-1, 2)
    inner, inner_segments, cuts = inner_pslg(openings_inside, boundary, resampled, config)
    points, tris = _triangulate_pslg(
        np.vstack([boundary, inner]), np.concatenate([*segments, inner_segments]), holes, config
    )
    flags = np.zeros(len(points), dtype=bool)
    flags[: len(boundary)] = np.concatenate(sewn)
    points, tris, flags = _split_sewn_chords(points, tris, flags)
    if not cuts:
        return _two_layers(points, tris, flags, config.layer_gap_ratio)
    return open_layers(points, tris, flags, cuts, xy, faces, side, config.layer_gap_ratio)


def _nearest_on_layer(xy: np.ndarray, side: np.ndarray, targets_xy: np.ndarray, target_side: np.ndarray) -> np.ndarray:
    """For each target point, the nearest vertex that its layer holds.

    Args:
        xy, side: Vertices of a two-layer garment, shapes ``(V, 2)`` and ``(V,)``.
        targets_xy, target_side: Points and their sides, ``(T, 2)`` and ``(T,)``; a front point
            (+1) maps to a front or seam vertex, a back point (-1) to a back or seam vertex, a
            seam point (0) to any vertex.

    Returns:
        Vertex indices, shape ``(T,)``, int64.
    """
    found = np.zeros(len(targets_xy), dtype=np.int64)
    for layer in (-1, 0, 1):
        wanted = target_side == layer
        if not wanted.any():
            continue
        pool = np.flatnonzero(side * layer >= 0) if layer else np.arange(len(xy))
        found[wanted] = pool[cKDTree(xy[pool]).query(targets_xy[wanted])[1]]
    return found
