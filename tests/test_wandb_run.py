"""W&B logging of ``fcbv evaluate``, ``fcbv export`` and ``fcbv zoo add``: what is logged (a
recording stand-in for wandb), that a real offline run is written, that ``WANDB_MODE=disabled``
or no wandb logs nothing, and that a W&B failure is one warning line that changes no file."""

from __future__ import annotations

import copy
import csv
import importlib.machinery
import json
import sys
import types
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from fcbv.eval.diagnostics import summarise_actions
from fcbv.eval.evaluate import (RESULT_COLUMNS, RESULT_FILES, EvalConfig, MethodConfig, log_evaluation, paired_results,
                                write_outputs)
from fcbv.eval.metrics import drop80, pad_trajectory, summarise
from fcbv.io import sha256_of
from fcbv.wandb_run import artifact_name, wandb_mode

#: Coverage per trial (start, then after each action) of the synthetic evaluation's methods.
TRAJECTORIES = {"Oracle": [[0.5, 0.7, 0.85], [0.4, 0.82], [0.45, 0.6, 0.78]],
                "Random": [[0.5, 0.52, 0.6], [0.4, 0.45, 0.41], [0.45, 0.5, 0.55]]}


def record(primitive: str, before: float, after: float) -> dict:
    """A hand-made action record (grippers 0.3 m apart, both holding cloth)."""
    return {"primitive": primitive, "coverage_before": before, "coverage_after": after, "dcov": after - before,
            "grasp_points": [[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]], "place_point": [0.1, 0.0, 0.0], "grasped": [3, 3]}


def synthetic_evaluation(out: Path) -> tuple[dict, EvalConfig]:
    """The results of a 3-trial, 2-action evaluation of two methods on seen and unseen garments,
    made by hand (no simulation) and written by :func:`write_outputs` as ``fcbv evaluate`` does."""
    config = EvalConfig(methods=[MethodConfig("Oracle", "oracle"), MethodConfig("Random", "random")], trials=3, max_actions=2,
                        final_actions=2, out=str(out))
    results: dict = {"config": asdict(config), "methods": {}}
    for name, trajectories in TRAJECTORIES.items():
        per: dict = {}
        for shift, condition in enumerate(config.conditions):
            runs = [[c - 0.02 * shift for c in t] for t in trajectories]
            summary = summarise(np.stack([pad_trajectory(t, config.max_actions) for t in runs]), config.threshold, config.final_actions)
            log = [[record("fling", a, b) for a, b in zip(t[:-1], t[1:])] + [record("done", t[-1], t[-1])] for t in runs]
            summary.update(redrawn_starts=0, trajectories=runs, diagnostics=summarise_actions(log), action_log=log)
            per[condition] = summary
        per["drop80"] = drop80(per["seen"]["steps80"], per["unseen"]["steps80"])
        results["methods"][name] = per
    results["paired"] = paired_results(results, config)
    write_outputs(results, config)
    return results, config


class FakeWandb(types.ModuleType):
    """A stand-in for the wandb module that records what is logged; ``fail`` names the call
    (``init``, ``log``, ``log_artifact``) that raises instead."""

    def __init__(self, fail: str | None = None) -> None:
        super().__init__("wandb")
        self.__spec__ = importlib.machinery.ModuleSpec("wandb", None)  # as importlib.util.find_spec wants of an imported module
        self.fail, self.inits, self.logged, self.artifacts, self.finished = fail, [], {}, [], []
        self.summary: dict = {}
        self.config: dict = {}
        outer = self

        class Table:
            def __init__(self, columns, data) -> None:
                self.columns, self.data = columns, data

        class Image:
            def __init__(self, path) -> None:
                self.path = path

        class Artifact:
            def __init__(self, name, type, metadata=None) -> None:
                self.name, self.type, self.metadata, self.files = name, type, metadata, []

            def add_file(self, path) -> None:
                self.files.append(Path(path))

            def add_dir(self, path) -> None:
                self.files += sorted(p for p in Path(path).iterdir() if p.is_file())

        class Run:
            summary, config = outer.summary, outer.config

            def log(self, data) -> None:
                outer._maybe_fail("log")
                outer.logged.update(data)

            def log_artifact(self, artifact) -> None:
                outer._maybe_fail("log_artifact")
                outer.artifacts.append(artifact)

            def finish(self, exit_code: int = 0) -> None:
                outer.finished.append(exit_code)

        self.Table, self.Image, self.Artifact, self.Run = Table, Image, Artifact, Run

    def _maybe_fail(self, call: str) -> None:
        if self.fail == call:
            raise RuntimeError(f"{call} failed\nin two lines")

    def Settings(self, **settings) -> dict:  # noqa: N802 (wandb's name)
        return settings

    def init(self, **kwargs):
        self._maybe_fail("init")
        self.inits.append(kwargs)
        return self.Run()


@pytest.fixture
def fake_wandb(monkeypatch) -> FakeWandb:
    fake = FakeWandb()
    monkeypatch.setitem(sys.modules, "wandb", fake)
    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.delenv("WANDB_DIR", raising=False)
    return fake


@pytest.fixture
def real_offline_wandb(tmp_path: Path, monkeypatch) -> Path:
    """Real wandb, offline, its settings, cache and staged artifacts under ``tmp_path``."""
    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.delenv("WANDB_DIR", raising=False)
    for variable, folder in (("WANDB_DATA_DIR", "data"), ("WANDB_CACHE_DIR", "cache"), ("WANDB_CONFIG_DIR", "config"),
                             ("WANDB_ARTIFACT_DIR", "artifacts")):
        monkeypatch.setenv(variable, str(tmp_path / "wandb-home" / folder))
    monkeypatch.setenv("WANDB_SILENT", "true")
    return tmp_path


def file_bytes(folder: Path) -> dict[str, bytes]:
    return {name: (folder / name).read_bytes() for name in RESULT_FILES}


@pytest.mark.parametrize("mode, expected", [(None, "offline"), ("offline", "offline"), ("online", "online"), ("disabled", None)])
def test_wandb_mode_is_offline_unless_told(mode: str | None, expected: str | None, monkeypatch) -> None:
    if mode is None:
        monkeypatch.delenv("WANDB_MODE", raising=False)
    else:
        monkeypatch.setenv("WANDB_MODE", mode)
    assert wandb_mode() == expected
    monkeypatch.setitem(sys.modules, "wandb", None)  # as an install without wandb
    assert wandb_mode() is None
    assert artifact_name("evaluation", "runs/eval cpu") == "evaluation-runs-eval-cpu"


def test_an_evaluation_logs_its_tables_figure_metrics_and_files(tmp_path: Path, fake_wandb: FakeWandb) -> None:
    """Run name, group, job type and config; the results table holds results.csv's rows, the
    paired table results.json's paired differences, the diagnostics table diagnostics.md's
    rows; coverage.png is the image; the five files are one ``evaluation`` artifact; neither
    the results nor the files change."""
    results, config = synthetic_evaluation(tmp_path / "eval-synthetic")
    out = Path(config.out)
    before, kept = file_bytes(out), copy.deepcopy(results)
    assert log_evaluation(results, config) is True

    (init,) = fake_wandb.inits
    assert (init["name"], init["group"], init["job_type"], init["mode"], init["project"]) == ("eval-synthetic", "evaluate", "evaluate", "offline", "fcbv")
    assert init["dir"] == str(out) and fake_wandb.config == json.loads(json.dumps(results["config"]))
    logged = fake_wandb.logged
    assert set(logged) == {"results", "paired", "diagnostics", "coverage"}

    table = logged["results"]
    assert table.columns == list(RESULT_COLUMNS)
    csv_rows = list(csv.reader((out / "results.csv").read_text().splitlines()))
    assert csv_rows[0] == table.columns and len(table.data) == 4
    assert [["" if v is None else str(v) for v in row] for row in table.data] == csv_rows[1:]

    paired = {(r[0], r[1], r[2]): dict(zip(logged["paired"].columns, r)) for r in logged["paired"].data}
    assert set(paired) == {("Random", "seen", "Oracle"), ("Random", "unseen", "Oracle")}
    expected = results["paired"]["Random"]["unseen"]["Oracle"]
    row = paired[("Random", "unseen", "Oracle")]
    assert row["final_cov_h5_mean"] == expected["final_cov_h5"]["mean"] and row["steps80_t"] == expected["steps80"]["t"]
    assert row["trials"] == 3 and row["final_cov_h5_above"] == expected["final_cov_h5"]["above"]

    diagnostics = (out / "diagnostics.md").read_text()
    assert len(logged["diagnostics"].data) == 4 and logged["diagnostics"].columns[:3] == ["method", "condition", "actions"]
    assert all("| " + " | ".join(r) + " |" in diagnostics for r in logged["diagnostics"].data)
    assert Path(logged["coverage"].path) == out / "coverage.png"

    oracle = results["methods"]["Oracle"]
    assert fake_wandb.summary["Oracle/seen/final_cov_h5"] == oracle["seen"]["final_cov_h5"]
    assert fake_wandb.summary["Oracle/drop80"] == oracle["drop80"] and "Oracle/seen/drop80" not in fake_wandb.summary

    (artifact,) = fake_wandb.artifacts
    assert (artifact.name, artifact.type) == ("evaluation-eval-synthetic", "evaluation")
    assert artifact.files == [out / name for name in RESULT_FILES]
    assert artifact.metadata["methods"] == ["Oracle", "Random"] and artifact.metadata["trials"] == 3
    assert fake_wandb.finished == [0]
    assert file_bytes(out) == before and results == kept


@pytest.mark.parametrize("fail", ["init", "log", "log_artifact"])
def test_a_wandb_failure_is_one_warning_and_changes_no_file(tmp_path: Path, fake_wandb: FakeWandb, fail: str, capsys) -> None:
    results, config = synthetic_evaluation(tmp_path / "eval")
    before, kept = file_bytes(Path(config.out)), copy.deepcopy(results)
    fake_wandb.fail = fail
    capsys.readouterr()
    assert log_evaluation(results, config) is False
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("fcbv: warning: W&B: evaluation") and f"{fail} failed in two lines" in err
    assert fake_wandb.finished == ([] if fail == "init" else [1])  # a started run is marked failed
    assert file_bytes(Path(config.out)) == before and results == kept


def test_disabled_or_missing_wandb_logs_nothing(tmp_path: Path, fake_wandb: FakeWandb, monkeypatch, capsys) -> None:
    results, config = synthetic_evaluation(tmp_path / "eval")
    monkeypatch.setenv("WANDB_MODE", "disabled")
    assert log_evaluation(results, config) is False
    assert not fake_wandb.inits
    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.setitem(sys.modules, "wandb", None)
    assert log_evaluation(results, config) is False
    assert not (Path(config.out) / "wandb").exists() and capsys.readouterr().err == ""


def test_a_real_offline_evaluation_run_is_written_under_out(real_offline_wandb: Path) -> None:
    """Real wandb, offline: one run folder under ``out/wandb/`` with the tables and the figure as
    its media and the run's name, group and artifact in its records."""
    results, config = synthetic_evaluation(real_offline_wandb / "eval-real")
    before = file_bytes(Path(config.out))
    assert log_evaluation(results, config) is True
    (run,) = (Path(config.out) / "wandb").glob("offline-run-*")
    media = {p.name.split("_")[0] for p in (run / "files" / "media").rglob("*") if p.is_file()}
    assert {"results", "paired", "diagnostics", "coverage"} <= media
    (records,) = run.glob("run-*.wandb")
    data = records.read_bytes()
    assert b"eval-real" in data and b"evaluate" in data and b"evaluation-eval-real" in data and b"max_redraws" in data
    assert file_bytes(Path(config.out)) == before


def test_disabled_wandb_writes_no_run_folder(tmp_path: Path, monkeypatch) -> None:
    results, config = synthetic_evaluation(tmp_path / "eval")
    monkeypatch.setenv("WANDB_MODE", "disabled")
    assert log_evaluation(results, config) is False
    assert not (Path(config.out) / "wandb").exists()


def fake_export(folder: Path, checkpoint: Path) -> Path:
    """An export folder's files (graphs as placeholder bytes) and a checkpoint file."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("scores.onnx", "pair_value.onnx"):
        (folder / name).write_bytes(b"onnx " + name.encode())
    (folder / "policy.json").write_text(json.dumps({"format": 1, "num_points": 100, "selection": {"min_grasp_width": 0.4},
                                                    "checkpoint": checkpoint.name}))
    checkpoint.write_bytes(b"weights")
    return folder


def test_fcbv_evaluate_export_and_zoo_add_log_their_results(tmp_path: Path, fake_wandb: FakeWandb, monkeypatch) -> None:
    """The commands' wiring (their work replaced by the synthetic results and a fake export):
    evaluate logs its run after writing; export and zoo add log their folder as a ``model``
    artifact with the source checkpoint's sha256 and the selection settings."""
    from fcbv.cli import main
    from fcbv.eval import evaluate as evaluation
    from fcbv.policy import export
    from fcbv.zoo import ship

    monkeypatch.setattr(evaluation, "evaluate", lambda config, progress=True: synthetic_evaluation(Path(config.out))[0])
    assert main(["evaluate", "--evaluate.out", str(tmp_path / "eval-cli"), "--evaluate.trials", "3"]) == 0
    assert fake_wandb.inits[-1]["name"] == "eval-cli" and fake_wandb.artifacts[-1].type == "evaluation"

    checkpoint = tmp_path / "best.ckpt"
    monkeypatch.setattr(export, "export_onnx", lambda ckpt, out, num_points, camera=None: fake_export(Path(out), Path(ckpt)))
    assert main(["export", "--ckpt", str(checkpoint), "--out", str(tmp_path / "exports" / "fcbv-small")]) == 0
    model = fake_wandb.artifacts[-1]
    assert (model.name, model.type, fake_wandb.inits[-1]["job_type"]) == ("fcbv-small", "model", "export")
    assert [p.name for p in model.files] == ["pair_value.onnx", "policy.json", "scores.onnx"]
    assert model.metadata["checkpoint_sha256"] == sha256_of(checkpoint) and model.metadata["selection"] == {"min_grasp_width": 0.4}
    assert fake_wandb.config["checkpoint_path"] == str(checkpoint)

    def add_model(ckpt, name, config, metrics, *, manifest, **_):
        fake_export(Path(manifest).parent / name / "3", Path(ckpt))
        return {"name": name, "version": "3", "metrics": {"unseen": {"final_cov_h5": 0.8}}, "files": [{"size": 5, "url": f"{name}/3/x"}]}

    monkeypatch.setattr(ship, "add_model", add_model)
    (tmp_path / "train.yaml").write_text("{}")
    assert main(["zoo", "add", "--ckpt", str(checkpoint), "--name", "fcbv-small", "--config", str(tmp_path / "train.yaml"),
                 "--num_points", "100", "--manifest", str(tmp_path / "zoo" / "manifest.json")]) == 0
    shipped = fake_wandb.artifacts[-1]
    assert (shipped.name, shipped.type, fake_wandb.inits[-1]["job_type"]) == ("fcbv-small", "model", "zoo-add")
    assert shipped.metadata["zoo"] == {"name": "fcbv-small", "version": "3", "metrics": {"unseen": {"final_cov_h5": 0.8}}}
    assert shipped.files[0].parent == tmp_path / "zoo" / "fcbv-small" / "3"


def test_a_real_offline_export_artifact(tmp_path: Path, real_offline_wandb: Path, monkeypatch) -> None:
    """Real wandb, offline, ``WANDB_DIR`` set: the model artifact's run is written there."""
    from fcbv.policy.export import log_export

    monkeypatch.setenv("WANDB_DIR", str(tmp_path / "wandb-runs"))
    folder = fake_export(tmp_path / "exports" / "fcbv-small", tmp_path / "best.ckpt")
    assert log_export(folder, tmp_path / "best.ckpt") is True
    (records,) = (tmp_path / "wandb-runs" / "wandb").glob("offline-run-*/run-*.wandb")
    data = records.read_bytes()
    assert b"fcbv-small" in data and sha256_of(tmp_path / "best.ckpt").encode() in data
    assert sorted(p.name for p in folder.iterdir()) == ["pair_value.onnx", "policy.json", "scores.onnx"]
