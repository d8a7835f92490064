"""Every training config writes two checkpoints: ``best.ckpt`` (the lowest validation loss, or
the validation error of a head fitted alone) and ``last.ckpt`` (the latest epoch, whatever its loss, the one a
resumed run continues from). Lightning >= 2.6 writes ``save_last`` only when a top-k checkpoint
is saved in the same step, so ``save_last`` alone would leave ``last.ckpt`` at the best epoch."""

from __future__ import annotations

from pathlib import Path

import lightning as L
import pytest
import torch
import yaml
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.demos.boring_classes import BoringModel

CONFIGS = sorted(p for p in (Path(__file__).parents[1] / "configs").glob("*.yaml")
                 if "ModelCheckpoint" in p.read_text())
#: What the configs' best.ckpt monitors: the validation loss or, for a head fitted alone onto a
#: trained network, that head's own validation term (coverage error, pair-value loss).
MONITORED = ("val/loss", "val/coverage_mae", "val/value")


class RisingValidationLoss(BoringModel):
    """Every monitored metric = the epoch index: the first epoch is the best, every later one worse."""

    def validation_step(self, batch, batch_idx):
        for key in MONITORED:
            self.log(key, float(self.current_epoch))
        return super().validation_step(batch, batch_idx)


def checkpoint_callbacks(config: Path, dirpath: Path) -> list[ModelCheckpoint]:
    callbacks = yaml.safe_load(config.read_text())["trainer"]["callbacks"]
    return [ModelCheckpoint(**{**c.get("init_args", {}), "dirpath": dirpath}) for c in callbacks
            if c["class_path"].endswith("ModelCheckpoint")]


def fit(callbacks: list, epochs: int, ckpt_path: Path | None = None) -> L.Trainer:
    trainer = L.Trainer(max_epochs=epochs, callbacks=callbacks, logger=False, enable_progress_bar=False,
                        enable_model_summary=False, limit_train_batches=2, limit_val_batches=1, accelerator="cpu")
    trainer.fit(RisingValidationLoss(), ckpt_path=ckpt_path)
    return trainer


def step_of(path: Path) -> int:
    return torch.load(path, map_location="cpu", weights_only=False)["global_step"]


def test_there_are_training_configs_to_check() -> None:
    assert len(CONFIGS) >= 10
    monitors = {c.get("init_args", {}).get("monitor") for p in CONFIGS for c in yaml.safe_load(p.read_text())["trainer"]["callbacks"]
                if c["class_path"].endswith("ModelCheckpoint")}
    assert monitors <= {None, *MONITORED}, monitors


@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.name)
def test_config_keeps_the_best_and_the_latest_epoch_and_resumes_from_the_latest(config: Path, tmp_path: Path) -> None:
    trainer = fit(checkpoint_callbacks(config, tmp_path), epochs=3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["best.ckpt", "last.ckpt"]
    assert step_of(tmp_path / "best.ckpt") == 2                 # epoch 0: the lowest val/loss
    assert step_of(tmp_path / "last.ckpt") == trainer.global_step == 6
    # resumed from last.ckpt (fresh callbacks, as a new `fcbv fit --ckpt_path last`), the final epoch is kept too
    trainer = fit(checkpoint_callbacks(config, tmp_path), epochs=5, ckpt_path=tmp_path / "last.ckpt")
    assert step_of(tmp_path / "last.ckpt") == trainer.global_step == 10
    assert step_of(tmp_path / "best.ckpt") == 2
