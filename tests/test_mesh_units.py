"""Units of loaded garment meshes: header and size detection, the plausible-size check,
``fcbv sim show --mesh FILE --scale``, and the per-file settings of an evaluation's meshes folder."""

from __future__ import annotations

import dataclasses
import re
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh
import yaml

from conftest import COARSE_GARMENTS, coarse_sim_config
from fcbv.cli import build_parser, main
from fcbv.config import REPO_ROOT
from fcbv.eval.evaluate import MESH_SETTINGS, EvalConfig, MethodConfig, condition_garments, method_fingerprint
from fcbv.sim.garments import (
    Garment,
    GarmentError,
    GarmentRegistry,
    GarmentScaleError,
    GarmentScaleWarning,
    load_garment,
)

#: ``fcbv sim show`` in a couple of seconds: a 64 px camera, a short crumple and settle, and a
#: grasp radius that finds a vertex of a 5 cm mesh.
FAST = [
    "--config", str(REPO_ROOT / "configs" / "sim" / "demo.yaml"),
    "--sim.camera.image_size", "64",
    "--sim.camera.num_points", "300",
    "--sim.crumple.drops", "[1, 1]",
    "--sim.crumple.twist_probability", "0.0",
    "--sim.primitives.settle_time", "0.3",
    "--sim.primitives.grasp_radius", "0.04",
]
#: The odd shirt's file units: 6.1 units across, whatever its real size.
SHIRT_UNITS_ACROSS = 6.1


@pytest.fixture(scope="module")
def tshirt(coarse_registry: GarmentRegistry) -> Garment:
    """A flat T-shirt (coarse, 5 cm edges), in metres, y from hem to collar."""
    return next(coarse_registry[i] for i in range(len(coarse_registry)) if coarse_registry[i].style == "tshirt")


@pytest.fixture(scope="module")
def long_sleeve(coarse_registry: GarmentRegistry) -> Garment:
    return next(coarse_registry[i] for i in range(len(coarse_registry)) if coarse_registry[i].style == "long_sleeve")


def write_mesh(path: Path, garment: Garment, units_per_metre: float, header: str | None = None) -> Path:
    """Write ``garment`` at ``units_per_metre`` file units per metre with trimesh (.obj or .ply),
    with ``header`` as a comment at the top of the file if given."""
    mesh = trimesh.Trimesh(garment.vertices.astype(np.float64) * units_per_metre, garment.faces, process=False)
    if path.suffix == ".ply":
        data = mesh.export(file_type="ply")  # binary; its header is ASCII lines
        if header is not None:
            magic, format_line, rest = data.split(b"\n", 2)
            data = b"\n".join([magic, format_line, f"comment {header}".encode(), rest])
        path.write_bytes(data)
    else:
        text = mesh.export(file_type="obj")
        path.write_text(text if header is None else f"# {header}\n{text}")
    return path


def write_shirt(folder: Path, garment: Garment, header: str | None = None, name: str = "shirt.obj") -> tuple[Path, float]:
    """The long-sleeve shirt written 6.1 units across; returns its file and its true metres per unit."""
    return write_mesh(folder / name, garment, SHIRT_UNITS_ACROSS / garment.size, header), garment.size / SHIRT_UNITS_ACROSS


def load_quietly(path: Path, **kwargs) -> Garment:
    """``load_garment`` with a coarse config, failing on any unit report."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", GarmentScaleWarning)
        return load_garment(path, COARSE_GARMENTS, **kwargs)


# ------------------------------------------------------------------------------- loader


@pytest.mark.parametrize("units_per_metre, factor, unit", [(1.0, 1.0, "metres"), (100.0, 0.01, "centimetres"), (1000.0, 0.001, "millimetres")])
def test_detected_units_are_reported(tshirt: Garment, tmp_path: Path, units_per_metre: float, factor: float, unit: str) -> None:
    path = write_mesh(tmp_path / "tee.obj", tshirt, units_per_metre)
    across = f"{tshirt.size * units_per_metre:.3g} units across"
    with pytest.warns(GarmentScaleWarning, match=re.escape(f"tee.obj: {across}; read as {unit} (scale {factor:g}); pass --scale")):
        loaded = load_garment(path, COARSE_GARMENTS, up_axis="y")
    assert loaded.params["scale"] == factor
    assert loaded.size == pytest.approx(tshirt.size, rel=1e-4)


@pytest.mark.parametrize(
    "file_name, units_per_metre, header, factor",
    [
        ("inches.obj", 1 / 0.0254, "Units: inches", 0.0254),  # detection would read 34.7 units as 0.35 m of cm
        ("cm.obj", 100.0, "units in cm", 0.01),
        ("metres.obj", 1.0, "unit = m", 1.0),
        ("mm.ply", 1000.0, "units mm", 0.001),
    ],
)
def test_header_units_are_honoured(tshirt: Garment, tmp_path: Path, file_name: str, units_per_metre: float, header: str, factor: float) -> None:
    path = write_mesh(tmp_path / file_name, tshirt, units_per_metre, header)
    with pytest.warns(GarmentScaleWarning, match=re.escape(f"(scale {factor:g}), as its header says ({header!r})")):
        loaded = load_garment(path, COARSE_GARMENTS, up_axis="y")
    assert loaded.params["scale"] == factor
    assert loaded.size == pytest.approx(tshirt.size, rel=1e-4)


def test_given_scale_wins_and_is_not_reported(tshirt: Garment, tmp_path: Path) -> None:
    path = write_mesh(tmp_path / "tee.obj", tshirt, 100.0, header="units: mm")
    loaded = load_quietly(path, scale=0.005, up_axis="y")
    assert loaded.params["scale"] == 0.005
    assert loaded.size == pytest.approx(0.5 * tshirt.size, rel=1e-4)


@pytest.mark.parametrize(
    "header, scale, source",
    [(None, None, "scale 0.01 (detected)"), ("units: cm", None, "scale 0.01 (from the header)"), (None, 1.0, "scale 1 (given)")],
)
def test_implausible_size_is_an_error_naming_scale(long_sleeve: Garment, tmp_path: Path, header, scale, source: str) -> None:
    path, _ = write_shirt(tmp_path, long_sleeve, header)
    with pytest.raises(GarmentScaleError) as info:
        load_quietly(path, scale=scale, up_axis="y")
    size = f"{SHIRT_UNITS_ACROSS * (scale or 0.01):.3g} m across"
    assert f"shirt.obj: {size} after {source}; a top is 0.2-2 m across: pass --scale METRES_PER_UNIT" in str(info.value)


def test_plausible_size_range_is_a_setting(long_sleeve: Garment, tmp_path: Path) -> None:
    path, _ = write_shirt(tmp_path, long_sleeve)
    # the file's own triangles: a 6 cm garment re-triangulated at 5 cm edges would lose its corners
    config = dataclasses.replace(COARSE_GARMENTS, plausible_size_range=(0.05, 2.0), remesh="never")
    with pytest.warns(GarmentScaleWarning):
        assert load_garment(path, config, up_axis="y").size == pytest.approx(0.061, rel=1e-3)


# ---------------------------------------------------------------------------------- CLI


def test_sim_show_honours_scale(long_sleeve: Garment, tmp_path: Path, capsys) -> None:
    path, metres_per_unit = write_shirt(tmp_path, long_sleeve, header="units: cm")
    out = tmp_path / "show.png"
    assert main(["sim", "show", "--mesh", str(path), "--up_axis", "y", "--scale", repr(metres_per_unit), "--out", str(out), *FAST]) == 0
    captured = capsys.readouterr()
    assert f"shirt ({long_sleeve.size:.2f} m across): flat" in captured.out
    # its 5 cm edges are twice demo.yaml's 2.5 cm: the loader re-triangulates it and says so
    assert f"shirt: re-triangulated at 0.025 m edges, {long_sleeve.num_vertices} file vertices -> " in captured.out
    assert "warning" not in captured.err and out.is_file()


def test_sim_show_reports_detected_units_once(tshirt: Garment, tmp_path: Path, capsys) -> None:
    path = write_mesh(tmp_path / "tee.obj", tshirt, 100.0)
    assert main(["sim", "show", "--mesh", str(path), "--up_axis", "y", "--out", str(tmp_path / "show.png"), *FAST]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("fcbv: warning")]
    assert lines == [f"fcbv: warning: {path}: {100 * tshirt.size:.3g} units across; read as centimetres (scale 0.01); pass --scale to override"]


def test_sim_show_implausible_size_exits_2(long_sleeve: Garment, tmp_path: Path, capsys) -> None:
    path, _ = write_shirt(tmp_path, long_sleeve, header="units: cm")
    assert main(["sim", "show", "--mesh", str(path), "--up_axis", "y", "--out", str(tmp_path / "show.png"), *FAST]) == 2
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("fcbv: error")]
    assert len(errors) == 1 and "Traceback" not in err
    assert "shirt.obj: 0.061 m across after scale 0.01 (from the header)" in errors[0] and "pass --scale METRES_PER_UNIT" in errors[0]
    assert not (tmp_path / "show.png").exists()


def test_scale_without_mesh_exits_2(tmp_path: Path, capsys) -> None:
    assert main(["sim", "show", "--scale", "0.01", "--out", str(tmp_path / "show.png")]) == 2
    assert "--scale is the metres per unit of a --mesh file; it needs --mesh" in capsys.readouterr().err


# ------------------------------------------------------------------------ meshes folder


def meshes_folder(tmp_path: Path, tshirt: Garment, long_sleeve: Garment, settings: dict | None) -> tuple[Path, float]:
    """``tee.obj`` in metres and the 6.1-unit ``shirt.obj``, with ``settings`` as meshes.yaml."""
    folder = tmp_path / "meshes"
    folder.mkdir()
    write_mesh(folder / "tee.obj", tshirt, 1.0)
    _, metres_per_unit = write_shirt(folder, long_sleeve)
    if settings is not None:
        (folder / MESH_SETTINGS).write_text(yaml.safe_dump(settings))
    return folder, metres_per_unit


def mesh_condition(folder: Path, **fields) -> list[Garment]:
    """The ``meshes`` condition's garments (an environment stand-in: only its config is read)."""
    config = EvalConfig(meshes=str(folder), meshes_up_axis="y", sim=coarse_sim_config(), redraw_smooth_starts=False, **fields)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GarmentScaleWarning)
        return condition_garments(SimpleNamespace(config=config.sim), "meshes", config)


def test_meshes_yaml_scale_wins_over_the_folder_scale(tshirt: Garment, long_sleeve: Garment, tmp_path: Path) -> None:
    folder, metres_per_unit = meshes_folder(tmp_path, tshirt, long_sleeve, None)
    (folder / MESH_SETTINGS).write_text(f"shirt.obj:\n  scale: {metres_per_unit!r}\n  up_axis: y\n")
    shirt, tee = mesh_condition(folder, meshes_scale=0.5)  # sorted by file name
    assert shirt.name == "shirt" and shirt.params["scale"] == metres_per_unit
    assert shirt.size == pytest.approx(long_sleeve.size, rel=1e-4)
    assert tee.params["scale"] == 0.5  # no entry: the folder-wide scale
    assert tee.size == pytest.approx(0.5 * tshirt.size, rel=1e-4)


def test_implausible_mesh_in_a_folder_names_meshes_yaml(tshirt: Garment, long_sleeve: Garment, tmp_path: Path) -> None:
    folder, _ = meshes_folder(tmp_path, tshirt, long_sleeve, {"tee.obj": {"scale": 1.0}})
    with pytest.raises(GarmentScaleError, match=re.escape(f"set scale: for shirt.obj in {folder / MESH_SETTINGS} or --evaluate.meshes_scale")):
        mesh_condition(folder)


@pytest.mark.parametrize(
    "settings, fault",
    [
        ({"shirt.obj": {"scael": 0.1}}, "shirt.obj: unknown key 'scael'; expected scale and/or up_axis"),
        ({"blouse.obj": {"scale": 0.1}}, "'blouse.obj' is not a mesh file of"),
        ({"shirt.obj": {"scale": "cm"}}, "shirt.obj: scale must be a positive number of metres per unit, got 'cm'"),
        ({"shirt.obj": 0.1}, "shirt.obj: expected a mapping with scale and/or up_axis"),
        (["shirt.obj"], "expected a mapping of mesh file name"),
    ],
)
def test_meshes_yaml_mistakes_are_refused(tshirt: Garment, long_sleeve: Garment, tmp_path: Path, settings, fault: str) -> None:
    folder, _ = meshes_folder(tmp_path, tshirt, long_sleeve, settings)
    with pytest.raises(GarmentError) as info:
        mesh_condition(folder)
    assert str(info.value).startswith(f"{folder / MESH_SETTINGS}: ") and fault in str(info.value)


def test_meshes_yaml_is_part_of_the_fingerprint(tshirt: Garment, long_sleeve: Garment, tmp_path: Path) -> None:
    """Kept evaluation rows are not reused once a mesh's settings change."""
    folder, metres_per_unit = meshes_folder(tmp_path, tshirt, long_sleeve, {"shirt.obj": {"scale": 0.1}})
    config = EvalConfig(meshes=str(folder), sim=coarse_sim_config(), redraw_smooth_starts=False)
    method = MethodConfig("Random", "random")
    before = method_fingerprint(method, config)
    (folder / MESH_SETTINGS).write_text(yaml.safe_dump({"shirt.obj": {"scale": metres_per_unit}}))
    assert method_fingerprint(method, config) != before


def test_evaluate_parses_meshes_scale() -> None:
    parser = build_parser("evaluate")
    config = parser.instantiate(parser.parse_args(["--evaluate.meshes_scale", "0.01"])).evaluate
    assert config.meshes_scale == 0.01


def test_a_mesh_with_too_many_triangles_is_refused_before_any_work(tshirt: Garment, tmp_path: Path, capsys) -> None:
    path = write_mesh(tmp_path / "scan.obj", tshirt, 1.0)
    limit = len(tshirt.faces) - 1
    with pytest.raises(GarmentError, match=re.escape(f"scan.obj: {len(tshirt.faces):,} triangles, more than the loader takes "
                                                     f"(max_faces = {limit:,}")):
        load_garment(path, dataclasses.replace(COARSE_GARMENTS, max_faces=limit), up_axis="y")
    with warnings.catch_warnings():  # at the limit it loads
        warnings.simplefilter("error", GarmentScaleWarning)
        load_garment(path, dataclasses.replace(COARSE_GARMENTS, max_faces=limit + 1), up_axis="y", scale=1.0)
    out = tmp_path / "show.png"
    assert main(["sim", "show", "--mesh", str(path), "--up_axis", "y", "--scale", "1", "--out", str(out), *FAST,
                 "--sim.garments.max_faces", str(limit)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "raise --sim.garments.max_faces" in err and not out.exists()
