"""What a collection promises: one collector per folder, only its own files touched, a killed
run resumed to the data of an uninterrupted one, changed settings refused, bad shards collected
again, and Ctrl-C in `fcbv collect` ending with one line and exit code 130."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from conftest import COARSE_EDGE, COARSE_PRIMITIVES, InterruptedPolicy, coarse_sim_config
from fcbv.cli import main
from fcbv.data import collect as collection
from fcbv.data.collect import CollectConfig, collect
from fcbv.policy.exploration import RandomPolicy
from fcbv.data.shards import (
    FIELDS, LOCK, MANIFEST, TEMP_PREFIX, FolderLock, FolderLockedError, ShardError, ShardWarning, read_manifest,
    read_shards,
)
from fcbv.sim.camera import CameraConfig

NUM_POINTS = 300


def small_config(out: Path, **kw) -> CollectConfig:
    """Two episodes of at most two actions per batch (one shard), on coarse garments."""
    sim = coarse_sim_config(camera=CameraConfig(num_points=NUM_POINTS))
    return CollectConfig(**{"out": str(out), "policy": "random", "batch_size": 2, "max_steps": 2, "sim": sim, **kw})


def cli_args(out: Path, target: int, *extra: str) -> list[str]:
    """`fcbv collect` with the settings of :func:`small_config`."""
    return ["collect", "--collect.out", str(out), "--collect.target", str(target), "--collect.policy", "random",
            "--collect.batch_size", "2", "--collect.max_steps", "2",
            "--collect.sim.garments.edge_length", str(COARSE_EDGE), "--collect.sim.camera.num_points", str(NUM_POINTS),
            "--collect.sim.primitives.grasp_radius", str(COARSE_PRIMITIVES.grasp_radius), *extra]


def folder_state(root: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(root.iterdir())}


def assert_same_transitions(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    for key in FIELDS:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


class BlockingPolicy(RandomPolicy):
    """A random policy that waits for ``go`` on its first action (a collector mid-run)."""

    def __init__(self) -> None:
        super().__init__(seed=0)
        self.acting, self.go = threading.Event(), threading.Event()

    def act(self, observations):
        self.acting.set()
        assert self.go.wait(timeout=120)
        return super().act(observations)


# ------------------------------------------------------------------ one collector per folder
def test_a_second_collector_on_a_folder_being_collected_is_refused(tmp_path: Path, capsys) -> None:
    out = tmp_path / "ds"
    first = BlockingPolicy()
    errors: list[BaseException] = []

    def run_first() -> None:
        try:
            collect(small_config(out, target=4), policy=first, progress=False)
        except BaseException as error:  # reported by the assertion below
            errors.append(error)

    thread = threading.Thread(target=run_first)
    thread.start()
    try:
        assert first.acting.wait(timeout=120)
        with pytest.raises(FolderLockedError, match=rf"{out} is being written by another process \(pid {os.getpid()} on "):
            collect(small_config(out, target=8), progress=False)
        assert main(cli_args(out, 8)) == 2
        message = capsys.readouterr().err
        assert str(out) in message and f"pid {os.getpid()} on {socket.gethostname()}" in message
    finally:
        first.go.set()
        thread.join(timeout=300)
    assert not errors
    data, bad = read_shards(out)
    assert bad == [] and len(data["reward"]) == 4 == read_manifest(out)["count"]
    assert not (out / LOCK).exists()


def test_a_lock_held_by_another_process_refuses_the_collector_before_it_writes(tmp_path: Path, capsys) -> None:
    out = tmp_path / "ds"
    with FolderLock(out):
        assert main(cli_args(out, 4)) == 2
    assert "is being written by another process" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == []


def test_a_stale_lock_is_taken_over_with_a_warning_and_one_from_another_host_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (out / LOCK).write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname(), "started": "earlier"}))
    with pytest.warns(ShardWarning, match=rf"took over the lock left by pid {dead.pid} on {socket.gethostname()}"):
        collect(small_config(out, target=0), progress=False)
    assert (out / MANIFEST).exists() and not (out / LOCK).exists()

    (out / LOCK).write_text(json.dumps({"pid": 1, "host": "another-machine", "started": "earlier"}))
    with pytest.raises(FolderLockedError, match=rf"pid 1 on another-machine.*remove {out / LOCK}"):
        collect(small_config(out, target=0), progress=False)


# ------------------------------------------------------------------ only its own files
def test_a_folder_of_other_files_without_a_manifest_is_refused_and_left_as_it_was(tmp_path: Path, capsys) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "shard-00099.npz").write_bytes(b"my own shard")
    (out / ".notes.tmp").write_bytes(b"my notes")
    before = folder_state(out)
    assert main(cli_args(out, 4)) == 2
    message = capsys.readouterr().err
    assert f"{out}: holds files that no fcbv writer wrote (.notes.tmp, shard-00099.npz)" in message
    assert folder_state(out) == before


def test_a_resumed_collection_touches_only_its_own_shards_and_temporaries(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    collect(small_config(out, target=4), progress=False)
    foreign = {"shard-00001.npz": b"a user's shard, named as the next one", "shard-00099.npz": b"another",
               ".notes.tmp": b"notes", ".shard-00001.npz.abc123.tmp": b"someone's temporary"}
    for name, blob in foreign.items():
        (out / name).write_bytes(blob)
    (out / f"{TEMP_PREFIX}shard-00001.npz.x1y2z3.tmp").write_bytes(b"half written by a killed collector")
    writer = collect(small_config(out, target=8), progress=False)
    assert [s.name for s in writer.shards] == ["shard-00000.npz", "shard-00002.npz"]
    assert {name: (out / name).read_bytes() for name in foreign} == foreign
    assert not list(out.glob(f"{TEMP_PREFIX}*"))
    data, bad = read_shards(out)
    assert bad == [] and len(data["reward"]) == 8


# ------------------------------------------------------------------ resuming
@pytest.mark.parametrize(("policy", "resume_workers"), [("random", 1), ("mixture", 2)])
@pytest.mark.timeout(600)
def test_a_collection_killed_after_its_first_shard_resumes_to_the_uninterrupted_data(
    tmp_path: Path, policy: str, resume_workers: int,
) -> None:
    """Folder A is collected in one run; folder B to A's first shard only, then (with
    ``resume_workers`` processes) to the full target: every array of every transition agrees."""
    settings = dict(policy=policy, epsilon=0.5, target=7)
    whole = collect(small_config(tmp_path / "A", **settings), progress=False)
    assert len(whole.shards) == 2
    first = whole.shards[0].count
    part = collect(small_config(tmp_path / "B", **{**settings, "target": first}), progress=False)
    assert [s.episodes for s in part.shards] == [whole.shards[0].episodes]
    resumed = collect(small_config(tmp_path / "B", **settings, workers=resume_workers), progress=False)
    assert [s.episodes for s in resumed.shards] == [s.episodes for s in whole.shards]
    a, b = read_shards(whole.root)[0], read_shards(resumed.root)[0]
    assert len(a["reward"]) == 7
    assert_same_transitions(a, b)


def test_resuming_with_other_settings_is_refused_naming_each_difference(tmp_path: Path, capsys) -> None:
    out = tmp_path / "ds"
    collect(small_config(out, target=0), progress=False)
    other_camera = coarse_sim_config(camera=CameraConfig(num_points=NUM_POINTS + 1))
    with pytest.raises(ShardError, match=rf"sim.camera.num_points: {NUM_POINTS} stored, {NUM_POINTS + 1} now"):
        collect(small_config(out, target=0, sim=other_camera), progress=False)
    assert main(cli_args(out, 0, "--collect.max_steps", "3", "--collect.seed", "5")) == 2
    message = capsys.readouterr().err
    assert "max_steps: 2 stored, 3 now" in message and "seed: 0 stored, 5 now" in message
    assert "written with other settings" in message and str(out / MANIFEST) in message
    collect(small_config(out, target=0, batch_size=3), progress=False)  # how episodes run, not what they hold: accepted


def test_a_missing_or_changed_shard_is_reported_and_its_episodes_collected_again(tmp_path: Path, capsys) -> None:
    out = tmp_path / "ds"
    assert main(cli_args(out, 8)) == 0
    reference = read_shards(out)[0]
    changed = out / "shard-00000.npz"
    blob = bytearray(changed.read_bytes())
    blob[len(blob) // 2] ^= 0xFF
    changed.write_bytes(bytes(blob))
    (out / "shard-00001.npz").unlink()
    capsys.readouterr()
    assert main(cli_args(out, 8)) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if line.startswith("fcbv: warning:")]
    assert len(warnings) == 2
    assert f"{out / 'shard-00000.npz'}: corrupted or changed" in warnings[0] and "episodes 0-1" in warnings[0]
    assert f"{out / 'shard-00001.npz'}: missing" in warnings[1] and "episodes 2-3" in warnings[1]
    data, bad = read_shards(out)
    assert bad == []
    assert_same_transitions(data, reference)


# ------------------------------------------------------------------ Ctrl-C
def test_ctrl_c_in_fcbv_collect_says_what_is_stored_and_exits_130(tmp_path: Path, monkeypatch, capsys) -> None:
    out = tmp_path / "ds"
    monkeypatch.setattr(collection, "make_policy", lambda config: InterruptedPolicy(interrupt_at=3))  # in batch 2
    assert main(cli_args(out, 8)) == 130
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert lines == [f"fcbv collect: interrupted; {out} holds 4 transitions of 2 episodes (target 8); "
                     "run the same command again to resume"]
    assert "Traceback" not in captured.out + captured.err
    data, bad = read_shards(out)
    assert bad == [] and len(data["reward"]) == 4 == read_manifest(out)["count"]
    assert not (out / LOCK).exists()
    monkeypatch.undo()
    assert main(cli_args(out, 8)) == 0
    assert read_manifest(out)["count"] == 8
