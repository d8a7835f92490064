"""F_feat training across machines: ``fcbv zoo add-features`` ships a pre-training stretch's
checkpoint as a features entry, and ``fcbv fit --ckpt_path zoo:NAME`` resumes the next stretch
from it on another machine (a fresh cache, the first machine's files gone), from the same
global step, epoch and optimiser state."""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict
from pathlib import Path

import lightning as L
import pytest
import torch
import yaml
from torch.utils.data import DataLoader

from fakes import SheetPairs, tiny_network, trained_checkpoint
from fcbv import zoo
from fcbv.cli import main
from fcbv.models.features import FeaturePretrainer, export_features, load_pretrainer
from fcbv.zoo import ship

NAME = "f-feat-tops"
PRETRAINER = "fcbv.models.features.FeaturePretrainer"


def pretrain_config(path: Path, epochs: int = 2) -> Path:
    """A tiny F_feat pre-training config with paths relative to the machine it runs on: it
    starts from the export ``init.pt`` (a later curriculum stage), writes ``run/`` and records
    the state each fit starts from (``fakes.RecordFitStart``)."""
    config = {
        "seed_everything": 0,
        "trainer": {
            "max_epochs": epochs, "accelerator": "cpu", "logger": False, "enable_progress_bar": False,
            "enable_model_summary": False, "default_root_dir": "run",
            "callbacks": [
                {"class_path": "lightning.pytorch.callbacks.ModelCheckpoint",
                 "init_args": {"dirpath": "run/checkpoints", "filename": "last", "enable_version_counter": False}},
                {"class_path": "fakes.RecordFitStart"},
            ],
        },
        "model": {"class_path": PRETRAINER,
                  "init_args": {"network": asdict(tiny_network()), "anchors": 16, "negatives": 8, "init_features": "init.pt"}},
        "data": {"class_path": "fakes.SheetPairsData", "init_args": {"count": 64, "items": 4, "batch_size": 2}},
    }
    path.write_text(yaml.safe_dump(config))
    return path


def empty_zoo(folder: Path) -> Path:
    folder.mkdir(parents=True)
    manifest = folder / "manifest.json"
    manifest.write_text(json.dumps({"models": []}))
    return manifest


def test_a_stretch_shipped_to_the_zoo_resumes_on_a_fresh_machine(tmp_path: Path, monkeypatch, capsys) -> None:
    config = pretrain_config(tmp_path / "pretrain.yaml", epochs=2)
    # machine A: the first stretch, one epoch of the config's two
    machine_a = tmp_path / "machine-a"
    machine_a.mkdir()
    monkeypatch.chdir(machine_a)
    torch.manual_seed(1)
    export_features(FeaturePretrainer(network=tiny_network()), machine_a / "init.pt")
    monkeypatch.setenv("FCBV_TEST_FIT_START", str(machine_a / "start.pt"))
    assert main(["fit", "--config", str(config), "--trainer.max_epochs", "1"]) == 0
    last = machine_a / "run" / "checkpoints" / "last.ckpt"
    saved = torch.load(last, map_location="cpu", weights_only=True)
    assert saved["epoch"] == 0 and saved["global_step"] == 2  # 4 pairs in batches of 2
    assert torch.load(machine_a / "start.pt", weights_only=True)["global_step"] == 0  # it started fresh

    # ship the stretch
    manifest = empty_zoo(tmp_path / "zoo")
    entry = ship.add_features(last, NAME, machine_a / "run" / "config.yaml", description="tiny test F_feat", manifest=manifest)
    folder = manifest.parent / NAME / "1"
    assert entry["kind"] == "features" and entry["version"] == "1"
    assert sorted(f["name"] for f in entry["files"]) == ["MODEL_CARD.md", "config.yaml", f"{NAME}.ckpt", f"{NAME}.pt"]
    assert (folder / f"{NAME}.ckpt").read_bytes() == last.read_bytes()  # the training checkpoint as written, nothing stripped
    for f in entry["files"]:
        assert zoo.file_entry(folder / f["name"])["sha256"] == f["sha256"] and (folder / f["name"]).stat().st_size == f["size"]
    assert entry["training"] | {"parameters": 0} == {"model_class": PRETRAINER, "checkpoint": f"{NAME}.ckpt", "export": f"{NAME}.pt",
                                                     "epoch": 0, "global_step": 2, "feature_dim": 16, "parameters": 0,
                                                     "resumed_from": None}
    logged = saved["fcbv_logged_metrics"]
    assert entry["metrics"]["val_loss"] == round(logged["val/loss"], 4) and entry["metrics"]["global_step"] == 2
    assert {"val_acc_same", "val_lcd", "epoch"} <= set(entry["metrics"])
    card = (folder / "MODEL_CARD.md").read_text()
    assert f"| `val/loss` | {logged['val/loss']:.4f} |" in card and "global step 2" in card
    assert f"--ckpt_path zoo:{NAME}@1" in card and "| resumed from | a fresh start |" in card
    assert "default" not in json.loads(manifest.read_text())  # a features entry is no policy for fcbv demo
    with pytest.raises(zoo.ZooError, match="the zoo lists no FCBV-Net models yet"):
        zoo.default_model(manifest)

    # machine B: a checkout with the manifest, the files behind a base URL, an empty cache; A is gone
    server = tmp_path / "server"
    shutil.copytree(manifest.parent, server)
    machine_b = tmp_path / "machine-b"
    (machine_b / "checkpoints").mkdir(parents=True)
    shutil.copy(manifest, machine_b / "checkpoints" / "manifest.json")
    reference = load_pretrainer(last)
    shutil.rmtree(tmp_path / "zoo")
    shutil.rmtree(machine_a)
    monkeypatch.chdir(machine_b)
    monkeypatch.setenv("FCBV_ZOO_MANIFEST", str(machine_b / "checkpoints" / "manifest.json"))
    monkeypatch.setenv("FCBV_ZOO_URL", str(server))
    monkeypatch.setenv("FCBV_HOME", str(machine_b / "cache"))
    monkeypatch.setenv("FCBV_TEST_FIT_START", str(machine_b / "start.pt"))
    capsys.readouterr()
    assert main(["fit", "--config", str(config), "--ckpt_path", f"zoo:{NAME}"]) == 0
    assert f"resuming from {NAME} v1 of the zoo" in capsys.readouterr().err
    cached = machine_b / "cache" / "models" / NAME / "1"
    assert sorted(p.name for p in cached.iterdir()) == [f"{NAME}.ckpt"]  # only what resuming needs

    start = torch.load(machine_b / "start.pt", weights_only=True)
    assert start["global_step"] == saved["global_step"] and start["epoch"] == saved["epoch"] + 1
    (restored,), (shipped,) = start["optimizer_states"], saved["optimizer_states"]
    assert restored["param_groups"] == shipped["param_groups"]
    assert len(restored["state"]) == len(shipped["state"]) == len(list(reference.parameters()))
    for key, state in shipped["state"].items():  # Adam's moments and step count, before the first new step
        assert torch.equal(restored["state"][key]["exp_avg"], state["exp_avg"])
        assert torch.equal(restored["state"][key]["exp_avg_sq"], state["exp_avg_sq"])
        assert torch.equal(restored["state"][key]["step"], state["step"])
    assert start["end"] == {"global_step": 2 * saved["global_step"], "epoch": 2}  # on to the config's max_epochs
    final = torch.load(machine_b / "run" / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)
    assert final["epoch"] == 1 and final["global_step"] == 4
    assert yaml.safe_load((machine_b / "run" / "config.yaml").read_text())["ckpt_path"] == f"zoo:{NAME}@1"  # pinned

    # the next stretch ships as v2, naming where it resumed from; a stretch that did not improve ships nothing
    machine_b_manifest = machine_b / "checkpoints" / "manifest.json"
    shutil.copytree(server / NAME, machine_b / "checkpoints" / NAME)
    before = machine_b_manifest.read_bytes()
    with pytest.raises(ship.NotImproved, match="not below"):
        ship.add_features(cached / f"{NAME}.ckpt", NAME, config, manifest=machine_b_manifest, if_improved=True)
    assert machine_b_manifest.read_bytes() == before and not (machine_b / "checkpoints" / NAME / "2").exists()
    second = ship.add_features(machine_b / "run" / "checkpoints" / "last.ckpt", NAME, machine_b / "run" / "config.yaml",
                               manifest=machine_b_manifest)
    assert second["version"] == "2" and second["training"]["resumed_from"] == f"zoo:{NAME}@1"
    assert second["training"]["global_step"] == 4 and second["metrics"]["epoch"] == 1
    assert yaml.safe_load((machine_b / "checkpoints" / NAME / "2" / "config.yaml").read_text())["ckpt_path"] is None
    assert zoo.get_entry(NAME).version == "2" and zoo.versions(NAME) == ["2", "1"]


@pytest.fixture(scope="module")
def pretrainer_checkpoint(tmp_path_factory) -> Path:
    """A FeaturePretrainer's training checkpoint after one step (Trainer.save_checkpoint: with
    optimiser and loop states)."""
    torch.manual_seed(0)
    model = FeaturePretrainer(network=tiny_network(), anchors=16, negatives=8)
    trainer = L.Trainer(max_steps=1, accelerator="cpu", logger=False, enable_checkpointing=False,
                        enable_progress_bar=False, enable_model_summary=False, limit_val_batches=0)
    trainer.fit(model, DataLoader(SheetPairs(count=64, items=2), batch_size=2))
    path = tmp_path_factory.mktemp("pre") / "last.ckpt"
    trainer.save_checkpoint(path)
    return path


@pytest.fixture()
def features_zoo(pretrainer_checkpoint: Path, tmp_path: Path, monkeypatch) -> Path:
    """A zoo holding the pre-trainer's checkpoint as ``f-feat-tops`` v1, an FCBV-Net entry and a
    features entry with an export alone, read by the commands through ``$FCBV_ZOO_MANIFEST``,
    with an empty cache."""
    config = tmp_path / "pretrain.yaml"
    config.write_text("model: {class_path: fcbv.models.features.FeaturePretrainer}\n")
    manifest = empty_zoo(tmp_path / "zoo")
    ship.add_features(pretrainer_checkpoint, NAME, config, manifest=manifest)
    data = json.loads(manifest.read_text())
    (manifest.parent / "x.bin").write_bytes(b"x")
    files = [zoo.file_entry(manifest.parent / "x.bin")]
    data["models"] += [{"name": "fcbv-tiny", "version": "1", "kind": "fcbv", "files": files},
                       {"name": "f-feat-export", "version": "1", "kind": "features", "files": files}]
    manifest.write_text(json.dumps(data))
    monkeypatch.setenv("FCBV_ZOO_MANIFEST", str(manifest))
    monkeypatch.setenv("FCBV_HOME", str(tmp_path / "cache"))
    return manifest


def test_resuming_from_the_zoo_names_what_is_wrong(features_zoo: Path, tmp_path: Path, monkeypatch, capsys) -> None:
    cache = tmp_path / "cache"
    monkeypatch.chdir(tmp_path)
    with pytest.raises(zoo.ZooError, match="no model 'nope' in the zoo; available: f-feat-tops, fcbv-tiny, f-feat-export"):
        zoo.training_checkpoint("nope")
    with pytest.raises(zoo.ZooError, match="f-feat-tops has no version '9'; versions: 1"):
        zoo.training_checkpoint(NAME, "9")
    with pytest.raises(zoo.ZooError, match="zoo:fcbv-tiny@1 is a 'fcbv' entry, not a 'features' one: .*no optimiser or loop state"):
        zoo.training_checkpoint("fcbv-tiny")
    with pytest.raises(zoo.ZooError, match="zoo:f-feat-export@1: this features entry holds no training checkpoint .*files: x.bin"):
        zoo.training_checkpoint("f-feat-export")
    with pytest.raises(zoo.ZooError, match=f"zoo:{NAME}@1 resumes a {PRETRAINER}, but the config trains a fcbv.models.fcbv_net.FCBVNet"):
        zoo.training_checkpoint(NAME, model_class="fcbv.models.fcbv_net.FCBVNet")
    for bad in ("zoo:", "zoo:f-feat-tops@"):
        with pytest.raises(zoo.ZooError, match="a zoo checkpoint is zoo:NAME or zoo:NAME@VERSION"):
            zoo.checkpoint_reference(bad)
    assert zoo.checkpoint_reference("zoo:f-feat-tops@2") == (NAME, "2") and zoo.checkpoint_reference("last") is None
    assert not cache.exists()  # nothing was fetched for any of them

    shipped = features_zoo.parent / NAME / "1" / f"{NAME}.ckpt"
    good = shipped.read_bytes()
    shipped.write_bytes(good[:-1] + bytes([good[-1] ^ 1]))  # a file that does not match its sha256
    with pytest.raises(zoo.ZooError, match=f"{NAME}/{NAME}.ckpt \\(v1\\): rejected, the download does not match the manifest"):
        zoo.training_checkpoint(NAME)
    shipped.unlink()  # a file missing where its URL points
    with pytest.raises(zoo.ZooError, match=f"{NAME}/{NAME}.ckpt \\(v1\\): download from file://.*{NAME}.ckpt failed"):
        zoo.training_checkpoint(NAME)
    assert not list(cache.rglob("*.ckpt"))
    data = json.loads(features_zoo.read_text())
    data["models"][0]["training"]["checkpoint"] = "other.ckpt"  # a manifest naming a file its entry does not list
    features_zoo.write_text(json.dumps(data))
    with pytest.raises(zoo.ZooError, match=f"{NAME} v1: no file other.ckpt in the entry \\(files: MODEL_CARD.md, config.yaml"):
        zoo.training_checkpoint(NAME)

    # through fcbv fit: one line naming the reference and the fault, exit code 2, before any training
    config = pretrain_config(tmp_path / "pretrain.yaml")
    capsys.readouterr()
    assert main(["fit", "--config", str(config), "--ckpt_path", "zoo:fcbv-tiny"]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1].startswith("fcbv fit: error: --ckpt_path zoo:fcbv-tiny: zoo:fcbv-tiny@1 is a 'fcbv' entry")
    assert main(["fit", "--config", str(config), "--ckpt_path", "zoo:nope"]) == 2
    assert "fcbv fit: error: --ckpt_path zoo:nope: no model 'nope' in the zoo" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_zoo_add_features_ships_training_checkpoints_only(features_zoo: Path, pretrainer_checkpoint: Path, features_file: Path,
                                                          tmp_path: Path, capsys) -> None:
    config = tmp_path / "pretrain.yaml"
    # the command: the two files and their sizes, the resume command; the export loads frozen, as features entries do
    assert main(["zoo", "add-features", "--ckpt", str(pretrainer_checkpoint), "--name", NAME, "--config", str(config)]) == 0
    out = capsys.readouterr().out
    assert f"{NAME} v2: 4 files" in out and f"{NAME}.ckpt" in out and f"--ckpt_path zoo:{NAME}@2" in out
    frozen, model = zoo.load(NAME), load_pretrainer(pretrainer_checkpoint).eval()
    points = torch.rand(1, 64, 3)
    torch.testing.assert_close(frozen(points), model(points))
    assert not any(p.requires_grad for p in frozen.parameters())
    assert main(["zoo", "add-features", "--ckpt", str(pretrainer_checkpoint), "--name", NAME, "--config", str(config),
                 "--if_improved", "true"]) == 2  # it ran no validation: no val/loss to compare
    assert "--if_improved: no val/loss to compare (f-feat-tops v2: None" in capsys.readouterr().err
    assert main(["zoo", "list"]) == 0 and f"{NAME}  v2" in capsys.readouterr().out

    before = features_zoo.read_bytes()
    slim = ship.slim_checkpoint(pretrainer_checkpoint, tmp_path / "slim.ckpt")  # weights and hyper-parameters only
    with pytest.raises(zoo.ZooError, match="slim.ckpt: no training state to resume from \\(missing optimizer_states, lr_schedulers, loops\\)"):
        ship.add_features(slim, NAME, config, manifest=features_zoo)
    _, fcbv_checkpoint = trained_checkpoint(features_file, tmp_path / "fcbv.ckpt")
    with pytest.raises(zoo.ZooError, match="fcbv.ckpt: a checkpoint of .*, not of the F_feat pre-trainer"):
        ship.add_features(fcbv_checkpoint, NAME, config, manifest=features_zoo)
    with pytest.raises(zoo.ZooError, match="'fcbv-tiny' names 'fcbv' entries in the zoo, not 'features' ones"):
        ship.add_features(pretrainer_checkpoint, "fcbv-tiny", config, manifest=features_zoo)
    with pytest.raises(zoo.ZooError, match=f"'{NAME}' names 'features' entries in the zoo, not 'fcbv' ones"):
        ship.add_model(fcbv_checkpoint, NAME, config, num_points=100, manifest=features_zoo)
    with pytest.raises(zoo.ZooError, match="checkpoint .*none.ckpt: no such file"):
        ship.add_features(tmp_path / "none.ckpt", NAME, config, manifest=features_zoo)
    assert features_zoo.read_bytes() == before


def test_fcbv_net_and_ugm_load_their_f_feat_by_zoo_name(features_zoo: Path, tmp_path: Path) -> None:
    """``features: zoo:f-feat-tops`` fetches the entry's export alone (verified, into the cache)
    and gives the same frozen F_feat as the shipped file; wrong entries are named."""
    from fakes import tiny_net
    from fcbv.eval.evaluate import MethodConfig, check_method_files
    from fcbv.io import sha256_of
    from fcbv.models.fcbv_net import FCBVNet
    from fcbv.models.features import load_frozen_features
    from fcbv.policy.ugm import UGMPolicyTransfer
    from fcbv.zoo.hub import features_fingerprint

    shipped_file = features_zoo.parent / NAME / "1" / f"{NAME}.pt"
    shipped = load_frozen_features(shipped_file).state_dict()
    for reference in (f"zoo:{NAME}", f"zoo:{NAME}@1"):
        by_name = load_frozen_features(reference).state_dict()
        assert by_name.keys() == shipped.keys() and all(torch.equal(by_name[k], shipped[k]) for k in shipped)
    cached = sorted(p.name for p in (tmp_path / "cache").rglob("*") if p.is_file())
    assert cached == [f"{NAME}.pt"]  # the export alone, not the training checkpoint
    model = FCBVNet(f"zoo:{NAME}", net=tiny_net())
    assert all(torch.equal(v, shipped[k]) for k, v in model.features.state_dict().items())
    ugm = UGMPolicyTransfer(f"zoo:{NAME}")
    assert all(torch.equal(v, shipped[k]) for k, v in ugm.features.state_dict().items())
    assert features_fingerprint(f"zoo:{NAME}") == {"path": f"zoo:{NAME}@1", "sha256": sha256_of(shipped_file)}
    check_method_files([MethodConfig("UGM", "ugm", features=f"zoo:{NAME}")])  # a zoo reference is no missing file
    with pytest.raises(zoo.ZooError, match="fcbv-tiny v1 is a 'fcbv' entry, not a 'features' one"):
        load_frozen_features("zoo:fcbv-tiny")
    with pytest.raises(zoo.ZooError, match=r"f-feat-export v1: no F_feat export \(.pt\) among x.bin"):
        load_frozen_features("zoo:f-feat-export")
    with pytest.raises(zoo.ZooError, match="no model 'nope' in the zoo"):
        FCBVNet("zoo:nope", net=tiny_net())


def test_fcbv_fit_names_a_bad_f_feat_setting_before_building_the_model(features_zoo: Path, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    config = pretrain_config(tmp_path / "pretrain.yaml")  # init_features: init.pt, which is not there
    assert main(["fit", "--config", str(config)]) == 2
    assert "fcbv fit: error: --model.init_args.init_features init.pt: no such F_feat export" in capsys.readouterr().err
    assert main(["fit", "--config", str(config), "--model.init_args.init_features", "zoo:fcbv-tiny"]) == 2
    assert ("fcbv fit: error: --model.init_args.init_features zoo:fcbv-tiny: fcbv-tiny v1 is a 'fcbv' entry, not a 'features' one"
            in capsys.readouterr().err)
    assert not (tmp_path / "run").exists()
    # a zoo entry's export is a valid start: the stretch trains
    monkeypatch.setenv("FCBV_TEST_FIT_START", str(tmp_path / "start.pt"))
    assert main(["fit", "--config", str(config), "--model.init_args.init_features", f"zoo:{NAME}", "--trainer.max_epochs", "1"]) == 0
    assert (tmp_path / "run" / "checkpoints" / "last.ckpt").is_file()
