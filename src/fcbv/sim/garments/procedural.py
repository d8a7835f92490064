"""The procedural tops generator (:func:`generate_garment`): a style's outline of sewn and open
pieces, resampled at the edge length and filled by Triangle, doubled into a back and a front
layer that share the seam vertices, with canonical coordinates and landmark labels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Mapping, Sequence

import numpy as np
import shapely
import shapely.geometry

from fcbv.sim.garments.mesh import _SPLITS, Garment, GarmentError, _unique_edges
from fcbv.sim.garments.params import STYLES, GarmentConfig, split_of_id


# Small geometric tolerances (not tunable quantities, so they live here and not in the config).
_NECK_ARC_SAMPLES = 48  # polyline resolution of a curved outline piece before resampling
_MIN_OPEN_SEGMENTS = 2  # an opening needs >= 1 unshared vertex, else its edge would be sewn shut
_CLEARANCE_INDEX_SKIP = 3  # boundary neighbours closer than this along the loop are not "far apart"
_POSITION_ATOL = 1e-9  # metres; numerical noise when comparing generated coordinates
_GAP_ITERATIONS = 200  # fixed-point steps for the layer gap (converges in a handful)
_GAP_RTOL = 1e-10  # relative change at which the layer-gap iteration stops


# --------------------------------------------------------------------------------------------
# Outline: a symmetric polygon made of sewn and open pieces
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Piece:
    """A polyline of the outline, from its first to its last point (counter-clockwise)."""

    points: np.ndarray  # (k, 2)
    sewn: bool  # sewn pieces join the two layers; open pieces are openings of the garment
    tag: str  # "hem", "side", "underarm", "cuff", "sleeve_top", "shoulder", "neck", "armhole"


def _segment(a: Sequence[float], b: Sequence[float]) -> np.ndarray:
    return np.array([a, b], dtype=np.float64)


def _require(params: Mapping[str, float], names: Sequence[str], style: str) -> None:
    missing = [n for n in names if n not in params]
    if missing:
        raise GarmentError(f"style {style!r} needs parameter(s) {', '.join(missing)}")
    bad = [n for n in names if not (math.isfinite(params[n]) and params[n] >= 0)]
    if bad:
        raise GarmentError(f"style {style!r}: parameter(s) {', '.join(bad)} must be finite and >= 0")


def _neck_arc(neck_width: float, neck_depth: float, top: float) -> np.ndarray:
    """Quarter ellipse from the right neck-side point down to the neck centre."""
    t = np.linspace(math.pi / 2, 0.0, _NECK_ARC_SAMPLES)
    return np.stack([0.5 * neck_width * np.sin(t), top - neck_depth * np.cos(t)], axis=1)


def _right_half_sleeved(p: Mapping[str, float]) -> list[_Piece]:
    length, half_width = p["length"], 0.5 * p["body_width"]
    hem_half = half_width * (1.0 + p["hem_flare"])
    neck_side = np.array([0.5 * p["neck_width"], length])
    shoulder_tip = np.array([0.5 * p["shoulder_width"], length - p["shoulder_drop"]])
    underarm = np.array([half_width, shoulder_tip[1] - p["armhole_depth"]])
    angle = math.radians(p["sleeve_angle_deg"])
    along = np.array([math.cos(angle), -math.sin(angle)])  # sleeve axis, outwards and down
    across = np.array([-math.sin(angle), -math.cos(angle)])  # top seam -> underarm seam
    cuff_top = shoulder_tip + p["sleeve_length"] * along
    cuff_bottom = cuff_top + p["sleeve_width"] * across
    return [
        _Piece(_segment((0.0, 0.0), (hem_half, 0.0)), False, "hem"),
        _Piece(_segment((hem_half, 0.0), underarm), True, "side"),
        _Piece(_segment(underarm, cuff_bottom), True, "underarm"),
        _Piece(_segment(cuff_bottom, cuff_top), False, "cuff"),
        _Piece(_segment(cuff_top, shoulder_tip), True, "sleeve_top"),
        _Piece(_segment(shoulder_tip, neck_side), True, "shoulder"),
        _Piece(_neck_arc(p["neck_width"], p["neck_depth"], length), False, "neck"),
    ]


def _right_half_tank(p: Mapping[str, float]) -> list[_Piece]:
    length, half_width = p["length"], 0.5 * p["body_width"]
    hem_half = half_width * (1.0 + p["hem_flare"])
    neck_side = np.array([0.5 * p["neck_width"], length])
    strap_outer = np.array([neck_side[0] + p["strap_width"], length - p["shoulder_drop"]])
    underarm = np.array([half_width, strap_outer[1] - p["armhole_depth"]])
    # armhole: quarter ellipse scooped out of the body, from the underarm up to the strap
    t = np.linspace(0.0, math.pi / 2, _NECK_ARC_SAMPLES)
    armhole = np.stack(
        [
            half_width - (half_width - strap_outer[0]) * np.sin(t),
            strap_outer[1] - p["armhole_depth"] * np.cos(t),
        ],
        axis=1,
    )
    return [
        _Piece(_segment((0.0, 0.0), (hem_half, 0.0)), False, "hem"),
        _Piece(_segment((hem_half, 0.0), underarm), True, "side"),
        _Piece(armhole, False, "armhole"),
        _Piece(_segment(strap_outer, neck_side), True, "shoulder"),
        _Piece(_neck_arc(p["neck_width"], p["neck_depth"], length), False, "neck"),
    ]


_COMMON_PARAMS = ("body_width", "length", "hem_flare", "shoulder_drop", "neck_width", "neck_depth")
_SLEEVE_PARAMS = ("shoulder_width", "armhole_depth", "sleeve_length", "sleeve_width", "sleeve_angle_deg")
_TANK_PARAMS = ("armhole_depth", "strap_width")


def _outline_pieces(style: str, params: Mapping[str, float]) -> list[_Piece]:
    """The closed counter-clockwise outline, right half then the mirrored left half.

    The loop starts at the hem centre ``(0, 0)``; tags are prefixed ``right_`` / ``left_``.
    """
    if style not in STYLES:
        raise GarmentError(f"unknown garment style {style!r}; expected one of {STYLES}")
    if style == "tank_top":
        _require(params, _COMMON_PARAMS + _TANK_PARAMS, style)
        right = _right_half_tank(params)
    else:
        _require(params, _COMMON_PARAMS + _SLEEVE_PARAMS, style)
        right = _right_half_sleeved(params)
    mirror = np.array([-1.0, 1.0])
    left = [_Piece(pc.points[::-1] * mirror, pc.sewn, "left_" + pc.tag) for pc in reversed(right)]
    right = [_Piece(pc.points, pc.sewn, "right_" + pc.tag) for pc in right]
    return right + left


@dataclass(frozen=True)
class _Boundary:
    """The outline resampled at the edge length."""

    points: np.ndarray  # (Nb, 2), counter-clockwise, no repeated closing point
    sewn: np.ndarray  # (Nb,) bool, True where the vertex lies on a sewn piece (corners included)
    members: dict[str, np.ndarray]  # piece tag -> boundary indices on it (both end points)
    corners: dict[str, np.ndarray]  # named outline points used for landmarks, (2,) each


def _resample_polyline(points: np.ndarray, edge_length: float, min_segments: int) -> np.ndarray:
    """Equally spaced points along ``points`` at about ``edge_length``, last point excluded."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(min_segments, int(round(arc[-1] / edge_length)))
    s = arc[-1] * np.arange(n) / n
    return np.stack([np.interp(s, arc, points[:, 0]), np.interp(s, arc, points[:, 1])], axis=1)


def _resample_pieces(pieces: list[_Piece], edge_length: float) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """One closed loop of pieces resampled at ``edge_length``, each piece's end points kept.

    A vertex where a sewn piece meets an open one is sewn; an open piece gets at least
    ``_MIN_OPEN_SEGMENTS`` segments, so that it has an unshared vertex.

    Returns:
        ``(points (Nb, 2), sewn (Nb,) bool, members)``: the loop without its closing point, and
        piece tag -> indices of its points (both end points).
    """
    chunks, sewn, members = [], [], {}
    start = 0
    for k, pc in enumerate(pieces):
        pts = _resample_polyline(pc.points, edge_length, 1 if pc.sewn else _MIN_OPEN_SEGMENTS)
        previous_sewn = pieces[k - 1].sewn  # the first point also ends the previous piece
        flags = np.full(len(pts), pc.sewn)
        flags[0] = pc.sewn or previous_sewn
        chunks.append(pts)
        sewn.append(flags)
        members[pc.tag] = np.arange(start, start + len(pts) + 1)  # + the next piece's start
        start += len(pts)
    total = start
    members = {tag: idx % total for tag, idx in members.items()}
    return np.concatenate(chunks), np.concatenate(sewn), members


def _resample_outline(pieces: list[_Piece], edge_length: float) -> _Boundary:
    points, sewn, members = _resample_pieces(pieces, edge_length)
    corners = {}
    for side in ("left", "right"):
        hem = points[members[f"{side}_hem"]]
        corners[f"{side}_hem"] = hem[np.argmax(np.abs(hem[:, 0]))]
        # shoulder tip: where the shoulder seam meets the sleeve (or the armhole on a tank top)
        shoulder = pieces[[pc.tag for pc in pieces].index(f"{side}_shoulder")].points
        corners[f"{side}_shoulder"] = shoulder[0] if side == "right" else shoulder[-1]
    return _Boundary(points, sewn, members, corners)


def _outline_fault(boundary: _Boundary, config: GarmentConfig) -> str:
    """Why the resampled outline cannot be meshed cleanly, or ``""`` when it can."""
    polygon = shapely.geometry.Polygon(boundary.points)
    if not polygon.is_valid:
        return "the outline intersects itself"
    pts = boundary.points
    n = len(pts)
    dist = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
    idx = np.arange(n)
    gap = np.abs(idx[:, None] - idx[None, :])
    far_along_loop = np.minimum(gap, n - gap) >= _CLEARANCE_INDEX_SKIP
    closest = dist[far_along_loop].min()
    if closest < config.min_clearance_ratio * config.edge_length:
        return f"two parts of the outline are only {closest:.4f} m apart"
    return ""


# --------------------------------------------------------------------------------------------
# Triangulation and the two layers
# --------------------------------------------------------------------------------------------


def _triangulate(boundary: _Boundary, config: GarmentConfig) -> tuple[np.ndarray, np.ndarray]:
    """Near-uniform triangles filling the outline; boundary points stay first and unchanged.

    Triangle's ``Y`` switch forbids Steiner points on the boundary, so the boundary vertices are
    exactly the resampled outline (indices ``0 .. Nb-1``) and their sewn / open flags hold.
    """
    nb = len(boundary.points)
    segments = np.stack([np.arange(nb), (np.arange(nb) + 1) % nb], axis=1)
    return _triangulate_pslg(boundary.points, segments, np.zeros((0, 2)), config)


def _triangulate_pslg(
    boundary: np.ndarray, segments: np.ndarray, holes: np.ndarray, config: GarmentConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Triangle's quality mesh of the region that closed loops of ``segments`` bound.

    Args:
        boundary: Loop vertices, shape ``(Nb, 2)``; they come back first and unchanged.
        segments: Loop edges, shape ``(S, 2)``, indices into ``boundary``.
        holes: One point inside each hole of the region, shape ``(H, 2)``.
        config: ``min_angle``, ``max_area_factor`` and ``edge_length``.

    Returns:
        ``(points (V2, 2), tris (F2, 3))``, triangles counter-clockwise.
    """
    import triangle  # local: only the generator and the re-triangulating loader need it

    nb = len(boundary)
    max_area = config.max_area_factor * config.edge_length**2
    switches = f"pq{config.min_angle:g}a{max_area:.12f}YQ"
    geometry = {"vertices": boundary, "segments": segments}
    if len(holes):
        geometry["holes"] = holes
    out = triangle.triangulate(geometry, switches)
    points = np.asarray(out["vertices"], dtype=np.float64)
    tris = np.asarray(out["triangles"], dtype=np.int64)
    if len(points) < nb or not np.allclose(points[:nb], boundary, atol=_POSITION_ATOL):
        raise GarmentError("triangulation moved boundary vertices")  # Triangle contract broken
    return points, _counter_clockwise(points, tris)


def _signed_areas(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    a, b, c = points[tris[:, 0]], points[tris[:, 1]], points[tris[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def _counter_clockwise(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    tris = tris.copy()
    clockwise = _signed_areas(points, tris) < 0
    tris[clockwise] = tris[clockwise][:, [0, 2, 1]]
    return tris


def _split_sewn_chords(points: np.ndarray, tris: np.ndarray, sewn: np.ndarray):
    """Split interior edges whose two end points are both sewn.

    Such a chord would exist in both layers with the same two (shared) vertices: four faces on
    one edge, or two coincident faces where a triangle has three sewn corners. Inserting its
    midpoint (an unshared interior vertex) removes both faults.

    Returns:
        ``(points (V2', 2), tris (F2', 3), sewn (V2',))``.
    """
    points, tris, sewn = points.copy(), tris.copy(), sewn.copy()
    while True:
        unique, inverse, counts = _unique_edges(tris, len(points))
        chords = np.flatnonzero((counts == 2) & sewn[unique[:, 0]] & sewn[unique[:, 1]])
        if len(chords) == 0:
            return points, tris, sewn
        a, b = unique[chords[0]]
        faces = np.flatnonzero(inverse == chords[0]) % len(tris)
        m = len(points)
        points = np.vstack([points, 0.5 * (points[a] + points[b])])
        sewn = np.append(sewn, False)
        new = []
        for f in faces:
            tri = tris[f]
            k = int(np.flatnonzero((tri != a) & (tri != b))[0])
            apex, p, q = tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]  # p -> q is the chord, CCW
            new += [[apex, p, m], [apex, m, q]]
        tris = np.vstack([np.delete(tris, faces, axis=0), np.array(new, dtype=np.int64)])


def _consistent_layer_gap(xy: np.ndarray, height: np.ndarray, faces: np.ndarray, ratio: float) -> float:
    """The gap with ``gap == ratio * mean edge length`` once vertices sit at ``z = gap * height``.

    The simulator sets its self-contact distance to ``ratio * mean edge`` of the rest mesh; the
    edges that climb from a layer to a seam get longer with the gap, so solve for it (a
    contraction: fixed-point iteration converges).

    Args:
        xy: Flat positions, shape ``(V, 2)``.
        height: Per-vertex height in units of the gap (0 back, 0.5 seam, 1 front), shape ``(V,)``.
        faces: Triangles, shape ``(F, 3)``.
        ratio: ``GarmentConfig.layer_gap_ratio``.
    """
    edges = _unique_edges(faces, len(xy))[0]
    planar = np.sum((xy[edges[:, 0]] - xy[edges[:, 1]]) ** 2, axis=1)
    rise = (height[edges[:, 0]] - height[edges[:, 1]]) ** 2
    gap = ratio * float(np.sqrt(planar).mean())
    for _ in range(_GAP_ITERATIONS):
        new = ratio * float(np.sqrt(planar + gap**2 * rise).mean())
        if abs(new - gap) <= _GAP_RTOL * gap:
            return new
        gap = new
    return gap


@dataclass(frozen=True)
class _TwoLayers:
    vertices: np.ndarray  # (V, 3)
    faces: np.ndarray  # (F, 3)
    side: np.ndarray  # (V,) +1 front, -1 back, 0 seam
    front_of: np.ndarray  # (V2,) 2D vertex -> front-layer vertex (== itself where sewn)
    layer_gap: float


def _two_layers(points: np.ndarray, tris: np.ndarray, sewn: np.ndarray, gap_ratio: float) -> _TwoLayers:
    """Back layer = every 2D vertex (indices kept), front layer = copies of the unsewn ones.

    The front layer sits ``gap = gap_ratio * mean edge`` above the back one, seams half-way.
    """
    n2 = len(points)
    front_of = np.arange(n2)
    unsewn = np.flatnonzero(~sewn)
    front_of[unsewn] = n2 + np.arange(len(unsewn))
    side = np.concatenate([np.where(sewn, 0, -1), np.ones(len(unsewn), dtype=np.int64)])
    xy = np.vstack([points, points[unsewn]])
    back_faces = tris[:, [0, 2, 1]]  # clockwise seen from +z: normals point down (-z)
    front_faces = front_of[tris]  # counter-clockwise: normals point up (+z)
    faces = np.vstack([back_faces, front_faces])
    height = 0.5 * (1.0 + side)
    layer_gap = _consistent_layer_gap(xy, height, faces, gap_ratio)
    return _TwoLayers(
        vertices=np.column_stack([xy, layer_gap * height]),
        faces=faces,
        side=side,
        front_of=front_of,
        layer_gap=layer_gap,
    )


def _canonical(xy: np.ndarray, side: np.ndarray) -> np.ndarray:
    """(u, v, side) with u, v the position normalised over the pattern's bounding box."""
    low, high = xy.min(axis=0), xy.max(axis=0)
    uv = (xy - low) / np.maximum(high - low, _POSITION_ATOL)
    return np.column_stack([uv, side]).astype(np.float32)


def _within(xy: np.ndarray, point: np.ndarray, radius: float) -> np.ndarray:
    return np.flatnonzero(np.linalg.norm(xy - point, axis=1) <= radius).astype(np.int64)


def _generated_labels(
    boundary: _Boundary, layers: _TwoLayers, config: GarmentConfig
) -> dict[str, np.ndarray]:
    xy = layers.vertices[:, :2]
    radius = config.landmark_radius_ratio * config.edge_length

    def both_layers(idx2d: np.ndarray) -> np.ndarray:
        return np.unique(np.concatenate([idx2d, layers.front_of[idx2d]])).astype(np.int64)

    cuff_tag = "armhole" if "right_armhole" in boundary.members else "cuff"
    neck = np.concatenate([boundary.members["right_neck"], boundary.members["left_neck"]])
    return {
        "left_shoulder": _within(xy, boundary.corners["left_shoulder"], radius),
        "right_shoulder": _within(xy, boundary.corners["right_shoulder"], radius),
        "left_cuff": both_layers(boundary.members[f"left_{cuff_tag}"]),
        "right_cuff": both_layers(boundary.members[f"right_{cuff_tag}"]),
        "left_hem": _within(xy, boundary.corners["left_hem"], radius),
        "right_hem": _within(xy, boundary.corners["right_hem"], radius),
        "collar": both_layers(neck),
    }


def generate_garment(
    style: str,
    params: Mapping[str, float],
    config: GarmentConfig | None = None,
    *,
    name: str | None = None,
    garment_id: int | None = None,
    split: str | None = None,
) -> Garment:
    """Build the two-layer flat mesh of one top.

    Args:
        style: One of :data:`STYLES`.
        params: Shape parameters as :func:`sample_params` returns them (metres, degrees).
        config: Resolution and tolerances; defaults to ``GarmentConfig()``.
        name: Defaults to ``"<style>-<id>"`` (or the style alone).
        garment_id: Registry id, stored on the garment.
        split: ``"train"`` / ``"unseen"``; defaults to the id's split, else ``"train"``.

    Returns:
        A :class:`Garment` with ``V = 2 * V2 - S`` vertices (``V2`` pattern vertices, ``S`` of
        them on sewn seams), every :data:`LANDMARKS` label and ``canonical`` (u, v, side).
    """
    config = config or GarmentConfig()
    if split is None:
        split = split_of_id(garment_id, config) if garment_id is not None else "train"
    if split not in _SPLITS:
        raise GarmentError(f"a generated garment's split is one of {_SPLITS}, got {split!r}")
    boundary = _resample_outline(_outline_pieces(style, params), config.edge_length)
    fault = _outline_fault(boundary, config)
    if fault:
        raise GarmentError(f"{style} with parameters {dict(params)}: {fault}")
    points, tris = _triangulate(boundary, config)
    sewn = np.zeros(len(points), dtype=bool)
    sewn[: len(boundary.points)] = boundary.sewn
    points, tris, sewn = _split_sewn_chords(points, tris, sewn)
    # centre the pattern's bounding box on the origin (the loader does the same)
    offset = 0.5 * (points.min(axis=0) + points.max(axis=0))
    points = points - offset
    boundary = replace(
        boundary,
        points=boundary.points - offset,
        corners={key: corner - offset for key, corner in boundary.corners.items()},
    )
    layers = _two_layers(points, tris, sewn, config.layer_gap_ratio)
    if name is None:
        name = style if garment_id is None else f"{style}-{garment_id:04d}"
    return Garment(
        name=name,
        vertices=layers.vertices.astype(np.float32),
        faces=layers.faces.astype(np.int32),
        canonical=_canonical(layers.vertices[:, :2], layers.side),
        labels=_generated_labels(boundary, layers, config),
        garment_id=None if garment_id is None else int(garment_id),
        split=split,
        style=style,
        params={k: float(v) for k, v in params.items()},
    )
