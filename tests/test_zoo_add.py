"""``fcbv zoo add``: export + copy + manifest entry, verified round trip, atomic manifest updates."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fcbv import zoo
from fcbv.zoo import ship
from fakes import trained_checkpoint

N = 100  # points of the tiny graphs


@pytest.fixture(scope="module")
def shipped(features_file, tmp_path_factory):  # noqa: F811
    """A tiny checkpoint, a results.json naming it (as fcbv evaluate writes one), and a zoo
    folder with the model added once."""
    tmp = tmp_path_factory.mktemp("zoo")
    checkpoint = tmp / "tiny.ckpt"
    trained_checkpoint(features_file, checkpoint, steps=2, batch_size=2)
    config = tmp / "train.yaml"
    config.write_text("model: {class_path: fcbv.models.fcbv_net.FCBVNet}\n")
    summary = {"trials": 4, "steps80": 5.5, "steps80_ci95": 0.61234, "never_reached_80": 3, "final_cov_h5": 0.61234567,
               "final_cov_h5_ci95": 0.05, "coverage_mean": [0.5, 0.6]}
    results = {"config": {"methods": [{"name": "tiny net", "policy": "fcbv", "checkpoint": f"runs/x/{checkpoint.name}",
                                       "selection": {"num_points": N, "min_grasp_width": 0.4, "seed": 3}},
                                      {"name": "Random", "policy": "random", "checkpoint": None, "selection": {"num_points": None}}],
                          "conditions": ["unseen"], "trials": 4, "max_actions": 5, "seed": 0,
                          "sim": {"camera": {"num_points": 300}, "garments": {"edge_length": 0.05}}},
               "methods": {"tiny net": {"unseen": summary}, "Random": {"unseen": summary}}}
    (tmp / "results.json").write_text(json.dumps(results))
    manifest = tmp / "checkpoints" / "manifest.json"
    manifest.parent.mkdir()
    manifest.write_text(json.dumps({"models": []}))
    entry = ship.add_model(checkpoint, "tiny", config, tmp / "results.json", description="a test model", manifest=manifest)
    return checkpoint, config, tmp / "results.json", manifest, entry


def test_zoo_add_writes_verifiable_files_and_the_entry(shipped, tmp_path: Path, monkeypatch) -> None:
    checkpoint, config, _, manifest, entry = shipped
    folder = manifest.parent / "tiny" / "1"
    assert sorted(p.name for p in folder.iterdir()) == ["MODEL_CARD.md", "config.yaml", "pair_value.onnx", "policy.json", "scores.onnx",
                                                        "tiny.ckpt"]
    card = (folder / "MODEL_CARD.md").read_text()
    assert entry["license"] == "Apache-2.0" and "| license | Apache-2.0 |" in card
    assert entry["commit"] != "" and f"| commit | `{entry['commit']}` |" in card  # a git checkout's HEAD, or "unknown"
    assert "| unseen | 0.612 ± 0.050 | 5.50 ± 0.61 | 3 of 4 |" in card and "`min_grasp_width: 0.4`" in card
    for f in entry["files"]:
        local = manifest.parent / f["url"]
        assert zoo.file_entry(local)["sha256"] == f["sha256"] and local.stat().st_size == f["size"]
    assert entry["metrics"] == {"unseen_steps80": 5.5, "unseen_steps80_ci95": 0.6123, "unseen_never_reached_80": 3,
                                "unseen_final_cov_h5": 0.6123, "unseen_final_cov_h5_ci95": 0.05, "unseen_trials": 4}
    assert entry["evaluation"]["method"] == "tiny net" and entry["num_points"] == N and entry["config"] == str(config)
    assert json.loads(manifest.read_text())["default"] == "tiny" and zoo.default_model(manifest) == "tiny"
    assert not [p for p in manifest.parent.rglob(".*")], "staging or temporary files left"
    # the slim checkpoint (no optimizer state) loads as the same network
    import torch

    from fcbv.models.fcbv_net import FCBVNet

    monkeypatch.setenv("FCBV_HOME", str(tmp_path / "home"))
    model = zoo.load("tiny", manifest)
    reference = FCBVNet.load_checkpoint(checkpoint)
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), reference.state_dict().values()))
    assert "optimizer_states" not in torch.load(folder / "tiny.ckpt", weights_only=True)
    policy = zoo.load("tiny", manifest, backend="onnx")
    assert policy.backend.num_points == N and policy.config.num_points == N
    # it selects as it was evaluated (the evaluation's seed is not the model's)
    assert entry["selection"] == {"min_grasp_width": 0.4}
    assert policy.config.min_grasp_width == 0.4 and policy.config.seed == 0
    with pytest.raises(zoo.ZooError, match="backend must be one of"):
        zoo.load("tiny", manifest, backend="tensorflow")


def test_zoo_add_again_adds_a_version_and_keeps_the_earlier_one(shipped, tmp_path: Path, monkeypatch) -> None:
    checkpoint, config, results, manifest, first = shipped
    entry = ship.add_model(checkpoint, "tiny", config, results, manifest=manifest)
    assert entry["version"] == "2"
    assert (manifest.parent / "tiny" / "1" / "scores.onnx").is_file() and (manifest.parent / "tiny" / "2" / "scores.onnx").is_file()
    assert zoo.versions("tiny", manifest) == ["2", "1"]
    assert json.loads(manifest.read_text())["models"][0] == first  # the earlier entry as it was
    monkeypatch.setenv("FCBV_HOME", str(tmp_path / "home"))
    assert zoo.onnx_folder("tiny", manifest) == tmp_path / "home" / "models" / "tiny" / "2"  # the newest by default
    assert zoo.onnx_folder("tiny", manifest, version="1") == tmp_path / "home" / "models" / "tiny" / "1"
    again = ship.add_model(checkpoint, "tiny", config, results, manifest=manifest, version="1")  # re-ship v1 in place
    assert zoo.versions("tiny", manifest) == ["2", "1"] and again["version"] == "1"
    assert ship.next_version(["2", "1", "beta"]) == "3" and ship.next_version(["beta"]) == "1"


def test_a_failed_zoo_add_leaves_the_manifest_and_files_as_they_were(shipped, monkeypatch) -> None:
    checkpoint, config, results, manifest, _ = shipped
    before = manifest.read_bytes()
    tree = sorted(str(p.relative_to(manifest.parent)) for p in manifest.parent.rglob("*"))

    def broken_export(*args, **kwargs):
        raise RuntimeError("export interrupted")

    import fcbv.policy.export

    monkeypatch.setattr(fcbv.policy.export, "export_onnx", broken_export)
    with pytest.raises(RuntimeError, match="export interrupted"):
        ship.add_model(checkpoint, "tiny", config, results, manifest=manifest)
    monkeypatch.undo()

    real_write = ship.atomic_write_bytes

    def write_then_fail(path, write):  # the manifest write dies half-way
        if Path(path) == manifest:
            def half(f):
                f.write(b'{"models": [')
                raise OSError("disk full")
            return real_write(path, half)
        return real_write(path, write)

    monkeypatch.setattr(ship, "atomic_write_bytes", write_then_fail)
    with pytest.raises(OSError, match="disk full"):
        ship.add_model(checkpoint, "tiny", config, results, manifest=manifest)
    assert manifest.read_bytes() == before
    assert sorted(str(p.relative_to(manifest.parent)) for p in manifest.parent.rglob("*")) == tree


def test_zoo_add_command_and_bad_input(shipped, capsys) -> None:
    from fcbv.cli import main

    checkpoint, config, results, manifest, _ = shipped
    assert main(["zoo", "list", "--manifest", str(manifest)]) == 0
    assert "tiny  v" in capsys.readouterr().out
    args = ["zoo", "add", "--ckpt", str(checkpoint), "--config", str(config), "--manifest", str(manifest)]
    assert main([*args, "--name", "Bad Name"]) == 2
    assert "zoo name 'Bad Name'" in capsys.readouterr().err
    assert main([*args, "--name", "other", "--metrics", str(results), "--method", "nope"]) == 2
    assert "no method 'nope'" in capsys.readouterr().err
    assert main([*args, "--name", "other"]) == 2  # neither --num_points nor metrics that give N
    assert "num_points" in capsys.readouterr().err
    assert main(["zoo", "add", "--ckpt", "missing.ckpt", "--name", "x", "--config", str(config), "--manifest", str(manifest)]) == 2
    assert "no such file" in capsys.readouterr().err
    assert not (manifest.parent / "other").exists()
    assert {e.name for e in zoo.list_models(manifest)} == {"tiny"}
    assert main([*args, "--name", "tiny", "--version", "7"]) == 2  # the version to write is --model_version
    assert "--version" in capsys.readouterr().err and "7" not in zoo.versions("tiny", manifest)


def test_zoo_add_refuses_a_previous_version_that_names_a_folder_outside_the_zoo(shipped) -> None:
    """A forged manifest whose entry's version is ``../../victim`` (a folder outside the zoo
    that re-shipping that version would replace) is refused before anything is written."""
    checkpoint, config, results, manifest, _ = shipped
    victim = manifest.parent.parent / "victim"
    victim.mkdir()
    (victim / "keep.txt").write_text("mine")
    forged = manifest.parent / "forged.json"
    data = json.loads(manifest.read_text())
    data["models"][0]["version"] = "../../victim"
    forged.write_text(json.dumps(data))
    with pytest.raises(zoo.ZooError, match="version '../../victim' is not a plain file or folder name"):
        ship.add_model(checkpoint, "tiny", config, results, manifest=forged, version="9")
    assert (victim / "keep.txt").read_text() == "mine" and json.loads(forged.read_text()) == data
