"""``fcbv fit --ckpt_path last`` continues a run that was killed (SIGKILL, no clean-up) from
its last written epoch: the resumed process runs only the epochs that were left, and its
final checkpoint holds every step."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import torch
import yaml

from fakes import camera_consistent_transitions, tiny_net
from fcbv.config import REPO_ROOT
from fcbv.data.shards import ShardWriter


def fit_config(tmp_path: Path, features: Path) -> Path:
    root = tmp_path / "data"
    ShardWriter(root).write(camera_consistent_transitions(10))
    runs = tmp_path / "runs"
    net = tiny_net(feature_dim=16)
    config = {
        "seed_everything": 0,
        "trainer": {
            "max_epochs": 3, "accelerator": "cpu", "logger": False, "enable_progress_bar": False,
            "enable_model_summary": False, "default_root_dir": str(runs),
            "callbacks": [
                {"class_path": "lightning.pytorch.callbacks.ModelCheckpoint",
                 "init_args": {"dirpath": str(runs / "checkpoints"), "filename": "last", "enable_version_counter": False}},
                {"class_path": "fakes.DieAtEpoch"},
            ],
        },
        "model": {"class_path": "fcbv.models.fcbv_net.FCBVNet",
                  "init_args": {"features": str(features), "net": {
                      "decoder": {"in_channels": net.decoder.in_channels,
                                  "set_abstractions": [vars(s) for s in net.decoder.set_abstractions],
                                  "global_mlp": None,
                                  "propagations": [vars(p) for p in net.decoder.propagations], "head": net.decoder.head},
                      "head_mlp": net.head_mlp, "primitive_mlp": net.primitive_mlp, "pair_mlp": net.pair_mlp,
                      "image_size": 192}}},
        "data": {"class_path": "fcbv.data.datamodule.GarmentDataModule",
                 "init_args": {"roots": [str(root)], "batch_size": 4, "val_fraction": 0.2}},
    }
    path = tmp_path / "fit.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


def fcbv_fit(config: Path, epochs_log: Path, *extra: str, die_at: int | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO_ROOT / "tests"), str(REPO_ROOT / "src")]),
           "FCBV_TEST_EPOCHS": str(epochs_log), "WANDB_MODE": "disabled", "OMP_NUM_THREADS": "1"}
    env.pop("FCBV_TEST_DIE_AT", None)
    if die_at is not None:
        env["FCBV_TEST_DIE_AT"] = str(die_at)
    return subprocess.run([sys.executable, "-m", "fcbv", "fit", "--config", str(config), *extra],
                          env=env, capture_output=True, text=True, timeout=600)


def test_a_killed_fit_resumes_from_its_last_epoch(tmp_path: Path, features_file: Path) -> None:
    config = fit_config(tmp_path, features_file)
    last = tmp_path / "runs" / "checkpoints" / "last.ckpt"
    killed = fcbv_fit(config, tmp_path / "first.log", die_at=2)
    assert killed.returncode == -9, killed.stderr[-2000:]
    assert (tmp_path / "first.log").read_text().split() == ["0", "1", "2"]
    written = torch.load(last, map_location="cpu", weights_only=False)
    assert written["epoch"] == 1  # epochs 0 and 1 finished; the kill came as epoch 2 began
    steps_per_epoch = written["global_step"] // 2

    resumed = fcbv_fit(config, tmp_path / "second.log", "--ckpt_path", "last")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert (tmp_path / "second.log").read_text().split() == ["2"]  # only the epoch left
    final = torch.load(last, map_location="cpu", weights_only=False)
    assert final["epoch"] == 2 and final["global_step"] == 3 * steps_per_epoch > written["global_step"]
