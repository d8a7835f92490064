"""The mesh file loader (:func:`load_garment`): OBJ / PLY reading and its checks, clean-up, units
and scale, the garment frame, flattening into the two-layer rest state, and landmarks.
"""

from __future__ import annotations

import math
import numbers
import re
import warnings
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from fcbv.sim.garments.mesh import Garment, GarmentError, _degenerate_mask, _first_unique_faces, _mean_edge_3d, _unique_edges
from fcbv.sim.garments.params import GarmentConfig
from fcbv.sim.garments.procedural import _canonical, _consistent_layer_gap, _signed_areas, _within
from fcbv.sim.garments.remesh import _nearest_on_layer, _needs_remesh, _remesh


_OBJ_FACE = re.compile(r"^f\s")


def _polygon_faces_obj(path: Path) -> tuple[int, int]:
    """(number of 'f' lines with other than 3 vertices, line number of the first) of an .obj."""
    count, first = 0, 0
    with open(path, encoding="utf-8", errors="replace") as fh:
        for number, line in enumerate(fh, start=1):
            if _OBJ_FACE.match(line) and len(line.split()) != 4:
                count += 1
                first = first or number
    return count, first


def _polygon_faces_ply(path: Path) -> tuple[int, int]:
    """(number of faces with other than 3 vertices, index of the first) of a .ply."""
    from trimesh.exchange import ply  # private readers: trimesh triangulates before we can look

    with open(path, "rb") as fh:
        elements, is_ascii, _ = ply._parse_header(fh)
        (ply._ply_ascii if is_ascii else ply._ply_binary)(elements, fh)
    data = elements.get("face", {}).get("data")
    if data is None:
        return 0, 0
    if isinstance(data, dict):
        lists = next(iter(data.values()), [])
        sizes = np.array([len(face) for face in lists], dtype=np.int64)
    else:
        field_name = data.dtype.names[0]
        sizes = np.asarray(data[field_name]["f0"], dtype=np.int64)
    bad = np.flatnonzero(sizes != 3)
    return len(bad), int(bad[0]) if len(bad) else 0


def _check_triangular_file(path: Path) -> None:
    """trimesh silently triangulates quads and polygons, so look at the raw file first."""
    suffix = path.suffix.lower()
    if suffix == ".obj":
        count, first = _polygon_faces_obj(path)
        where = f"first on line {first}"
    elif suffix == ".ply":
        try:
            count, first = _polygon_faces_ply(path)
        except Exception:  # an unreadable .ply: trimesh.load below reports it
            return
        where = f"first is face {first}"
    else:
        return  # other formats (stl, off, glb) are checked only after trimesh has loaded them
    if count:
        raise GarmentError(
            f"{path}: {count} face(s) are not triangles ({where}); fcbv needs a triangle mesh "
            "(triangulate it, e.g. in Blender, so the triangulation is yours, not a guess)"
        )


def _read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    if not path.is_file():
        raise GarmentError(f"{path}: no such garment file")
    _check_triangular_file(path)
    try:
        mesh = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:
        raise GarmentError(f"{path}: trimesh cannot read it ({type(exc).__name__}: {exc})") from exc
    vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64)
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    if len(vertices) == 0 or len(faces) == 0:
        raise GarmentError(f"{path}: empty mesh ({len(vertices)} vertices, {len(faces)} faces)")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise GarmentError(f"{path}: faces are not triangles (shape {faces.shape})")
    bad = np.flatnonzero(~np.isfinite(vertices).all(axis=1))
    if len(bad):
        raise GarmentError(
            f"{path}: {len(bad)} vertex/vertices have NaN or infinite coordinates (first {bad[0]})"
        )
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise GarmentError(
            f"{path}: face indices span {faces.min()}..{faces.max()}, {len(vertices)} vertices"
        )
    return vertices, faces


def _merge_close_vertices(vertices: np.ndarray, tolerance: float) -> np.ndarray:
    """Map old vertex -> new vertex, merging vertices within ``tolerance`` (split UV seams).

    New vertices keep the order of their first occurrence.
    """
    n = len(vertices)
    pairs = np.zeros((0, 2), dtype=np.int64)
    if tolerance > 0:
        pairs = cKDTree(vertices).query_pairs(tolerance, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    count, component = connected_components(graph, directed=False)
    first = np.full(count, n, dtype=np.int64)
    np.minimum.at(first, component, np.arange(n))
    rank = np.empty(count, dtype=np.int64)
    rank[np.argsort(first)] = np.arange(count)
    return rank[component]


def _clean_mesh(vertices: np.ndarray, faces: np.ndarray, config: GarmentConfig, path: Path):
    """Merge seams, drop degenerate / duplicate faces and unreferenced vertices.

    Returns:
        ``(vertices (V', 3), faces (F', 3), old_to_new (V,))`` with -1 for dropped vertices.
    """
    diagonal = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))
    old_to_merged = _merge_close_vertices(vertices, config.merge_tolerance * diagonal)
    merged = np.zeros((old_to_merged.max() + 1, 3))
    merged[old_to_merged] = vertices  # merged vertices sit within tolerance: any copy will do
    faces = old_to_merged[faces]
    faces = faces[~_degenerate_mask(merged, faces)]
    if len(faces) == 0:
        raise GarmentError(f"{path}: every face is degenerate (zero area or a repeated vertex)")
    faces = faces[_first_unique_faces(faces, len(merged))]  # first copy of each, original order
    used = np.unique(faces)
    merged_to_new = np.full(len(merged), -1, dtype=np.int64)
    merged_to_new[used] = np.arange(len(used))
    return merged[used], merged_to_new[faces], merged_to_new[old_to_merged]


def _check_one_piece(vertices: np.ndarray, faces: np.ndarray, path: Path) -> None:
    """A ``GarmentError`` unless the faces form one connected surface: a file holding several
    meshes (a scene, separate parts) would otherwise be simulated as one garment."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]]])
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(len(vertices), len(vertices)))
    count, label = connected_components(graph, directed=False)
    if count > 1:
        sizes = np.sort(np.bincount(label[faces[:, 0]], minlength=count))[::-1]
        shown = ", ".join(map(str, sizes[:5])) + (" ..." if count > 5 else "")
        raise GarmentError(f"{path}: {count} separate parts ({shown} faces); fcbv simulates one connected garment "
                           "per file: export the garment alone, or join its parts along their seams")


class GarmentScaleError(GarmentError):
    """A loaded garment's size across is implausible for a top: its file's units need ``scale``."""


class GarmentScaleWarning(UserWarning):
    """The loader chose a file's units itself (from its header or its size); ``scale`` overrides."""


#: Units a file header may state, as (metres per unit, name, spellings).
_UNITS: tuple[tuple[float, str, tuple[str, ...]], ...] = (
    (1.0, "metres", ("m", "meter", "meters", "metre", "metres")),
    (0.1, "decimetres", ("dm", "decimeter", "decimeters", "decimetre", "decimetres")),
    (0.01, "centimetres", ("cm", "centimeter", "centimeters", "centimetre", "centimetres")),
    (0.001, "millimetres", ("mm", "millimeter", "millimeters", "millimetre", "millimetres")),
    (0.0254, "inches", ("in", "inch", "inches")),
    (0.3048, "feet", ("ft", "foot", "feet")),
)
_UNIT_FACTORS = {word: factor for factor, _, words in _UNITS for word in words}
_UNIT_NAMES = {factor: name for factor, name, _ in _UNITS}
#: A comment that states units: ``units: cm``, ``Units = millimetres``, ``unit m``, ``units in mm``.
_UNITS_COMMENT = re.compile(
    r"^units?\b(?:\s*[:=]|\s+in\b)?\s*(" + "|".join(sorted(_UNIT_FACTORS, key=len, reverse=True)) + r")\b",
    re.IGNORECASE,
)
_PLY_HEADER_LINES = 1000  # a .ply header longer than this is not read for units
_OVERRIDE = "pass --scale to override"


def _unit_name(factor: float) -> str:
    """``"centimetres"`` for 0.01, ``"units of 0.005 m"`` for a factor without a name."""
    return _UNIT_NAMES.get(factor, f"units of {factor:g} m")


def _header_comments(path: Path) -> list[str]:
    """Comment texts of a file's header: ``#`` lines before the first vertex of an .obj,
    ``comment`` / ``obj_info`` lines of a .ply header; none for other formats."""
    suffix = path.suffix.lower()
    comments: list[str] = []
    if suffix == ".obj":
        with open(path, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                text = line.strip()
                if text.startswith("#"):
                    comments.append(text[1:].strip())
                elif text[:1] in ("v", "f"):
                    break
    elif suffix == ".ply":
        with open(path, "rb") as fh:
            for _ in range(_PLY_HEADER_LINES):
                words = fh.readline().decode("ascii", errors="replace").split(maxsplit=1)
                if not words or words[0] == "end_header":
                    break
                if words[0] in ("comment", "obj_info") and len(words) > 1:
                    comments.append(words[1].strip())
    return comments


def _header_units(path: Path) -> tuple[float, str] | None:
    """``(metres per unit, the comment)`` of the first header comment that states units."""
    for comment in _header_comments(path):
        match = _UNITS_COMMENT.match(comment)
        if match:
            return _UNIT_FACTORS[match.group(1).lower()], comment
    return None


def _detected_unit(extent: float, config: GarmentConfig) -> float:
    """Metres per unit for a largest extent of ``extent`` file units: metres up to
    ``metre_max_extent``, else the first of ``unit_candidates`` that puts the extent in
    ``metre_extent_range``, else the one that lands nearest it (in log scale)."""
    if extent <= config.metre_max_extent:
        return 1.0
    low, high = config.metre_extent_range
    for factor in config.unit_candidates:
        if low <= extent * factor <= high:
            return factor

    def distance(factor: float) -> float:  # how far, in log units, the result misses the range
        size = math.log(extent * factor)
        return max(math.log(low) - size, size - math.log(high), 0.0)

    return min(config.unit_candidates, key=distance)


def _unit_scale(
    vertices: np.ndarray, scale: float | None, config: GarmentConfig, path: Path
) -> tuple[float, str, str | None]:
    """Metres per file unit, where it came from, and the report of a choice made here.

    Returns:
        ``(factor, source, report)``: ``source`` is ``"given"`` (``scale``), ``"from the header"``
        (a comment stating units, see :func:`_header_units`) or ``"detected"`` (from the extent,
        see :func:`_detected_unit`); ``report`` is ``None`` for a given scale.
    """
    if scale is not None:
        if isinstance(scale, bool) or not isinstance(scale, numbers.Real) or not (math.isfinite(scale) and scale > 0):
            raise GarmentError(f"{path}: scale must be a positive number of metres per unit, got {scale!r}")
        return float(scale), "given", None
    stated = _header_units(path)
    if stated is not None:
        factor, comment = stated
        unit = _unit_name(factor)
        return factor, "from the header", f"{path}: read as {unit} (scale {factor:g}), as its header says ({comment!r}); {_OVERRIDE}"
    extent = float((vertices.max(axis=0) - vertices.min(axis=0)).max())
    factor = _detected_unit(extent, config)
    unit = _unit_name(factor)
    return factor, "detected", f"{path}: {extent:.3g} units across; read as {unit} (scale {factor:g}); {_OVERRIDE}"


def _check_size(flat: np.ndarray, factor: float, source: str, config: GarmentConfig, path: Path) -> None:
    """Raise :class:`GarmentScaleError` unless the flat garment's size across (its largest xy
    extent, metres) lies in ``config.plausible_size_range``."""
    size = float(np.ptp(flat[:, :2], axis=0).max())
    low, high = config.plausible_size_range
    if not low <= size <= high:
        raise GarmentScaleError(
            f"{path}: {size:.3g} m across after scale {factor:g} ({source}); a top is {low:g}-{high:g} m across: "
            "pass --scale METRES_PER_UNIT (0.01 for centimetres, 0.001 for millimetres)"
        )


_AXES = {"x": 0, "y": 1, "z": 2}


def _axis_vector(up_axis: str | Sequence[float], path: Path) -> np.ndarray:
    if isinstance(up_axis, str):
        text = up_axis.strip().lower()
        sign = -1.0 if text.startswith("-") else 1.0
        letter = text.lstrip("+-")
        if letter not in _AXES:
            raise GarmentError(f"{path}: up_axis {up_axis!r} is not one of x, y, z, -x, -y, -z")
        vector = np.zeros(3)
        vector[_AXES[letter]] = sign
        return vector
    vector = np.asarray(up_axis, dtype=np.float64).reshape(-1)
    if vector.shape != (3,) or not np.isfinite(vector).all() or np.linalg.norm(vector) == 0:
        raise GarmentError(f"{path}: up_axis must be an axis name or a non-zero 3-vector, got {up_axis!r}")
    return vector / np.linalg.norm(vector)


def _positive_dominant(vector: np.ndarray) -> np.ndarray:
    """Flip a principal axis so that its largest component is positive (a deterministic sign)."""
    return vector if vector[np.argmax(np.abs(vector))] > 0 else -vector


def _garment_frame(vertices: np.ndarray, up_axis, path: Path) -> np.ndarray:
    """Rotation (rows x, y, z) taking file coordinates to the garment frame.

    z: thinnest principal axis (front-back depth); y: ``up_axis`` made orthogonal to z, or the
    longer remaining principal axis; x = y cross z (a proper rotation, so windings survive).
    """
    centred = vertices - vertices.mean(axis=0)
    _, axes = np.linalg.eigh(centred.T @ centred)  # columns, ascending variance
    depth = _positive_dominant(axes[:, 0])
    if up_axis is None:
        up = _positive_dominant(axes[:, 2])
    else:
        wanted = _axis_vector(up_axis, path)
        up = wanted - (wanted @ depth) * depth
        if np.linalg.norm(up) < 0.5:  # within 30 degrees of the depth axis
            raise GarmentError(f"{path}: up_axis {up_axis!r} runs along the garment's thinnest axis")
        up /= np.linalg.norm(up)
    return np.stack([np.cross(up, depth), up, depth])


def _flatten(local: np.ndarray, faces: np.ndarray, config: GarmentConfig):
    """Squash the depth axis: front side to z = layer_gap, back to 0, mid-plane seams half-way.

    Returns:
        ``(flat (V, 3), side (V,), layer_gap)``.
    """
    depth = local[:, 2] - 0.5 * (local[:, 2].min() + local[:, 2].max())
    half_depth = 0.5 * float(np.ptp(local[:, 2]))
    side = np.where(np.abs(depth) <= config.seam_band_ratio * half_depth, 0, np.sign(depth)).astype(np.int64)
    xy = local[:, :2] - 0.5 * (local[:, :2].min(axis=0) + local[:, :2].max(axis=0))
    height = 0.5 * (1.0 + side)
    layer_gap = _consistent_layer_gap(xy, height, faces, config.layer_gap_ratio)
    return np.column_stack([xy, layer_gap * height]), side, layer_gap


def _orient_outward(flat: np.ndarray, faces: np.ndarray, side: np.ndarray) -> np.ndarray:
    """Flip faces so front-side faces face +z and back-side faces -z in the flat state."""
    faces = faces.copy()
    facing_up = _signed_areas(flat[:, :2], faces) > 0
    face_side = side[faces].sum(axis=1)
    flip = ((face_side > 0) & ~facing_up) | ((face_side < 0) & facing_up)
    faces[flip] = faces[flip][:, [0, 2, 1]]
    return faces


def _boundary_loops(faces: np.ndarray, num_vertices: int) -> list[np.ndarray]:
    """Vertex sets of the boundary loops (edges used by one face), at least 3 vertices each."""
    unique, _, counts = _unique_edges(faces, num_vertices)
    boundary = unique[counts == 1]
    if len(boundary) == 0:
        return []
    graph = coo_matrix((np.ones(len(boundary)), (boundary[:, 0], boundary[:, 1])), shape=(num_vertices,) * 2)
    _, component = connected_components(graph, directed=False)
    on_boundary = np.unique(boundary)
    loops = [on_boundary[component[on_boundary] == c] for c in np.unique(component[on_boundary])]
    return [loop for loop in loops if len(loop) >= 3]


def _opens_to_the_neck(xy: np.ndarray, hem: np.ndarray, collar: np.ndarray) -> bool:
    """Whether the hem loop, not the highest loop, passes nearest the top centre of the garment:
    an open front joins the hem and the neck into one opening."""
    top_centre = np.array([0.5 * (xy[:, 0].min() + xy[:, 0].max()), xy[:, 1].max()])
    return bool(np.linalg.norm(xy[hem] - top_centre, axis=1).min() < np.linalg.norm(xy[collar] - top_centre, axis=1).min())


def _derived_labels(flat: np.ndarray, faces: np.ndarray, config: GarmentConfig) -> dict[str, np.ndarray]:
    """Landmarks read off the boundary loops of a loaded garment (see docs/garments.md)."""
    loops = _boundary_loops(faces, len(flat))
    if len(loops) < 2:
        return {}
    xy = flat[:, :2]
    radius = config.landmark_radius_ratio * _mean_edge_3d(flat, faces)
    centroids = np.array([xy[loop].mean(axis=0) for loop in loops])
    order = list(np.argsort(centroids[:, 1]))  # by height, hem first
    hem, collar = loops[order[0]], loops[order[-1]]
    rest = order[1:-1]
    if _opens_to_the_neck(xy, hem, collar):  # the collar is the upper half of the hem loop
        collar = hem[xy[hem, 1] >= 0.5 * (xy[hem, 1].min() + xy[hem, 1].max())]
        rest = order[1:]
    labels = {"collar": collar.astype(np.int64)}
    if rest:
        by_x = sorted(rest, key=lambda k: centroids[k, 0])  # the lateral extremes are the cuffs
        if centroids[by_x[0], 0] < 0:
            labels["left_cuff"] = loops[by_x[0]].astype(np.int64)
        if centroids[by_x[-1], 0] > 0:
            labels["right_cuff"] = loops[by_x[-1]].astype(np.int64)
    hem_xy = xy[hem]
    low_y = hem_xy[:, 1].min()
    for name, x_extreme in (("left", hem_xy[:, 0].min()), ("right", hem_xy[:, 0].max())):
        corner = hem[np.argmin(np.linalg.norm(hem_xy - [x_extreme, low_y], axis=1))]
        labels[f"{name}_hem"] = _within(xy, xy[corner], radius)
        # shoulder tip: the top-most vertex straight above the hem corner (side seam line)
        column = np.flatnonzero(np.abs(xy[:, 0] - xy[corner, 0]) <= radius)
        tip = column[np.argmax(xy[column, 1])]
        labels[f"{name}_shoulder"] = _within(xy, xy[tip], radius)
    return labels


def _user_labels(
    labels: Mapping[str, Sequence[int]], old_to_new: np.ndarray, to_output: np.ndarray, path: Path
) -> dict[str, np.ndarray]:
    """User labels index the file's vertices (as trimesh reads them); map them through the
    clean-up (``old_to_new``, -1 for a dropped vertex) and then to the output mesh (``to_output``:
    cleaned vertex -> garment vertex)."""
    mapped = {}
    for label, idx in labels.items():
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        if len(idx) and (idx.min() < 0 or idx.max() >= len(old_to_new)):
            raise GarmentError(
                f"{path}: label {label!r} indexes outside the file's 0..{len(old_to_new) - 1} vertices"
            )
        new = old_to_new[idx]
        mapped[label] = np.unique(to_output[new[new >= 0]])
    return mapped


def load_garment(
    path: str | Path,
    config: GarmentConfig | None = None,
    *,
    scale: float | None = None,
    up_axis: str | Sequence[float] | None = None,
    labels: Mapping[str, Sequence[int]] | None = None,
    name: str | None = None,
) -> Garment:
    """Load a garment mesh (.obj, .ply, or anything trimesh reads) into the flat two-side state.

    Args:
        path: The mesh file (CLOTH3D tops are .obj, y up, metres).
        config: Tolerances and the layer-gap ratio; defaults to ``GarmentConfig()``.
        scale: Metres per file unit (0.01 for centimetres); ``None`` honours a header comment
            that states units (``# units: cm`` in an .obj, ``comment units mm`` in a .ply), else
            detects metres / cm / mm from the extent, and reports the choice as a
            :class:`GarmentScaleWarning`.
        up_axis: The file's hem-to-collar direction (``"y"``, ``"-z"``, or a 3-vector);
            recommended (``"y"`` for CLOTH3D), since without it the longer principal axis is
            used, which for a T-pose top runs along the sleeves.
        labels: Landmark name -> indices of the file's vertices (as ``trimesh.load(path,
            process=False)`` numbers them); they win over derived landmarks.
        name: Defaults to the file name without extension.

    Returns:
        A :class:`Garment` with ``split="external"``, ``style="mesh"``; labels derived from the
        boundary loops where possible (missing ones are omitted).

    Raises:
        GarmentError: missing file, unreadable or empty mesh, non-triangular faces, NaN / inf
            vertices, only degenerate faces, more than ``config.max_faces`` triangles, bad
            ``scale`` / ``up_axis`` / ``labels``.
        GarmentScaleError: the flat garment's size across (metres) lies outside
            ``config.plausible_size_range``; the message gives the size and the scale used.
    """
    config = config or GarmentConfig()
    path = Path(path)
    raw_vertices, raw_faces = _read_mesh(path)
    if len(raw_faces) > config.max_faces:
        raise GarmentError(
            f"{path}: {len(raw_faces):,} triangles, more than the loader takes (max_faces = {config.max_faces:,}; a "
            f"procedural top at the simulator's resolution has 2,000-6,500). Decimate it first (trimesh's "
            f"simplify_quadric_decimation, Blender's Decimate modifier) or raise --sim.garments.max_faces"
        )
    vertices, faces, old_to_new = _clean_mesh(raw_vertices, raw_faces, config, path)
    _check_one_piece(vertices, faces, path)
    factor, source, report = _unit_scale(vertices, scale, config, path)
    vertices = vertices * factor
    frame = _garment_frame(vertices, up_axis, path)
    local = (vertices - vertices.mean(axis=0)) @ frame.T
    flat, side, layer_gap = _flatten(local, faces, config)
    _check_size(flat, factor, source, config, path)
    if report is not None:
        warnings.warn(report, GarmentScaleWarning, stacklevel=2)
    faces = _orient_outward(flat, faces, side)
    params = {"scale": factor, "file_vertices": float(len(flat)), "remeshed": 0.0}
    to_output = np.arange(len(flat))
    if _needs_remesh(flat, faces, config):
        remeshed = _remesh(flat[:, :2], faces, side, config, path)
        to_output = _nearest_on_layer(remeshed.vertices[:, :2], remeshed.side, flat[:, :2], side)
        flat, faces, side, layer_gap = remeshed.vertices, remeshed.faces, remeshed.side, remeshed.layer_gap
        params["remeshed"] = 1.0
    found = _derived_labels(flat, faces, config)
    if labels:
        found.update(_user_labels(labels, old_to_new, to_output, path))
    return Garment(
        name=name or path.stem,
        vertices=flat.astype(np.float32),
        faces=faces.astype(np.int32),
        canonical=_canonical(flat[:, :2], side),
        labels=found,
        garment_id=None,
        split="external",
        style="mesh",
        params={**params, "layer_gap": layer_gap},
    )
