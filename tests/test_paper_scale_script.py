"""scripts/paper_scale.sh at tiny settings on the CPU (tests/paper_scale_tiny stacked after each
paper-scale config): its stages skip what is done, a fit killed mid-way resumes from its
last.ckpt, and a state saved at the kill continues on a fresh machine where the data are made
again, run in the background and followed with ``poll``.

The stages run are features (skipped: the test's F_feat is put in its place), data (the oracle's
transitions, 4 here) and fit (round 1's FCBV-Net, 3 epochs). Every ``fcbv`` command the script
runs is recorded by a wrapper, so "did no work" is asserted as "ran no command", besides the
epochs that ``fakes.DieAtEpoch`` logs and the files' modification times."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from fcbv.config import REPO_ROOT
from fcbv.data.shards import FIELDS, read_shards

SCRIPT = REPO_ROOT / "scripts" / "paper_scale.sh"
OVERLAY = REPO_ROOT / "tests" / "paper_scale_tiny"
LAST = Path("runs/fcbv-paper-oracle/checkpoints/last.ckpt")
ORACLE = Path("data/paper/oracle")

#: About 65-75 s of wall time on a shared 2-core CPU (about 40 s of CPU time): over a minute, so slow.
pytestmark = pytest.mark.slow


def paper_scale(cwd: Path, *args: str, die_at: int | None = None, **env: str) -> subprocess.CompletedProcess:
    """``bash scripts/paper_scale.sh ARGS`` in ``cwd`` at tiny settings; each ``fcbv`` command it
    runs is appended to ``cwd/fcbv-calls``, each epoch its fits start to ``cwd/epochs``."""
    wrapper = cwd / "fcbv-wrapper.sh"
    wrapper.write_text(f'#!/bin/sh\necho "$*" >> "$FCBV_CALLS"\nexec {sys.executable} -m fcbv "$@"\n')
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IXUSR)
    environment = {
        **os.environ, "PYTHONPATH": os.pathsep.join([str(REPO_ROOT / "tests"), str(REPO_ROOT / "src")]),
        "OMP_NUM_THREADS": "1", "WANDB_MODE": "disabled", "DEVICE": "cpu", "FCBV": str(wrapper), "PYTHON": sys.executable,
        "OVERLAY": str(OVERLAY), "STAGES": "features data fit", "FIT_ARGS": "--trainer.callbacks+=fakes.DieAtEpoch",
        "FCBV_CALLS": str(cwd / "fcbv-calls"), "FCBV_TEST_EPOCHS": str(cwd / "epochs"), **env,
    }
    environment.pop("FCBV_TEST_DIE_AT", None)
    if die_at is not None:
        environment["FCBV_TEST_DIE_AT"] = str(die_at)
    return subprocess.run(["bash", str(SCRIPT), *args], cwd=cwd, env=environment, capture_output=True, text=True, timeout=300)


def lines(path: Path) -> list[str]:
    return path.read_text().split() if path.exists() else []


def calls(cwd: Path) -> list[str]:
    return (cwd / "fcbv-calls").read_text().splitlines() if (cwd / "fcbv-calls").exists() else []


def checkpoint(path: Path) -> dict:
    return torch.load(path, map_location="cpu", weights_only=False)


def modification_times(cwd: Path) -> dict[str, int]:
    return {p.relative_to(cwd).as_posix(): p.stat().st_mtime_ns for p in sorted((cwd / "runs").rglob("*")) + sorted((cwd / "data").rglob("*"))
            if p.is_file()}


@pytest.fixture(scope="module")
def killed(tmp_path_factory, features_file: Path) -> Path:
    """A campaign folder whose first run collected the oracle's data and was killed (SIGKILL)
    as its fit began epoch 1, after epoch 0's last.ckpt was written."""
    cwd = tmp_path_factory.mktemp("killed")
    (cwd / "runs").mkdir()
    shutil.copyfile(features_file, cwd / "runs" / "f_feat.pt")
    run = paper_scale(cwd, die_at=1)
    assert run.returncode != 0, run.stdout[-3000:] + run.stderr[-3000:]
    return cwd


def test_stages_skip_completed_work_and_a_killed_fit_resumes_from_its_last_checkpoint(killed: Path, tmp_path: Path) -> None:
    cwd = tmp_path / "campaign"
    shutil.copytree(killed, cwd)
    log = (cwd / "runs/paper/stages.log").read_text()
    assert "features skipped (runs/f_feat.pt)" in log and "data/paper/oracle: made (data/paper/oracle: 4 transitions" in log
    assert "fcbv-paper-oracle starts" in log and "fcbv-paper-oracle failed (exit 137" in log
    assert lines(cwd / "epochs") == ["0", "1"]  # killed as epoch 1 began
    first = checkpoint(cwd / LAST)
    assert first["epoch"] == 0 and first["global_step"] > 0 and not (cwd / "runs/fcbv-paper-oracle/done").exists()
    assert [c.split()[0] for c in calls(cwd)] == ["collect", "data", "fit"]

    # run again: the data are not collected again, the fit continues at epoch 1 and finishes
    resumed = paper_scale(cwd)
    assert resumed.returncode == 0, resumed.stdout[-3000:] + resumed.stderr[-3000:]
    assert "data skipped (made here)" in resumed.stdout
    assert f"fcbv-paper-oracle resumes from {LAST}" in resumed.stdout and "fcbv-paper-oracle done" in resumed.stdout
    ran = calls(cwd)[3:]  # one command: the fit, resumed
    assert len(ran) == 1 and ran[0].startswith("fit ") and ran[0].endswith(f"--ckpt_path {LAST}"), ran
    assert lines(cwd / "epochs") == ["0", "1", "1", "2"]  # the resumed process ran only the epochs left
    final = checkpoint(cwd / LAST)
    assert final["epoch"] == 2 and final["global_step"] == 3 * first["global_step"]
    assert (cwd / "runs/fcbv-paper-oracle/done").exists()

    # and again: every stage is skipped, no command runs, no file changes
    before = modification_times(cwd)
    start = time.monotonic()
    again = paper_scale(cwd)
    elapsed = time.monotonic() - start
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    for line in ("features skipped (runs/f_feat.pt)", "data skipped (made here)", "fit skipped (done)"):
        assert line in again.stdout
    assert len(calls(cwd)) == 4 and lines(cwd / "epochs") == ["0", "1", "1", "2"]
    after = modification_times(cwd)
    assert {k: v for k, v in after.items() if k != "runs/paper/stages.log"} == {k: v for k, v in before.items() if k != "runs/paper/stages.log"}
    assert elapsed < 10, f"a run with nothing to do took {elapsed:.1f} s"


def test_a_state_saved_at_the_kill_resumes_on_a_fresh_machine_in_the_background(killed: Path, tmp_path: Path,
                                                                               features_file: Path) -> None:
    window = tmp_path / "window-1"
    shutil.copytree(killed, window)
    carry = tmp_path / "carry"
    saved = paper_scale(window, "save", str(carry), CARRY_OPTIMIZER_MIB="0", CARRY_PART_MIB="0.05")
    assert saved.returncode == 0, saved.stdout[-3000:] + saved.stderr[-3000:]
    parts = sorted(carry.glob("carry.tar.*"))
    assert len(parts) >= 2 and all(p.stat().st_size <= 0.05 * 2**20 for p in parts)
    manifest = json.loads((carry / "CARRY.json").read_text())
    entries = {e["path"]: e for e in manifest["files"]}
    assert entries[LAST.as_posix()]["epoch"] == 0 and entries[LAST.as_posix()]["optimizer"] == "dropped"
    assert entries[LAST.as_posix()]["shared"] in manifest["shared"]  # the frozen F_feat, stored apart
    assert "runs/f_feat.pt" not in entries  # exported again from the checkpoint, which holds it

    fresh = tmp_path / "window-2"  # a fresh machine: nothing but the saved parts
    fresh.mkdir()
    started = paper_scale(fresh, "background", CARRY=str(carry))
    assert started.returncode == 0 and "started in the background" in started.stdout, started.stdout + started.stderr
    followed = paper_scale(fresh, "poll", "240", POLL_EVERY="2")
    assert followed.returncode == 0, followed.stdout[-3000:] + (fresh / "runs/paper/log").read_text()[-3000:]
    for line in ("restore: runs/f_feat.pt exported again", "features skipped (runs/f_feat.pt)", "data/paper/oracle: collecting",
                 f"fcbv-paper-oracle resumes from {LAST}", "fcbv-paper-oracle done", "the background run ended (exit 0)"):
        assert line in followed.stdout, line
    assert lines(fresh / "epochs") == ["1", "2"]  # continued at the epoch after the saved one
    final = checkpoint(fresh / LAST)
    assert final["epoch"] == 2 and final["global_step"] == 3 * checkpoint(window / LAST)["global_step"]
    assert (fresh / "runs/fcbv-paper-oracle/done").exists()

    # the data were made again, the same transitions (the CPU simulator is deterministic)
    (made, _), (original, _) = read_shards(fresh / ORACLE), read_shards(window / ORACLE)
    for key in FIELDS:
        np.testing.assert_array_equal(made[key], original[key], err_msg=key)
    # the F_feat exported again is the one the fit froze
    exported = torch.load(fresh / "runs/f_feat.pt", map_location="cpu", weights_only=True)["state_dict"]
    given = torch.load(features_file, map_location="cpu", weights_only=True)["state_dict"]
    assert exported.keys() == given.keys() and all(torch.equal(exported[k], given[k]) for k in given)
