"""Tests of the procedural tops generator, the seeded registry, the validator and the mesh loader."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from fcbv.sim.garments import (
    LANDMARKS,
    SHARED_STYLES,
    UNSEEN_ONLY_STYLES,
    Garment,
    GarmentConfig,
    GarmentError,
    GarmentRegistry,
    generate_garment,
    load_garment,
    sample_params,
    validate_garment,
)
from mesh_checks import boundary_loop_count, edge_face_counts, edge_lengths

CONFIG = GarmentConfig()
# parameters that are drawn straight from a ParamRanges field of the same name
DIRECT_PARAMS = ("body_width", "hem_flare", "shoulder_drop", "neck_width", "neck_depth", "sleeve_angle_deg")


@pytest.fixture(scope="session")
def registry() -> GarmentRegistry:
    return GarmentRegistry(CONFIG)


@pytest.fixture(scope="session")
def garments(registry: GarmentRegistry) -> list[Garment]:
    return list(registry)  # builds all 499 once (about 8 s on one core)


# ---------------------------------------------------------------------------- helpers


def face_normals(g: Garment) -> np.ndarray:
    v = g.vertices.astype(np.float64)
    a, b, c = v[g.faces[:, 0]], v[g.faces[:, 1]], v[g.faces[:, 2]]
    return np.cross(b - a, c - a)


def export_obj(vertices: np.ndarray, faces: np.ndarray, path) -> None:
    trimesh.Trimesh(vertices, faces, process=False).export(path)


# ---------------------------------------------------------------------------- registry


def test_registry_has_499_garments_split_450_49(registry: GarmentRegistry, garments: list[Garment]) -> None:
    assert len(registry) == 499
    assert registry.train_ids == range(0, 450)
    assert registry.unseen_ids == range(450, 499)
    assert [g.garment_id for g in garments] == list(range(499))
    assert all(g.split == "train" for g in garments[:450])
    assert all(g.split == "unseen" for g in garments[450:])
    assert registry.split_of(449) == "train" and registry.split_of(450) == "unseen"


@pytest.mark.parametrize("bad_id", [499, -1, 10_000])
def test_registry_rejects_out_of_range_ids(registry: GarmentRegistry, bad_id: int) -> None:
    with pytest.raises(GarmentError, match=r"0\.\.498"):
        registry[bad_id]


def test_registry_caches(registry: GarmentRegistry) -> None:
    assert registry[3] is registry[3]


def test_garments_are_deterministic_by_id(garments: list[Garment]) -> None:
    ids = list(range(0, 499, 23)) + [450, 470, 498]
    fresh = GarmentRegistry(GarmentConfig())
    for i in ids:
        again = fresh[i]
        g = garments[i]
        assert sample_params(i, CONFIG) == (g.style, g.params)
        np.testing.assert_array_equal(again.vertices, g.vertices)
        np.testing.assert_array_equal(again.faces, g.faces)
        np.testing.assert_array_equal(again.canonical, g.canonical)
        assert again.labels.keys() == g.labels.keys()
        for name in g.labels:
            np.testing.assert_array_equal(again.labels[name], g.labels[name])


def test_another_seed_gives_other_garments() -> None:
    other = GarmentConfig(base_seed=CONFIG.base_seed + 1)
    assert sample_params(5, other) != sample_params(5, CONFIG)


def test_all_499_garments_are_distinct(garments: list[Garment]) -> None:
    fingerprints = {(g.vertices.shape, g.vertices.tobytes()) for g in garments}
    assert len(fingerprints) == 499


# ---------------------------------------------------------------------------- styles and params


def test_styles_per_split(garments: list[Garment]) -> None:
    train_styles = {g.style for g in garments[:450]}
    unseen_styles = {g.style for g in garments[450:]}
    assert train_styles == set(SHARED_STYLES)
    assert not train_styles & set(UNSEEN_ONLY_STYLES)
    assert set(UNSEEN_ONLY_STYLES) <= unseen_styles
    assert len(unseen_styles & set(SHARED_STYLES)) >= 3  # unseen also holds familiar styles


def test_train_params_lie_in_train_ranges(garments: list[Garment]) -> None:
    for g in garments[:450]:
        for name in DIRECT_PARAMS:
            if name in g.params:
                low, high = getattr(CONFIG.train, name)
                assert low <= g.params[name] <= high, (g.name, name, g.params[name])


def test_some_unseen_params_lie_outside_train_ranges(garments: list[Garment]) -> None:
    outside = 0
    for g in garments[450:]:
        for name in DIRECT_PARAMS:
            if name in g.params:
                low, high = getattr(CONFIG.train, name)
                outside += not (low <= g.params[name] <= high)
    assert outside >= 20  # of ~280 unseen draws


def test_unseen_ranges_reach_beyond_train_ranges() -> None:
    for f in dataclasses.fields(CONFIG.train):
        train_low, train_high = getattr(CONFIG.train, f.name)
        unseen_low, unseen_high = getattr(CONFIG.unseen, f.name)
        assert unseen_low < train_low or unseen_high > train_high, f.name


# ---------------------------------------------------------------------------- mesh quality


def test_every_garment_validates(garments: list[Garment]) -> None:
    for g in garments:
        validate_garment(g)
        assert g.vertices.dtype == np.float32 and g.faces.dtype == np.int32
        assert g.canonical.dtype == np.float32


def test_meshes_are_clean_shells(garments: list[Garment]) -> None:
    for g in garments:
        sorted_faces = np.sort(g.faces, axis=1)
        assert len(np.unique(sorted_faces, axis=0)) == g.num_faces, f"{g.name}: duplicate faces"
        assert len(np.unique(g.faces)) == g.num_vertices, f"{g.name}: unreferenced vertices"
        _, counts = edge_face_counts(g.faces)
        assert counts.max() == 2, f"{g.name}: an edge with more than two faces"
        directed = np.concatenate([g.faces[:, [0, 1]], g.faces[:, [1, 2]], g.faces[:, [2, 0]]]).astype(np.int64)
        directed_keys = directed[:, 0] * g.num_vertices + directed[:, 1]
        assert len(np.unique(directed_keys)) == len(directed_keys), f"{g.name}: inconsistent winding"
        areas = 0.5 * np.linalg.norm(face_normals(g), axis=1)
        assert areas.min() > 0.01 * CONFIG.edge_length**2, f"{g.name}: (near) degenerate face"


def test_open_at_neck_hem_and_cuffs_only(garments: list[Garment]) -> None:
    # a closed-sided shell: exactly four openings (neck, hem, two cuffs or armholes), and no
    # boundary edge runs along a seam
    for g in garments:
        assert boundary_loop_count(g.faces) == 4, g.name
        edges, counts = edge_face_counts(g.faces)
        rim = edges[counts == 1]
        assert not np.any((g.side[rim[:, 0]] == 0) & (g.side[rim[:, 1]] == 0)), g.name


def test_vertex_counts_in_range(garments: list[Garment]) -> None:
    counts = np.array([g.num_vertices for g in garments])
    assert counts.min() >= 1500 and counts.max() <= 4000, (counts.min(), counts.max())


def test_edge_lengths_near_target(garments: list[Garment]) -> None:
    for g in garments:
        ratio = edge_lengths(g) / CONFIG.edge_length
        assert 0.75 <= ratio.mean() <= 1.25, (g.name, ratio.mean())
        assert np.mean((ratio >= 0.5) & (ratio <= 1.6)) >= 0.9, g.name


def test_edge_length_follows_config() -> None:
    coarse = GarmentConfig(edge_length=0.03)
    style, params = sample_params(0, CONFIG)
    fine, rough = generate_garment(style, params, CONFIG), generate_garment(style, params, coarse)
    assert rough.num_vertices < 0.6 * fine.num_vertices
    assert edge_lengths(rough).mean() == pytest.approx(0.03, rel=0.25)


# ---------------------------------------------------------------------------- layers, canonical


def test_two_layers_and_shared_seams(garments: list[Garment]) -> None:
    for g in garments[::7]:
        gap, z, side = g.layer_gap, g.vertices[:, 2], g.side
        # the simulator's self-contact distance is layer_gap_ratio * mean edge: the flat state rests
        assert gap == pytest.approx(CONFIG.layer_gap_ratio * edge_lengths(g).astype(np.float64).mean(), rel=1e-5)
        np.testing.assert_allclose(z[side == 1], gap, atol=1e-6)
        np.testing.assert_allclose(z[side == -1], 0.0, atol=1e-6)
        np.testing.assert_allclose(z[side == 0], gap / 2, atol=1e-6)
        assert (side == 0).sum() > 30 and (side == 1).sum() == (side == -1).sum()
        # a seam vertex is used by faces of both layers
        normals_z = face_normals(g)[:, 2]
        seam = np.flatnonzero(side == 0)
        in_front = np.zeros(g.num_vertices, bool)
        in_back = np.zeros(g.num_vertices, bool)
        in_front[g.faces[normals_z > 0].ravel()] = True
        in_back[g.faces[normals_z < 0].ravel()] = True
        assert in_front[seam].all() and in_back[seam].all(), g.name


def test_normals_point_outwards(garments: list[Garment]) -> None:
    for g in garments[::5]:
        normals_z = face_normals(g)[:, 2]
        face_side = g.side[g.faces]
        front = (face_side == 1).any(axis=1)
        back = (face_side == -1).any(axis=1)
        assert not (front & back).any()  # no face spans the two layers
        assert (front | back).all()  # no face lies entirely on the seam
        assert (normals_z[front] > 0).all() and (normals_z[back] < 0).all(), g.name


def test_canonical_coordinates(garments: list[Garment]) -> None:
    for g in garments[::11]:
        u, v, side = g.canonical.T
        assert u.min() == 0 and u.max() == pytest.approx(1) and v.min() == 0 and v.max() == pytest.approx(1)
        assert set(np.unique(side)) == {-1.0, 0.0, 1.0}
        xy = g.vertices[:, :2]
        # u grows with x, v with y; the pattern bbox is centred on the origin
        assert np.corrcoef(u, xy[:, 0])[0, 1] > 0.999 and np.corrcoef(v, xy[:, 1])[0, 1] > 0.999
        np.testing.assert_allclose(xy.min(axis=0) + xy.max(axis=0), 0, atol=1e-6)
        # left/right mirror symmetry of the pattern: u of x and -x add up to one
        assert u[np.argmin(xy[:, 0])] == 0 and u[np.argmax(xy[:, 0])] == pytest.approx(1)


# ---------------------------------------------------------------------------- landmarks


def test_landmarks_sit_where_they_should(garments: list[Garment]) -> None:
    for g in garments:
        u, v = g.canonical[:, 0], g.canonical[:, 1]
        centre = {name: (u[idx].mean(), v[idx].mean()) for name, idx in g.labels.items()}
        assert set(LANDMARKS) <= set(g.labels)
        for side_name in ("left", "right"):
            assert len(g.labels[f"{side_name}_shoulder"]) >= 3 and len(g.labels[f"{side_name}_hem"]) >= 3
        for part in ("shoulder", "cuff", "hem"):
            assert centre[f"left_{part}"][0] < 0.5 < centre[f"right_{part}"][0], (g.name, part)
        assert centre["collar"][1] > 0.8 and abs(centre["collar"][0] - 0.5) < 0.02, g.name
        assert centre["left_hem"][1] < 0.05 and centre["right_hem"][1] < 0.05, g.name
        assert centre["left_shoulder"][1] > 0.75, g.name
        # the collar and cuffs are openings: both layers take part
        for name in ("collar", "left_cuff", "right_cuff"):
            sides = set(np.unique(g.side[g.labels[name]]))
            assert {-1, 1} <= sides, (g.name, name)
        if g.style != "tank_top":  # sleeve cuffs are the lateral extremes of the pattern
            assert centre["left_cuff"][0] < 0.15 and centre["right_cuff"][0] > 0.85, g.name


# ---------------------------------------------------------------------------- generator errors


def test_generate_rejects_unknown_style_and_missing_params() -> None:
    style, params = sample_params(0, CONFIG)
    with pytest.raises(GarmentError, match="unknown garment style"):
        generate_garment("poncho", params, CONFIG)
    incomplete = {k: v for k, v in params.items() if k != "neck_width"}
    with pytest.raises(GarmentError, match="neck_width"):
        generate_garment(style, incomplete, CONFIG)


def test_generate_rejects_self_intersecting_outline() -> None:
    style, params = sample_params(0, CONFIG)
    params = dict(params, sleeve_angle_deg=175.0)  # sleeve folded back across the body
    with pytest.raises(GarmentError, match="outline"):
        generate_garment(style, params, CONFIG)


# ---------------------------------------------------------------------------- validator


def test_validate_garment_names_the_fault(garments: list[Garment]) -> None:
    g = garments[0]
    broken_faces = g.faces.copy()
    broken_faces[0] = [0, 0, 1]
    cases = {
        "degenerate": dataclasses.replace(g, faces=broken_faces),
        "face indices": dataclasses.replace(g, faces=g.faces + np.int32(1)),
        "NaN": dataclasses.replace(g, vertices=np.where(np.arange(g.num_vertices)[:, None] == 5, np.nan, g.vertices)),
        "canonical has shape": dataclasses.replace(g, canonical=g.canonical[:-1]),
        "collar": dataclasses.replace(g, labels={k: v for k, v in g.labels.items() if k != "collar"}),
        "duplicate": dataclasses.replace(g, faces=np.vstack([g.faces, g.faces[:1, ::-1]])),
    }
    for fault, garment in cases.items():
        with pytest.raises(GarmentError, match=fault):
            validate_garment(garment)


# ---------------------------------------------------------------------------- loader


def to_cloth3d_frame(g: Garment) -> np.ndarray:
    """Stand the garment up in a y-up frame, facing +x, in centimetres, off the origin."""
    rotation = np.column_stack([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # ex->-ez, ey->ey, ez->ex
    tilt = trimesh.transformations.rotation_matrix(0.2, [0, 1, 0])[:3, :3]  # and turned a little
    return (g.vertices.astype(np.float64) @ (tilt @ rotation).T) * 100.0 + [12.0, 80.0, -5.0]


@pytest.mark.parametrize("garment_id", [0, 2, 453])
def test_loader_round_trip_scale_and_orientation(garments: list[Garment], tmp_path, garment_id: int) -> None:
    g = garments[garment_id]
    path = tmp_path / "top.obj"
    export_obj(to_cloth3d_frame(g), g.faces, path)
    loaded = load_garment(path, up_axis="y")
    validate_garment(loaded)
    assert loaded.split == "external" and loaded.name == "top" and loaded.params["scale"] == 0.01
    np.testing.assert_allclose(np.ptp(loaded.vertices[:, :2], axis=0), np.ptp(g.vertices[:, :2], axis=0), rtol=0.02)
    np.testing.assert_allclose(loaded.vertices, g.vertices, atol=2e-4)  # orientation and flat state
    np.testing.assert_allclose(loaded.canonical, g.canonical, atol=1e-4)
    np.testing.assert_array_equal(loaded.faces, g.faces)
    for name in ("collar", "left_cuff", "right_cuff"):
        np.testing.assert_array_equal(loaded.labels[name], g.labels[name])
    for name in ("left_hem", "right_hem", "left_shoulder", "right_shoulder"):
        offset = loaded.vertices[loaded.labels[name], :2].mean(0) - g.vertices[g.labels[name], :2].mean(0)
        assert np.linalg.norm(offset) < 0.03, name


def test_loader_refuses_a_file_of_several_separate_meshes(garments: list[Garment], tmp_path) -> None:
    """Two tops side by side in one file (as a two-mesh scene exports) are two garments, not one."""
    g = garments[0]
    one = to_cloth3d_frame(g)
    export_obj(np.concatenate([one, one + [150.0, 0.0, 0.0]]), np.concatenate([g.faces, g.faces + len(one)]), tmp_path / "two.obj")
    with pytest.raises(GarmentError, match=rf"two.obj: 2 separate parts \({len(g.faces)}, {len(g.faces)} faces\); fcbv simulates one"):
        load_garment(tmp_path / "two.obj", up_axis="y")


def test_loader_explicit_scale_and_ply(garments: list[Garment], tmp_path) -> None:
    g = garments[4]
    path = tmp_path / "top.ply"
    trimesh.Trimesh(to_cloth3d_frame(g) * 10.0, g.faces, process=False).export(path)  # millimetres
    auto = load_garment(path, up_axis="y")
    assert auto.params["scale"] == 0.001
    explicit = load_garment(path, scale=0.0005, up_axis="y", name="half")
    assert explicit.name == "half"
    np.testing.assert_allclose(np.ptp(explicit.vertices[:, :2], axis=0), 0.5 * np.ptp(g.vertices[:, :2], axis=0), rtol=0.02)


def test_loader_without_up_axis_uses_longer_principal_axis(garments: list[Garment], tmp_path) -> None:
    g = next(x for x in garments if np.ptp(x.vertices[:, 1]) > 1.2 * np.ptp(x.vertices[:, 0]))  # a long top
    path = tmp_path / "long.obj"
    export_obj(to_cloth3d_frame(g), g.faces, path)
    loaded = load_garment(path)
    np.testing.assert_allclose(np.ptp(loaded.vertices[:, :2], axis=0), np.ptp(g.vertices[:, :2], axis=0), rtol=0.02)


def test_loader_merges_uv_seams_and_cleans_up(garments: list[Garment], tmp_path) -> None:
    g = garments[1]
    v, f = g.vertices.astype(np.float64), g.faces.astype(np.int64).copy()
    # split every vertex of the first half of the faces (as a UV seam split does), then add a
    # duplicate face, a degenerate face and an unreferenced vertex
    half = len(f) // 2
    copies = v[f[:half].ravel()] + 1e-9
    f[:half] = len(v) + np.arange(3 * half).reshape(-1, 3)
    v = np.vstack([v, copies, [[5.0, 5.0, 5.0]]])
    f = np.vstack([f, f[:1], [[0, 0, 1]]])
    path = tmp_path / "seams.obj"
    with open(path, "w") as fh:  # written by hand: trimesh's exporter would drop the extras
        fh.writelines(f"v {x:.12f} {y:.12f} {z:.12f}\n" for x, y, z in v)
        fh.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f)
    loaded = load_garment(path, scale=1.0, up_axis="y")
    assert loaded.num_vertices == g.num_vertices
    assert loaded.num_faces == g.num_faces
    assert boundary_loop_count(loaded.faces) == 4  # seams closed again: only the real openings


def test_loader_keeps_user_labels(garments: list[Garment], tmp_path) -> None:
    g = garments[2]
    path = tmp_path / "top.obj"
    export_obj(g.vertices, g.faces, path)
    loaded = load_garment(path, up_axis="y", labels={"left_shoulder": [10, 11], "pocket": [3]})
    np.testing.assert_array_equal(loaded.labels["left_shoulder"], [10, 11])
    np.testing.assert_array_equal(loaded.labels["pocket"], [3])
    assert "collar" in loaded.labels  # derived labels are kept where not overridden


def test_loader_omits_labels_it_cannot_derive(tmp_path) -> None:
    path = tmp_path / "box.obj"
    export_obj(trimesh.creation.box(extents=(0.5, 0.7, 0.02)).vertices, trimesh.creation.box().faces, path)
    loaded = load_garment(path)  # a closed surface: no boundary loops, so no landmarks
    assert loaded.labels == {}
    with pytest.raises(GarmentError, match="collar"):
        loaded.require_labels("collar")


BAD_FILES = {
    "empty.obj": ("", "empty mesh"),
    "quads.obj": ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nf 1 2 3 4\nf 2 5 3\n", "not triangles"),
    "nan.obj": ("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n", "NaN"),
    "flat.obj": ("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n", "degenerate"),
    "quads.ply": (
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
        "not triangles",
    ),
}


@pytest.mark.parametrize("file_name", sorted(BAD_FILES))
def test_loader_rejects_bad_files(tmp_path, file_name: str) -> None:
    text, fault = BAD_FILES[file_name]
    path = tmp_path / file_name
    path.write_text(text)
    with pytest.raises(GarmentError, match=fault) as info:
        load_garment(path)
    assert file_name in str(info.value)


def test_loader_rejects_missing_file(tmp_path) -> None:
    with pytest.raises(GarmentError, match="no such garment file") as info:
        load_garment(tmp_path / "nowhere.obj")
    assert "nowhere.obj" in str(info.value)


def test_loader_rejects_up_axis_along_depth(garments: list[Garment], tmp_path) -> None:
    path = tmp_path / "top.obj"
    export_obj(garments[0].vertices, garments[0].faces, path)
    with pytest.raises(GarmentError, match="thinnest"):
        load_garment(path, up_axis="z")
    with pytest.raises(GarmentError, match="up_axis"):
        load_garment(path, up_axis="w")


def test_loader_orients_faces_outwards(garments: list[Garment], tmp_path) -> None:
    g = garments[6]
    path = tmp_path / "inside_out.obj"
    export_obj(to_cloth3d_frame(g), g.faces[:, ::-1], path)  # every normal points inwards
    loaded = load_garment(path, up_axis="y")
    normals_z = face_normals(loaded)[:, 2]
    face_side = loaded.side[loaded.faces].sum(axis=1)
    assert (normals_z[face_side > 0] > 0).all() and (normals_z[face_side < 0] < 0).all()


# ---------------------------------------------------------------------------- seam chords


def test_chords_between_seam_vertices_are_split() -> None:
    from fcbv.sim.garments import _split_sewn_chords

    # a unit square whose four corners are all sewn: its diagonal would be shared by both
    # layers (four faces on one edge); the split puts an unshared vertex in its middle
    points = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    new_points, new_tris, sewn = _split_sewn_chords(points, tris, np.ones(4, bool))
    assert len(new_points) == 5 and not sewn[4] and len(new_tris) == 4
    np.testing.assert_allclose(new_points[4], [0.5, 0.5])
    a, b, c = (new_points[new_tris[:, k]] for k in range(3))
    signed = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    assert (signed > 0).all()  # still counter-clockwise
    assert signed.sum() == pytest.approx(2.0)  # still tiles the square
    interior, counts = edge_face_counts(new_tris)
    shared_interior = interior[counts == 2]
    assert not np.any(sewn[shared_interior[:, 0]] & sewn[shared_interior[:, 1]])


def test_garment_styles_are_the_registry_s_for_repeated_ids_and_recorded_settings() -> None:
    from dataclasses import asdict

    from fcbv.sim.garments import GarmentConfig, garment_styles, sample_params

    ids = [460, 3, 460, 7, 3]
    assert garment_styles(ids) == [sample_params(g)[0] for g in ids]
    other = GarmentConfig(base_seed=7)
    recorded = asdict(other)  # as a run or a dataset records it: plain data
    assert garment_styles(ids, recorded) == garment_styles(ids, other) == [sample_params(g, other)[0] for g in ids]
