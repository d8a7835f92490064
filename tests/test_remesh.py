"""The loader re-triangulates irregular garment meshes: small real-style meshes built here."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import trimesh

from cloth_fixtures import open_front_top, single_sheet, two_layer_square
from conftest import COARSE_EDGE, COARSE_GARMENTS, coarse_sim_config
from fcbv.sim.garments import LANDMARKS, Garment, GarmentError, GarmentRegistry, load_garment, validate_garment
from mesh_checks import boundary_loop_count, edge_face_counts, edge_lengths


@pytest.fixture(scope="module")
def tshirt(coarse_registry: GarmentRegistry) -> Garment:
    return next(g for g in coarse_registry if g.style == "tshirt")


def irregular(garment: Garment, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``garment`` as an artist's mesh might hold it: half its faces split at their centroid
    (slivers and 3-20 cm edges of every length), both layers pulled 12 cm apart as a worn top's
    depth, in centimetres, y up, depth along x.

    Returns:
        ``(vertices (V', 3), faces (F', 3))``.
    """
    rng = np.random.default_rng(seed)
    v, f = garment.vertices.astype(np.float64), garment.faces.astype(np.int64)
    split = rng.random(len(f)) < 0.5
    middle = len(v) + np.arange(split.sum())
    a, b, c = f[split].T
    f = np.concatenate([f[~split], np.stack([a, b, middle], 1), np.stack([b, c, middle], 1), np.stack([c, a, middle], 1)])
    v = np.concatenate([v, v[garment.faces[split]].mean(axis=1)])
    depth = (v[:, 2] - 0.5 * garment.layer_gap) / (0.5 * garment.layer_gap) * 0.06  # metres, +-6 cm
    return np.column_stack([depth, v[:, 1], -v[:, 0]]) * 100.0, f


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> Path:
    trimesh.Trimesh(vertices, faces, process=False).export(path)
    return path


def layer_pieces(g: Garment, side: int) -> int:
    """How many pieces one layer's faces (those with a vertex on ``side``) form, faces joined
    where they share an edge: the panels of an open front are two."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    faces = g.faces[(g.side[g.faces] == side).any(axis=1)].astype(np.int64)
    sides = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, edge = np.unique(sides, axis=0, return_inverse=True)
    nodes = len(faces) + edge.max() + 1  # faces, then edges: a face is linked to its three edges
    links = (np.tile(np.arange(len(faces)), 3), len(faces) + edge.ravel())
    graph = coo_matrix((np.ones(len(sides)), links), shape=(nodes, nodes))
    return connected_components(graph, directed=False)[0]


def layers_never_touch(g: Garment) -> bool:
    """No face joins a front vertex to a back vertex: the layers meet only at shared seam vertices."""
    side = g.side[g.faces]
    return not np.any((side == 1).any(axis=1) & (side == -1).any(axis=1))


def test_an_irregular_mesh_is_retriangulated_at_the_edge_length(tshirt: Garment, tmp_path: Path) -> None:
    path = write_obj(tmp_path / "artist.obj", *irregular(tshirt))
    loaded = load_garment(path, COARSE_GARMENTS, up_axis="y", scale=0.01)
    validate_garment(loaded)
    assert loaded.params["remeshed"] == 1.0 and loaded.params["file_vertices"] > tshirt.num_vertices
    lengths = edge_lengths(loaded) / COARSE_EDGE
    assert np.mean((lengths >= 0.5) & (lengths <= 1.6)) > 0.98 and 0.9 < lengths.mean() < 1.1
    _, counts = edge_face_counts(loaded.faces)
    assert counts.max() == 2 and boundary_loop_count(loaded.faces) == 4  # a shell open at neck, hem, cuffs
    assert layers_never_touch(loaded) and np.sum(loaded.side == 1) == np.sum(loaded.side == -1) > 0
    assert loaded.size == pytest.approx(tshirt.size, abs=COARSE_EDGE)
    assert loaded.layer_gap == pytest.approx(COARSE_GARMENTS.layer_gap_ratio * COARSE_EDGE, rel=0.05)
    assert set(LANDMARKS) <= set(loaded.labels)
    collar_v = loaded.canonical[loaded.labels["collar"], 1]
    assert collar_v.min() > 0.6  # the neck opening is found at the top
    np.testing.assert_allclose(loaded.canonical[:, :2].min(axis=0), 0.0, atol=1e-6)
    np.testing.assert_allclose(loaded.canonical[:, :2].max(axis=0), 1.0, atol=1e-6)


def test_remesh_modes(tshirt: Garment, tmp_path: Path) -> None:
    """'auto' keeps a mesh already at the edge length and re-triangulates an irregular one;
    'never' keeps the file's triangles, 'always' re-triangulates even a regular mesh."""
    regular = write_obj(tmp_path / "regular.obj", tshirt.vertices.astype(np.float64), tshirt.faces)
    artist = write_obj(tmp_path / "artist.obj", *irregular(tshirt))
    kept = load_garment(regular, COARSE_GARMENTS, up_axis="y", scale=1.0)
    assert kept.params["remeshed"] == 0.0
    np.testing.assert_array_equal(kept.faces, tshirt.faces)
    never = load_garment(artist, dataclasses.replace(COARSE_GARMENTS, remesh="never"), up_axis="y", scale=0.01)
    assert never.params["remeshed"] == 0.0 and never.num_vertices == never.params["file_vertices"]
    always = load_garment(regular, dataclasses.replace(COARSE_GARMENTS, remesh="always"), up_axis="y", scale=1.0)
    assert always.params["remeshed"] == 1.0 and always.num_faces != tshirt.num_faces
    with pytest.raises(ValueError, match="GarmentConfig.remesh must be one of auto, always, never, got 'sometimes'"):
        dataclasses.replace(COARSE_GARMENTS, remesh="sometimes")


def test_user_labels_follow_the_remesh(tshirt: Garment, tmp_path: Path) -> None:
    vertices, faces = irregular(tshirt)
    path = write_obj(tmp_path / "artist.obj", vertices, faces)
    front = int(np.flatnonzero(tshirt.side == 1)[0])
    back = int(np.flatnonzero(tshirt.side == -1)[0])
    loaded = load_garment(path, COARSE_GARMENTS, up_axis="y", scale=0.01, labels={"pocket": [front], "tag": [back]})
    for label, vertex, side in (("pocket", front, 1), ("tag", back, -1)):
        (mapped,) = loaded.labels[label]
        assert loaded.side[mapped] in (side, 0)  # on the same layer (or its seam)
        # both flat states are centred on their bounding box, which the re-triangulation keeps
        assert np.linalg.norm(loaded.vertices[mapped, :2] - tshirt.vertices[vertex, :2]) < COARSE_EDGE


def test_a_triangulated_quad_tube_loads_with_its_two_openings(tmp_path: Path) -> None:
    """A quad mesh split into triangles (as Blender's triangulate leaves it), sewn along two sides."""
    square = two_layer_square(cells=20)  # 2 cm quads, 5 cm target: re-triangulated
    path = write_obj(tmp_path / "tube.obj", square.vertices.astype(np.float64), square.faces)
    loaded = load_garment(path, COARSE_GARMENTS, scale=1.0)
    validate_garment(loaded)
    assert loaded.params["remeshed"] == 1.0 and boundary_loop_count(loaded.faces) == 2 and layers_never_touch(loaded)
    seams = loaded.vertices[loaded.side == 0]
    assert np.allclose(np.abs(seams[:, 0]), 0.2, atol=1e-6)  # the seams stay where the tube was sewn


def test_a_single_sheet_is_refused(tmp_path: Path) -> None:
    sheet = single_sheet(cells=20)  # 2 cm edges: re-triangulated at 5 cm
    path = write_obj(tmp_path / "sheet.obj", sheet.vertices.astype(np.float64), sheet.faces)
    with pytest.raises(GarmentError, match="sheet.obj: it has no front side when flattened .* a single sheet"):
        load_garment(path, COARSE_GARMENTS, scale=1.0)


def test_a_side_that_folds_over_itself_is_refused(tmp_path: Path) -> None:
    square = two_layer_square(cells=20)
    v = square.vertices.astype(np.float64)
    front = square.canonical[:, 2] == 1
    v[front, 1] += 0.06 * np.sin(2 * np.pi * v[front, 1] / 0.1)  # an accordion pleat: folds 4 times
    path = write_obj(tmp_path / "pleated.obj", v, square.faces)
    with pytest.raises(GarmentError, match=r"pleated.obj: flattened along its thinnest axis, its front side covers its own outline 2\.\d+ times over"):
        load_garment(path, COARSE_GARMENTS, scale=1.0)
    load_garment(path, dataclasses.replace(COARSE_GARMENTS, max_side_overlap=3.0), scale=1.0)  # a setting


def test_a_retriangulated_mesh_crumples_and_flings(tshirt: Garment, tmp_path: Path) -> None:
    from fcbv.sim.env import GarmentEnv
    from fcbv.sim.scripted import ScriptedPolicyConfig, fling_pixels
    from fcbv.vocabulary import Action

    config = coarse_sim_config()
    path = write_obj(tmp_path / "artist.obj", *irregular(tshirt))
    garment = load_garment(path, config.garments, up_axis="y", scale=0.01)
    env = GarmentEnv(config)
    obs = env.reset(garment, seed=3)
    crumpled = float(env.coverage[0])
    assert crumpled < 0.8
    c = ScriptedPolicyConfig()
    _, _, after, info = env.step(Action("fling", *fling_pixels(obs.mask, c.inset_px, c.min_grasp_separation_px)))
    assert min(info["grasped"]) > 0 and after > crumpled + 0.05  # 0.68 -> 0.77 at seed 3


# ------------------------------------------------------------------------- open fronts
#: The open-front top's gap between its front panels (m): two 5 cm edges.
FRONT_GAP = 0.1


@pytest.fixture(scope="module")
def open_front(tmp_path_factory) -> tuple[Garment, Garment]:
    """The sleeveless open-front top (front panels 10 cm apart, sewn at shoulders and sides only)
    as an artist's irregular mesh, and the garment the loader makes of it."""
    source = open_front_top(front_gap=FRONT_GAP)
    path = write_obj(tmp_path_factory.mktemp("open_front") / "cardigan.obj", *irregular(source))
    return source, load_garment(path, COARSE_GARMENTS, up_axis="y", scale=0.01)


def test_an_open_front_stays_open_through_the_retriangulation(open_front: tuple[Garment, Garment]) -> None:
    """The re-triangulation fills the outline once for both layers; the front is then cut along
    the file's front edges and the gap between the panels left out, so the front stays open
    from hem to neck and the layers are sewn at shoulders and sides only, as in the file."""
    source, loaded = open_front
    validate_garment(loaded)
    assert loaded.params["remeshed"] == 1.0
    _, counts = edge_face_counts(loaded.faces)
    assert counts.max() == 2 and layers_never_touch(loaded)
    # hem, front and neck are one opening, plus two armholes; a front sewn shut would make 4
    assert boundary_loop_count(source.faces) == boundary_loop_count(loaded.faces) == 3
    assert layer_pieces(loaded, 1) == 2 and layer_pieces(loaded, -1) == 1  # two front panels, one back
    front, back = loaded.vertices[loaded.side == 1], loaded.vertices[loaded.side == -1]
    assert np.abs(front[:, 0]).min() == pytest.approx(0.5 * FRONT_GAP, abs=1e-3)  # no front across the gap
    assert np.abs(back[:, 0]).min() < 0.01  # the back runs behind it
    seams = loaded.vertices[loaded.side == 0]
    at_shoulders = seams[:, 1] > seams[:, 1].max() - 1e-3
    assert np.all(np.isclose(np.abs(seams[~at_shoulders, 0]), 0.25, atol=1e-5))  # elsewhere only the side seams
    assert np.abs(seams[at_shoulders, 0]).min() >= 0.1 - 1e-5  # the shoulders, outside the 20 cm neck
    assert set(LANDMARKS) <= set(loaded.labels)
    assert loaded.canonical[loaded.labels["collar"], 1].min() >= 0.5  # the neck end of the front opening
    for name, sign in (("left_cuff", -1), ("right_cuff", 1)):  # the armholes
        assert np.all(loaded.vertices[loaded.labels[name], 0] * sign > 0.2)


def test_front_panels_that_touch_stay_two(tmp_path: Path) -> None:
    """Front edges that meet in the flat state, on separate vertices, are cut apart: one
    opening, two copies of each vertex along it. A clean-up that merges coincident vertices
    (merge_tolerance, which closes a UV seam) would sew them shut before the loader sees it."""
    path = write_obj(tmp_path / "touching.obj", *irregular(open_front_top(front_gap=0.0)))
    loaded = load_garment(path, dataclasses.replace(COARSE_GARMENTS, merge_tolerance=0.0), up_axis="y", scale=0.01)
    validate_garment(loaded)
    assert boundary_loop_count(loaded.faces) == 3 and layer_pieces(loaded, 1) == 2
    front = loaded.vertices[loaded.side == 1]
    slit = front[np.abs(front[:, 0]) < 1e-3]
    assert len(slit) >= 10 and np.all(np.sum(np.linalg.norm(slit[:, None, :2] - slit[None, :, :2], axis=2) < 1e-9, axis=1) == 2)
    merged = load_garment(path, COARSE_GARMENTS, up_axis="y", scale=0.01)
    assert boundary_loop_count(merged.faces) == 4 and layer_pieces(merged, 1) == 1


def test_coverage_of_an_open_front(open_front: tuple[Garment, Garment]) -> None:
    """Coverage counts the flat state's footprint: with the back behind the gap, that is the
    closed-front outline. Flat it is 1, crumpled below; front panels pulled out beside the back
    cover more than that footprint (docs/garments.md)."""
    from fcbv.sim import primitives as prim
    from fcbv.sim.coverage import coverage
    from fcbv.sim.env import GarmentEnv

    _, garment = open_front
    env = GarmentEnv(coarse_sim_config())
    env.reset(garment, crumpled=False)
    assert env.coverage[0] == pytest.approx(1.0, abs=1e-6)
    env.reset(garment, seed=1)
    assert env.coverage[0] < 0.8  # 0.67; seed 0 lands with a panel beside the back, at 1.10
    env.reset(garment, crumpled=False)
    q = env.sim.positions()
    front = np.flatnonzero(garment.side == 1)
    inner_edges = [front[np.argmin(np.hypot(q[front, 0] - x, q[front, 1] + 0.15))] for x in (-0.06, 0.06)]

    def open_out(ctx: prim.ScriptContext):  # grasp both inner front edges, lay them 30 cm outwards
        yield prim.Grasp(q[inner_edges], (True, True))
        grip = ctx.grippers().copy()
        for dx, height in ((0.0, 0.05), (0.3, 0.05), (0.3, 0.02)):
            target = grip.copy()
            target[:, 0] += np.array([-dx, dx])
            target[:, 2] = height
            yield prim.Move(target, 0.3)
        yield prim.Release()

    info = prim.execute(env.sim, [open_out(prim.ScriptContext(env.sim, 0))], env.config.primitives)
    assert info["grasped"][0].min() > 0
    assert coverage(env.batch, env.sim.particle_q, env.config.coverage)[0] > 1.05  # 1.23
