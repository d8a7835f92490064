"""``fcbv fit | validate | test | predict``: Lightning's CLI over fcbv's LightningModules and the
one DataModule.

A config names its model and data by ``class_path`` (``fcbv.models.features.FeaturePretrainer``,
``fcbv.models.fcbv_net.FCBVNet``, the baselines; ``fcbv.data.datamodule.GarmentDataModule``),
and everything else is Lightning's own: ``--print_config``, ``--ckpt_path last`` to resume,
``--trainer.devices 4 --trainer.strategy ddp`` to scale out.

Logging: unless the config names a logger, a run logs to W&B in offline mode (``WANDB_MODE=online``
logs live, ``wandb sync`` uploads an offline run later, ``WANDB_MODE=disabled`` or no wandb
installed leaves it out) and always to ``metrics.csv`` under ``default_root_dir/csv/``. The W&B
run is named after the run folder (``default_root_dir``'s last part, e.g. ``fcbv-cpu``), grouped
by the model class, and holds the resolved config.
"""

from __future__ import annotations

import os
import sys
from typing import Sequence

import lightning as L
import yaml
from lightning.pytorch.cli import LightningCLI

from fcbv.wandb_run import PROJECT, folder_name, wandb_mode

#: Where runs, logs and checkpoints go unless the config says otherwise.
RUNS_DIR = "runs"


def default_loggers(save_dir: str = RUNS_DIR, name: str | None = None, group: str | None = None) -> list:
    """W&B (offline unless ``WANDB_MODE=online``; none when ``WANDB_MODE=disabled`` or wandb is
    not installed: :func:`fcbv.wandb_run.wandb_mode`) named ``name`` in group ``group``, and a
    CSV log under ``save_dir/csv``."""
    from lightning.pytorch.loggers import CSVLogger

    loggers = []
    mode = wandb_mode()
    if mode is not None:
        from lightning.pytorch.loggers import WandbLogger

        os.makedirs(save_dir, exist_ok=True)
        loggers.append(WandbLogger(project=PROJECT, name=name, group=group, save_dir=save_dir, offline=mode == "offline"))
    loggers.append(CSVLogger(save_dir, name="csv", version=""))
    return loggers


def run_name(default_root_dir: str | None) -> str:
    """A run's name: the last part of its folder (``runs/fcbv-cpu`` -> ``fcbv-cpu``)."""
    return folder_name(default_root_dir or RUNS_DIR)


def remote_checkpoint_error(ckpt_path) -> str | None:
    """Why ``ckpt_path`` is refused, or ``None``: Lightning reads an ``http(s)://`` checkpoint
    with ``weights_only=False`` (unpickling it can run code it carries) and keeps it in torch
    hub's cache under its file name; other URL schemes would reach the network at run time. Local
    files (and ``file://``) are read with ``weights_only=True``."""
    if not isinstance(ckpt_path, str) or "://" not in ckpt_path or ckpt_path.startswith("file://"):
        return None
    return (f"--ckpt_path {ckpt_path}: a checkpoint from a URL is refused (Lightning would unpickle it with "
            f"weights_only=False, which can run code it carries); download it and pass the local file, which is "
            f"read with weights_only=True")


class FcbvCLI(LightningCLI):
    """LightningCLI with fcbv's default logger; a ``--ckpt_path`` URL is refused
    (:func:`remote_checkpoint_error`)."""

    def before_instantiate_classes(self) -> None:
        config = self.config[self.subcommand] if self.subcommand else self.config
        refused = remote_checkpoint_error(config.get("ckpt_path"))
        if refused is not None:
            print(f"fcbv {self.subcommand}: error: {refused}", file=sys.stderr)
            raise SystemExit(2)
        self._default_logger_dir = None
        if config.trainer.get("logger") in (None, True):
            config.trainer.logger = None
            self._default_logger_dir = config.trainer.get("default_root_dir") or RUNS_DIR

    def instantiate_trainer(self, **kwargs):
        if self._default_logger_dir is not None:
            kwargs["logger"] = default_loggers(self._default_logger_dir, name=run_name(self._default_logger_dir),
                                               group=type(self.model).__name__)
        trainer = super().instantiate_trainer(**kwargs)
        if self._default_logger_dir is not None and trainer.is_global_zero:
            self._log_resolved_config(trainer)
        return trainer

    def _log_resolved_config(self, trainer: L.Trainer) -> None:
        """The resolved config (every default filled in, as ``--print_config`` shows it) into
        the W&B run's config."""
        from lightning.pytorch.loggers import WandbLogger

        for logger in trainer.loggers:
            if isinstance(logger, WandbLogger):
                resolved = yaml.safe_load(self.parser.dump(self.config, skip_none=False, skip_check=True))
                resolved = resolved.get(self.subcommand, resolved) if self.subcommand else resolved
                logger.experiment.config.update({"fcbv_config": resolved}, allow_val_change=True)


def run(args: Sequence[str]) -> int:
    """Run a Lightning subcommand; returns the exit code."""
    try:
        FcbvCLI(
            L.LightningModule, L.LightningDataModule, subclass_mode_model=True, subclass_mode_data=True,
            args=None if list(args) == sys.argv[1:] else list(args), save_config_kwargs={"overwrite": True}, parser_kwargs={"prog": "fcbv"},
        )
    except SystemExit as exit_:
        return exit_.code if isinstance(exit_.code, int) else 0 if exit_.code is None else 2
    return 0
