"""Openings of a loaded garment that lie inside its flat outline rather than on it: the front of a
cardigan, a vest or an unbuttoned shirt, open from hem to neck. The re-triangulation
(:mod:`~fcbv.sim.garments.remesh`) fills the outline with one triangulation for both layers, which
would sew such a front shut; here the openings are found in the file's flattened mesh
(:func:`inner_openings`), made constraint segments of the triangulation (:func:`inner_pslg`), and
the layers are cut open along them (:func:`open_layers`), so the seams stay where the file has
them.

Only a side whose faces form several pieces in the file (:func:`split_sides`: the panels of an
open front) is cut. On a side of one piece an inner opening merely trims the layer (a front
neckline deeper than the back one, a hem higher on one side in a worn pose), and the layer still
fills the outline there, as it always has.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import shapely
import shapely.geometry
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from fcbv.sim.garments.mesh import _unique_edges
from fcbv.sim.garments.params import GarmentConfig
from fcbv.sim.garments.procedural import _consistent_layer_gap, _resample_polyline, _signed_areas, _two_layers, _TwoLayers

_ON_LINE_REL = 1e-6  # a point this close (* size) to a line or an outline lies on it
_PANEL_SHARE = 0.1  # our choice: a piece of a side's faces holding this share of its area is a panel
_KEEP_COVERED = 0.5  # a piece of a cut layer is kept when the file's faces of its side cover this share of it
_CLEARANCE_RATIO = 0.5  # an opening's inner vertex closer than this * edge_length to the outline is dropped

#: An inner opening: its flat course ``(k, 2)`` (a closed one repeats its first point) and the
#: sides (+1 front, -1 back) whose layers it cuts.
Opening = tuple[np.ndarray, set[int]]


def _face_pairs(faces: np.ndarray, num_vertices: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unique edges of a mesh and its interior ones with their two faces.

    Returns:
        ``(edges (E, 2), edge (I,), pair (I, 2))``: :func:`_unique_edges`'s edges, and for each
        edge used by two faces its index and the two faces.
    """
    edges, inverse, _ = _unique_edges(faces, num_vertices)
    order = np.argsort(inverse, kind="stable")
    ids = inverse[order]
    twin = np.flatnonzero(ids[1:] == ids[:-1])
    return edges, ids[twin], np.stack([order[twin], order[twin + 1]], axis=1) % len(faces)


def _pieces(num_faces: int, pair: np.ndarray) -> np.ndarray:
    """The piece (connected component) of each face, ``(F,)``, faces joined by ``pair`` ``(I, 2)``."""
    graph = coo_matrix((np.ones(len(pair)), (pair[:, 0], pair[:, 1])), shape=(num_faces,) * 2)
    return connected_components(graph, directed=False)[1]


def _side_pieces(xy: np.ndarray, faces: np.ndarray, side: np.ndarray, sign: int):
    """The faces of one side (+1 front, -1 back: those mostly on it) and the pieces they form,
    faces joined where they share an edge.

    Returns:
        ``(faces (F', 3), piece (F',), share (pieces,))``, ``share`` each piece's part of the
        side's projected area.
    """
    mine = faces[side[faces].sum(axis=1) * sign > 0]
    if len(mine) == 0:
        return mine, np.zeros(0, dtype=np.int64), np.zeros(0)
    piece = _pieces(len(mine), _face_pairs(mine, len(xy))[2])
    area = np.abs(_signed_areas(xy, mine))
    return mine, piece, np.bincount(piece, area) / max(area.sum(), np.finfo(float).tiny)


def split_sides(xy: np.ndarray, faces: np.ndarray, side: np.ndarray) -> set[int]:
    """The sides (+1 front, -1 back) whose faces form at least two pieces that each hold
    ``_PANEL_SHARE`` of the side's projected area: the panels of an open front, which meet the
    other side at the seams but not each other."""
    return {sign for sign in (1, -1) if np.sum(_side_pieces(xy, faces, side, sign)[2] >= _PANEL_SHARE) >= 2}


def _edge_paths(edges: np.ndarray) -> list[np.ndarray]:
    """The maximal paths of a set of edges ``(E, 2)``, as vertex index sequences, split at vertices
    where other than two of the edges meet; a closed path repeats its first vertex at the end."""
    incident: dict[int, list[int]] = defaultdict(list)
    for k, (a, b) in enumerate(edges.tolist()):
        incident[a].append(k)
        incident[b].append(k)
    used = np.zeros(len(edges), dtype=bool)

    def walk(vertex: int, k: int) -> np.ndarray:
        path = [vertex]
        while True:
            used[k] = True
            a, b = edges[k]
            vertex = int(b if a == vertex else a)
            path.append(vertex)
            ahead = [j for j in incident[vertex] if not used[j]]
            if len(incident[vertex]) != 2 or not ahead:
                return np.array(path)
            k = ahead[0]

    paths = [walk(v, k) for v in sorted(incident) if len(incident[v]) != 2 for k in incident[v] if not used[k]]
    paths += [walk(int(edges[k, 0]), k) for k in range(len(edges)) if not used[k]]  # what is left: cycles
    return paths


def inner_openings(
    xy: np.ndarray, faces: np.ndarray, side: np.ndarray, region, sides: set[int], config: GarmentConfig
) -> list[Opening]:
    """The file's openings of ``sides`` that lie inside the flat outline ``region``.

    They are the paths of boundary edges (edges of one face) farther than ``_CLEARANCE_RATIO``
    edges from the outline, each bounding faces of one side. A path that stays within
    ``min_opening_ratio`` edges of the outline is left to the outline's own opening there; paths
    within that distance of each other (the edges of two front panels that touch) are one
    opening.
    """
    if not sides:
        return []
    unique, inverse, counts = _unique_edges(faces, len(xy))
    rim = np.flatnonzero(counts == 1)
    face_of = np.empty(len(unique), dtype=np.int64)
    face_of[inverse] = np.arange(len(inverse)) % len(faces)
    rim_side = np.sign(side[faces[face_of[rim]]].sum(axis=1))
    outline = region.boundary
    middle = 0.5 * (xy[unique[rim, 0]] + xy[unique[rim, 1]])
    inside = shapely.distance(outline, shapely.points(middle)) > _CLEARANCE_RATIO * config.edge_length
    near = config.min_opening_ratio * config.edge_length
    found: list[tuple[shapely.geometry.LineString, set[int]]] = []
    for sign in sorted(sides, reverse=True):
        for path in _edge_paths(unique[rim[inside & (rim_side == sign)]]):
            if shapely.distance(outline, shapely.points(xy[path])).max() < near:
                continue
            line = shapely.geometry.LineString(xy[path])
            same = next((k for k, (other, _) in enumerate(found) if line.hausdorff_distance(other) < near), None)
            if same is None:
                found.append((line, {sign}))
            else:
                found[same][1].add(sign)
    return [(np.asarray(line.coords), layers) for line, layers in found]


def outline_ends(openings: list[Opening], region, config: GarmentConfig) -> np.ndarray:
    """The ends of inner openings that meet the outline (within ``min_opening_ratio`` edges of
    it), ``(M, 2)``: the resampled outline gets a vertex at each."""
    ends = np.array([course[k] for course, _ in openings if not _closed(course) for k in (0, -1)]).reshape(-1, 2)
    near = shapely.distance(region.boundary, shapely.points(ends)) <= config.min_opening_ratio * config.edge_length
    return ends[near]


def _closed(course: np.ndarray) -> bool:
    return len(course) > 2 and bool(np.array_equal(course[0], course[-1]))


def _opening_nodes(course: np.ndarray, boundary: np.ndarray, tree: cKDTree, outline, config: GarmentConfig):
    """An opening resampled at ``edge_length`` as PSLG nodes ``(outline vertex or None, position)``:
    an end within ``min_opening_ratio`` edges of the outline becomes the nearest outline vertex
    (:func:`outline_ends` put one there), and inner nodes closer than ``_CLEARANCE_RATIO`` edges
    to the outline are dropped (they would make slivers). A closed opening repeats its first node."""
    edge = config.edge_length
    line = shapely.geometry.LineString(course).simplify(config.outline_simplify_ratio * edge)
    coords = np.asarray(line.coords)
    closed = _closed(course)
    points = _resample_polyline(coords, edge, 3 if closed else 1)
    points = np.vstack([points, points[:1] if closed else coords[-1:]])
    distance = shapely.distance(outline, shapely.points(points))
    nodes: list[tuple[int | None, np.ndarray]] = []
    for k, point in enumerate(points):
        end = not closed and k in (0, len(points) - 1)
        if end and distance[k] <= config.min_opening_ratio * edge:
            vertex = int(tree.query(point)[1])
            nodes.append((vertex, boundary[vertex]))
        elif end or distance[k] >= _CLEARANCE_RATIO * edge:
            nodes.append((None, point))
    return nodes


def _crosses(a: shapely.geometry.LineString, b: shapely.geometry.LineString) -> bool:
    """Whether two polylines meet anywhere but at end points they share."""
    ends = shapely.geometry.MultiPoint([a.coords[0], a.coords[-1]]).intersection(
        shapely.geometry.MultiPoint([b.coords[0], b.coords[-1]])
    )
    return not a.intersection(b).difference(ends.buffer(1e-12)).is_empty


def inner_pslg(openings: list[Opening], boundary: np.ndarray, polygon, config: GarmentConfig):
    """The openings as PSLG points and segments, added to the resampled outline ``boundary``
    (``(Nb, 2)``, the PSLG's vertices ``0 .. Nb-1``; ``polygon`` the region it bounds).

    An opening that would leave the region, cross another one, or shrinks to a point once
    resampled is left out: the layer stays closed there.

    Returns:
        ``(points (P, 2), segments (S, 2) into boundary then points, cuts)``, ``cuts`` the
        openings kept, as resampled.
    """
    tree = cKDTree(boundary)
    outline = polygon.boundary
    inside = polygon.buffer(_ON_LINE_REL * float(np.ptp(boundary, axis=0).max()))
    points: list[np.ndarray] = []
    segments: list[list[int]] = []
    cuts: list[Opening] = []
    for course, sides in openings:
        nodes = _opening_nodes(course, boundary, tree, outline, config)
        resampled = np.array([xy for _, xy in nodes])
        if len(nodes) < 2 or np.ptp(resampled, axis=0).max() == 0.0:
            continue
        path = shapely.geometry.LineString(resampled)
        if not inside.covers(path) or any(_crosses(path, shapely.geometry.LineString(other)) for other, _ in cuts):
            continue
        index = []
        for vertex, xy in nodes:
            if vertex is None:
                vertex = len(boundary) + len(points)
                points.append(xy)
            index.append(vertex)
        if _closed(course):
            index[-1] = index[0]
            points.pop()
        segments += [[a, b] for a, b in zip(index[:-1], index[1:]) if a != b]
        cuts.append((resampled, sides))
    return np.array(points).reshape(-1, 2), np.array(segments, dtype=np.int64).reshape(-1, 2), cuts


def _edges_on(points: np.ndarray, edges: np.ndarray, course: np.ndarray) -> np.ndarray:
    """Which edges ``(E, 2)`` of a 2D mesh run along the polyline ``course``, ``(E,)`` bool."""
    line = shapely.geometry.LineString(course)
    tolerance = _ON_LINE_REL * float(np.ptp(points, axis=0).max())
    a, b = points[edges[:, 0]], points[edges[:, 1]]
    return np.all([shapely.distance(line, shapely.points(p)) <= tolerance for p in (a, b, 0.5 * (a + b))], axis=0)


def _file_piece_at(centres: np.ndarray, xy: np.ndarray, faces: np.ndarray, piece: np.ndarray) -> np.ndarray:
    """The piece of the file's face (``faces``, ``piece``) that each point ``(N, 2)`` lies in,
    the lowest where pieces overlap, -1 where none does; ``(N,)``."""
    tree = shapely.STRtree(shapely.polygons(xy[faces]))
    point, face = tree.query(shapely.points(centres), predicate="within")
    found = np.full(len(centres), np.iinfo(np.int64).max)
    np.minimum.at(found, point, piece[face])
    return np.where(found == np.iinfo(np.int64).max, -1, found)


def _layer_cut(
    points: np.ndarray, tris: np.ndarray, edges: np.ndarray, edge: np.ndarray, pair: np.ndarray, courses: list[np.ndarray],
    file_piece: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """How one layer is cut and which of its triangles it keeps: ``(cut (E,), kept (F,))``.

    Cut along every opening, the layer falls into pieces. A piece is kept where the file's faces
    of its side cover ``_KEEP_COVERED`` of it (the gap between the panels of an open front goes;
    the best covered piece stays in any case) and belongs to the file's piece (panel) covering
    most of it (``file_piece``: per triangle, -1 where none). An opening is cut only between
    kept pieces of different panels: where two panels overlap in the flat state, which one
    layer cannot hold twice, the strip joins the panel it is counted to.
    """
    along = np.zeros(len(edges), dtype=bool)
    for course in courses:
        along |= _edges_on(points, edges, course)
    piece = _pieces(len(tris), pair[~along[edge]])
    area = np.abs(_signed_areas(points, tris))
    count = piece.max() + 1
    per_panel = np.bincount(piece * (file_piece.max() + 2) + file_piece + 1, area, count * (file_piece.max() + 2))
    per_panel = per_panel.reshape(count, -1)  # column 0: no panel
    covered = per_panel[:, 1:].sum(axis=1)
    keep = covered / per_panel.sum(axis=1) >= _KEEP_COVERED
    keep[np.argmax(covered)] = True
    panel = np.where(keep, per_panel[:, 1:].argmax(axis=1), -1)[piece]
    cut = np.zeros(len(edges), dtype=bool)
    cut[edge[panel[pair[:, 0]] != panel[pair[:, 1]]]] = True
    return cut & along, panel >= 0


def _vertex_copies(tris: np.ndarray, sewn: np.ndarray, edges: np.ndarray, edge: np.ndarray, pair: np.ndarray, cut, kept):
    """The garment vertices of two layers built from one 2D triangulation, each layer cut along
    ``cut[layer]`` (``(E,)`` bool) and keeping ``kept[layer]`` (``(F,)`` bool); layer 0 is the
    back, 1 the front.

    Corners of one 2D vertex share a garment vertex where their triangles meet across an edge
    that the layer does not cut; a sewn vertex is one vertex for both layers. Vertices are
    numbered as :func:`~fcbv.sim.garments.procedural._two_layers` numbers them: the back's (and
    the seams') in 2D order, then the front's.

    Returns:
        ``(corner (2, 3, F), vertex2d (V,), side (V,))``: the garment vertex of each layer's
        triangle corners (-1 where the layer drops the triangle), and each garment vertex's 2D
        vertex and side (0 for a vertex both layers use, else -1 back, +1 front).
    """
    num = len(tris)
    node = np.arange(2 * 3 * num).reshape(2, 3, num)  # (layer, corner, face)
    vertex_of = np.stack([tris.T, tris.T])
    layer_of = np.broadcast_to(np.array([0, 1])[:, None, None], node.shape)
    used = np.stack([np.broadcast_to(kept[layer], (3, num)) for layer in (0, 1)])
    links = []
    for layer in (0, 1):
        joined = ~cut[layer][edge] & kept[layer][pair[:, 0]] & kept[layer][pair[:, 1]]
        f0, f1 = pair[joined, 0], pair[joined, 1]
        for end in (0, 1):
            vertex = edges[edge[joined], end]
            c0 = (tris[f0] == vertex[:, None]).argmax(axis=1)
            c1 = (tris[f1] == vertex[:, None]).argmax(axis=1)
            links.append(np.stack([node[layer, c0, f0], node[layer, c1, f1]], axis=1))
    seam = node[used & sewn[vertex_of]]  # every corner of a sewn vertex, in both layers: one vertex
    seam = seam[np.argsort(vertex_of.reshape(-1)[seam], kind="stable")]
    same = vertex_of.reshape(-1)[seam[1:]] == vertex_of.reshape(-1)[seam[:-1]]
    links.append(np.stack([seam[:-1][same], seam[1:][same]], axis=1))
    links = np.concatenate(links)
    graph = coo_matrix((np.ones(len(links)), (links[:, 0], links[:, 1])), shape=(node.size,) * 2)
    count, group = connected_components(graph, directed=False)
    group = group.reshape(node.shape)
    g = group[used]
    vertex2d = np.zeros(count, dtype=np.int64)
    vertex2d[g] = vertex_of[used]
    layers = np.zeros((count, 2), dtype=bool)
    layers[g, layer_of[used]] = True
    first_node = np.full(count, node.size)
    np.minimum.at(first_node, g, node[used])
    live = np.unique(g)
    order = live[np.lexsort((first_node[live], vertex2d[live], ~layers[live, 0]))]
    number = np.full(count, -1)
    number[order] = np.arange(len(order))
    side = np.where(layers[order].all(axis=1), 0, np.where(layers[order, 0], -1, 1))
    return np.where(used, number[group], -1), vertex2d[order], side


def open_layers(points: np.ndarray, tris: np.ndarray, sewn: np.ndarray, cuts: list[Opening], file_xy: np.ndarray,
                file_faces: np.ndarray, file_side: np.ndarray, gap_ratio: float) -> _TwoLayers:
    """Two layers from one 2D triangulation, as :func:`~fcbv.sim.garments.procedural._two_layers`
    builds them, but each cut open along its openings (``cuts``, see :func:`inner_pslg`) between
    the file's panels of its side, holding only what the file's faces of that side cover
    (:func:`_layer_cut`; ``file_*`` the flattened file mesh).

    The two front panels of a cardigan come out as two pieces of the front, sewn to the back at
    the shoulders and sides only; the gap between them is no part of the front. Should the cut
    layers not make one connected garment, the layers are built closed, as without openings.
    """
    edges, edge, pair = _face_pairs(tris, len(points))
    centres = points[tris].mean(axis=1)
    cut, kept = [], []
    for sign in (-1, 1):
        courses = [course for course, sides in cuts if sign in sides]
        file_faces_of_side, file_piece, _ = _side_pieces(file_xy, file_faces, file_side, sign)
        at = _file_piece_at(centres, file_xy, file_faces_of_side, file_piece)
        layer_cut, layer_kept = _layer_cut(points, tris, edges, edge, pair, courses, at)
        cut.append(layer_cut)
        kept.append(layer_kept)
    corner, vertex2d, side = _vertex_copies(tris, sewn, edges, edge, pair, cut, kept)
    back = corner[0][:, kept[0]].T[:, [0, 2, 1]]  # clockwise seen from +z: normals point down (-z)
    front = corner[1][:, kept[1]].T  # counter-clockwise: normals point up (+z)
    faces = np.vstack([back, front])
    if _parts(faces, len(vertex2d)) != 1:
        return _two_layers(points, tris, sewn, gap_ratio)
    xy = points[vertex2d]
    height = 0.5 * (1.0 + side)
    layer_gap = _consistent_layer_gap(xy, height, faces, gap_ratio)
    front_of = np.full(len(points), -1, dtype=np.int64)
    front_of[vertex2d[side >= 0]] = np.flatnonzero(side >= 0)
    return _TwoLayers(np.column_stack([xy, layer_gap * height]), faces, side, front_of, layer_gap)


def _parts(faces: np.ndarray, num_vertices: int) -> int:
    """How many connected parts a mesh's faces make."""
    edges = _unique_edges(faces, num_vertices)[0]
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(num_vertices,) * 2)
    return connected_components(graph, directed=False)[0]
