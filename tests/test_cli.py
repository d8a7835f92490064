"""The ``fcbv`` command line: sim show, input errors, help, config files, the scripted policy."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from fcbv.cli import main
from fcbv.config import REPO_ROOT, plain
from fcbv.sim.env import default_sim_yaml
from fcbv.sim.env import SimConfig
from fcbv.vocabulary import Primitive
from fcbv.sim.scripted import ScriptedPolicy, fling_pixels, pick_place_pixels
from fakes import FAST

DEFAULT_YAML = REPO_ROOT / "configs" / "sim" / "default.yaml"
DEMO_YAML = REPO_ROOT / "configs" / "sim" / "demo.yaml"


def test_sim_show_writes_three_panels(tmp_path: Path, capsys) -> None:
    out = tmp_path / "show.png"
    assert main(["sim", "show", "--garment", "460", "--seed", "0", "--out", str(out), *FAST]) == 0
    with Image.open(out) as image:
        assert image.format == "PNG"
        assert image.size == (3 * 64, 64)
    assert "after fling" in capsys.readouterr().out
    assert not [p for p in tmp_path.iterdir() if p.name != "show.png"]  # no temp files left


@pytest.mark.parametrize(
    "argv, fault",
    [
        (["sim", "show", "--garment", "499"], "garment id 499 is out of range"),
        (["sim", "show", "--garment", "-1"], "garment id -1 is out of range"),
        (["sim", "show", "--mesh", "/nonexistent/top.obj"], "no such garment file"),
        (["demo", "--garment", "1000"], "valid ids are 0..498"),
        (["demo", "--policy", "ugm"], "--policy 'ugm' is not one of fcbv, scripted"),
        (["demo", "--model", "no-such-model"], "no model 'no-such-model' in the zoo"),
        (["sim", "show", "--action", "twirl"], "--action 'twirl'"),
        (["sim", "show", "--sim.cloth.substepz", "3"], "sim.cloth.substepz"),
        (["sim", "show", "--sim.cloth.substeps", "many"], "sim.cloth.substeps"),
        (["sim", "show", "--sim.cloth.substeps", "0"], "substeps"),
        (["sim", "show", "--device", "tpu:7"], "--device 'tpu:7'"),
        (["sim", "show", "--seed", "-1"], "--seed must be >= 0, got -1"),
        (["demo", "--seed", "-3"], "--seed must be >= 0, got -3"),
    ],
)
def test_bad_input_exits_2_with_one_clear_line(argv, fault, tmp_path: Path, capsys) -> None:
    assert main([*argv, "--out", str(tmp_path / "x.png")] if argv[0] == "sim" else [*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert fault in err
    assert "Traceback" not in err
    assert len([line for line in err.splitlines() if line.startswith("fcbv: error")]) == 1


def test_unwritable_output_folder(tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "file.txt"
    blocker.write_text("not a folder")
    assert main(["demo", "--out", str(blocker / "demo")]) == 2
    err = capsys.readouterr().err
    assert "not writable" in err and "file.txt" in err


@pytest.mark.parametrize(
    "text, key", [("cloth:\n  substepz: 3\n", "substepz"), ("camera:\n  image_size: big\n", "image_size")]
)
def test_bad_config_file_names_the_key(text: str, key: str, tmp_path: Path, capsys) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert main(["sim", "show", "--config", str(path), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err


@pytest.mark.parametrize("argv", [["--help"], ["sim", "--help"], ["demo", "--help"], ["sim", "show", "--help"]])
def test_help(argv, capsys) -> None:
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: fcbv")
    assert ("--sim.cloth.substeps" in out) == (argv[-2:] != ["sim", "--help"] and argv != ["--help"])


def test_version(capsys) -> None:
    from importlib.metadata import version

    from fcbv import __version__

    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"fcbv {__version__}\n"
    assert version("fcbv") == __version__  # pyproject reads it from fcbv.__version__


def test_unknown_subcommand(capsys) -> None:
    assert main(["sim", "bake"]) == 2
    assert "unknown subcommand 'sim bake'" in capsys.readouterr().err


def test_lightning_subcommands_go_to_lightning_cli(capsys) -> None:
    root = Path(__file__).resolve().parents[1]
    assert main(["fit", "--config", str(root / "configs/pretrain-cpu.yaml"), "--print_config"]) == 0
    printed = yaml.safe_load(capsys.readouterr().out)
    assert printed["model"]["class_path"] == "fcbv.models.features.FeaturePretrainer"
    assert printed["model"]["init_args"]["network"]["head"] == [64, 64]
    assert main(["fit", "--config", "whatever.yaml"]) == 2
    assert "whatever.yaml" in capsys.readouterr().err


class _RunsCode:
    """Unpickling this writes its marker file: what a hostile checkpoint would do."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "ran"))


def test_a_checkpoint_url_is_refused_before_anything_is_fetched(tmp_path: Path, capsys) -> None:
    import http.server
    import pickle
    import threading

    marker = tmp_path / "ran.txt"
    (tmp_path / "evil.ckpt").write_bytes(pickle.dumps(_RunsCode(marker)))
    requests = []

    class Handler(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *a, **k):
            super().__init__(*a, directory=str(tmp_path), **k)

        def do_GET(self):
            requests.append(self.path)
            super().do_GET()

        def log_message(self, *a):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    url = f"http://127.0.0.1:{server.server_address[1]}/evil.ckpt"
    root = Path(__file__).resolve().parents[1]
    try:
        for command in ("validate", "fit"):
            assert main([command, "--config", str(root / "configs/pretrain-cpu.yaml"), "--ckpt_path", url,
                         "--trainer.logger", "false"]) == 2
            assert f"--ckpt_path {url}: a checkpoint from a URL is refused" in capsys.readouterr().err
    finally:
        server.shutdown()
    assert requests == [] and not marker.exists()


@pytest.mark.parametrize("base, stage", [("pretrain-cpu", "pretrain-cpu-drag"), ("pretrain", "pretrain-drag")])
def test_curriculum_stage_configs_overlay_their_base(base: str, stage: str, capsys) -> None:
    """A stage config changes the pool and the run folder and keeps the rest of its base."""
    root = Path(__file__).resolve().parents[1] / "configs"
    assert main(["fit", "--config", str(root / f"{base}.yaml"), "--print_config"]) == 0
    alone = yaml.safe_load(capsys.readouterr().out)
    assert main(["fit", "--config", str(root / f"{base}.yaml"), "--config", str(root / f"{stage}.yaml"), "--print_config"]) == 0
    staged = yaml.safe_load(capsys.readouterr().out)
    overlay = yaml.safe_load((root / f"{stage}.yaml").read_text())
    assert staged["data"]["init_args"]["roots"] == overlay["data"]["init_args"]["roots"] != alone["data"]["init_args"]["roots"]
    assert staged["trainer"]["default_root_dir"] == overlay["trainer"]["default_root_dir"]
    assert staged["model"] == alone["model"]
    assert {k: v for k, v in staged["data"]["init_args"].items() if k != "roots"} == \
        {k: v for k, v in alone["data"]["init_args"].items() if k != "roots"}


def test_the_second_cpu_stage_starts_from_the_first_with_its_own_optimiser_settings(capsys) -> None:
    root = Path(__file__).resolve().parents[1] / "configs"
    stages = ["pretrain-cpu", "pretrain-cpu-drag"]
    args = [a for stage in stages for a in ("--config", str(root / f"{stage}.yaml"))]
    assert main(["fit", *args, "--print_config"]) == 0
    first = yaml.safe_load(capsys.readouterr().out)
    assert main(["fit", *args, "--config", str(root / "pretrain-cpu-drag-2.yaml"), "--print_config"]) == 0
    second = yaml.safe_load(capsys.readouterr().out)
    model = second["model"]["init_args"]
    assert model["init_features"] == "runs/f_feat-cpu-drag.pt" and model["lr"] == 0.0003 and model["negatives"] is None
    assert model["network"] == first["model"]["init_args"]["network"]  # stage 1's network, so its weights fit
    assert second["data"]["init_args"]["state_gap"] == [7, 7]
    assert second["data"]["init_args"]["roots"] == first["data"]["init_args"]["roots"]


def test_default_yaml_equals_dataclass_defaults() -> None:
    """configs/sim/default.yaml is the SimConfig defaults: one source of truth, no drift."""
    assert yaml.safe_load(DEFAULT_YAML.read_text()) == plain(SimConfig())
    assert DEFAULT_YAML.read_text() == default_sim_yaml(), "regenerate: see fcbv.sim.env.write_default_sim_yaml"


def test_config_yaml_round_trip_through_the_parser() -> None:
    from fcbv.cli import build_parser

    parser = build_parser("sim show")
    assert parser.instantiate(parser.parse_args(["--sim", str(DEFAULT_YAML)])).sim == SimConfig()
    demo = yaml.safe_load(DEMO_YAML.read_text())
    sim = parser.instantiate(parser.parse_args(["--sim", str(DEMO_YAML), "--sim.cloth.substeps", "8"])).sim
    assert sim.garments.edge_length == demo["garments"]["edge_length"]
    assert sim.camera.num_points == demo["camera"]["num_points"]
    assert sim.cloth.substeps == 8 and sim.cloth.fps == SimConfig().cloth.fps


def _blob(height: int = 64, width: int = 64) -> np.ndarray:
    """An elongated ellipse mask along the image diagonal."""
    v, u = np.mgrid[0:height, 0:width] + 0.5
    a, b = (u - 32) + (v - 32), (u - 32) - (v - 32)
    return (a / 40) ** 2 + (b / 12) ** 2 <= 1.0


def test_scripted_policy_pixels_hit_the_mask() -> None:
    mask = _blob()
    p1, p2 = fling_pixels(mask, inset=3.0, min_separation=10.0)
    for p in (p1, p2):
        assert mask[int(p[1]), int(p[0])]
    assert np.linalg.norm(p1 - p2) > 40  # the ends of the long axis
    pick, place = pick_place_pixels(mask, inset=3.0, distance=12.0)
    assert mask[int(pick[1]), int(pick[0])]
    centroid = np.argwhere(mask)[:, ::-1].mean(axis=0) + 0.5
    assert np.linalg.norm(place - centroid) > np.linalg.norm(pick - centroid)


class _Obs:
    def __init__(self, mask: np.ndarray) -> None:
        self.mask = mask


def test_scripted_policy_flings_then_places_then_stops() -> None:
    policy = ScriptedPolicy()
    small, large = _blob(), np.ones((64, 64), dtype=bool)
    large[:4] = False
    assert policy.act(_Obs(small)).primitive is Primitive.FLING
    assert policy.act(_Obs(large)).primitive is Primitive.PICK_PLACE  # grew: no more flinging
    assert policy.act(_Obs(small)).primitive is Primitive.FLING  # fell below 85 % of the best
    kinds = [policy.act(_Obs(large)).primitive for _ in range(4)]
    assert Primitive.DONE in kinds


@pytest.mark.parametrize("path", sorted((Path(__file__).parents[1] / "configs" / "data").glob("pools-*.yaml")), ids=lambda p: p.stem)
def test_shipped_pool_configs_parse_into_their_settings(path: Path) -> None:
    """Every shipped pool config loads through `fcbv data pools` into a PoolConfig whose values
    are the file's (nested primitive weights included)."""
    from fcbv.cli import _rewrite_config_flags, build_parser

    parser = build_parser("data pools")
    pools = parser.instantiate(parser.parse_args(_rewrite_config_flags("data pools", ["--config", str(path)]))).pools
    text = yaml.safe_load(path.read_text())
    assert pools.out == text["out"] and pools.split == text["split"] and pools.states == text["states"]
    assert pools.chain == text.get("chain", False)
    if "actions" in text:
        assert list(pools.actions.primitive_weights) == text["actions"]["primitive_weights"]


@pytest.mark.parametrize("path", sorted((Path(__file__).parents[1] / "configs" / "eval").glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_evaluation_configs_parse_into_their_methods(path: Path) -> None:
    """Every shipped evaluation config loads through `fcbv evaluate` into an EvalConfig with the
    file's methods, checkpoints and ensembles, in order."""
    from fcbv.cli import _rewrite_config_flags, build_parser

    parser = build_parser("evaluate")
    evaluation = parser.instantiate(parser.parse_args(_rewrite_config_flags("evaluate", ["--config", str(path)]))).evaluate
    text = yaml.safe_load(path.read_text())
    assert [m.name for m in evaluation.methods] == [m["name"] for m in text["methods"]]
    assert [m.checkpoint for m in evaluation.methods] == [m.get("checkpoint") for m in text["methods"]]
    assert [m.ensemble for m in evaluation.methods] == [m.get("ensemble", []) for m in text["methods"]]
    assert set(text.get("paired_with", [])) <= {m.name for m in evaluation.methods}


@pytest.mark.parametrize("command", [["fit", "--help"], ["export", "--ckpt", "model.ckpt", "--out", "exports/x", "--num_points", "100"]])
def test_a_command_of_the_training_extras_says_how_to_install_them(command, tmp_path: Path) -> None:
    """Without the train extra (its modules blocked), a command that needs torch is one line
    naming the extra, exit 2; the simulator's commands still run."""
    code = ("import sys\n"
            "from fcbv.cli import TRAIN_MODULES, main\n"
            "sys.modules.update(dict.fromkeys(TRAIN_MODULES))\n"
            f"sys.exit(main({command!r}))\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 2, result.stderr[-2000:]
    assert result.stderr.startswith(f"fcbv: error: `fcbv {command[0]}` needs ") and result.stderr.count("\n") == 1
    assert "one of the training extras: pip install 'fcbv[train]'" in result.stderr
    assert "Traceback" not in result.stderr
    ok = subprocess.run([sys.executable, "-c", code.replace(repr(command), repr(["--version"]))], capture_output=True, text=True)
    assert ok.returncode == 0 and ok.stdout.startswith("fcbv ")


@pytest.mark.parametrize("base, overlay, level", [("pretrain-cpu", "pretrain-cpu-curriculum", [2, 7]),
                                                   ("pretrain", "pretrain-curriculum", [2, 30])])
def test_curriculum_overlays_turn_on_levels_and_tolerant_matching_only(base: str, overlay: str, level: list[int], capsys) -> None:
    root = Path(__file__).resolve().parents[1] / "configs"
    assert main(["fit", "--config", str(root / f"{base}.yaml"), "--print_config"]) == 0
    alone = yaml.safe_load(capsys.readouterr().out)
    assert alone["model"]["init_args"]["match_tolerance"] is None and alone["data"]["init_args"]["deformation_level"] is None
    assert main(["fit", "--config", str(root / f"{base}.yaml"), "--config", str(root / f"{overlay}.yaml"), "--print_config"]) == 0
    both = yaml.safe_load(capsys.readouterr().out)
    assert both["model"]["init_args"].pop("match_tolerance") == 0.1 and alone["model"]["init_args"].pop("match_tolerance") is None
    assert both["model"] == alone["model"]
    data = both["data"]["init_args"]
    assert data.pop("deformation_level") == level and data.pop("deformation_level_epochs") > 1
    assert data == {k: v for k, v in alone["data"]["init_args"].items() if not k.startswith("deformation_level")}
    assert both["trainer"]["reload_dataloaders_every_n_epochs"] == 1
