"""``fcbv fit | validate | test | predict``: Lightning's CLI over fcbv's LightningModules and the
one DataModule.

A config names its model and data by ``class_path`` (``fcbv.models.features.FeaturePretrainer``,
``fcbv.models.fcbv_net.FCBVNet``, the baselines; ``fcbv.data.datamodule.GarmentDataModule``),
and everything else is Lightning's own: ``--print_config``, ``--ckpt_path last`` to resume,
``--trainer.devices 4 --trainer.strategy ddp`` to scale out.

``--ckpt_path zoo:NAME`` (or ``zoo:NAME@VERSION``) resumes from a zoo entry's training
checkpoint (``fcbv zoo add-features``), downloaded and verified into the zoo's cache first
(:func:`fcbv.zoo.training_checkpoint`; ``$FCBV_ZOO_MANIFEST``, ``$FCBV_ZOO_URL``,
``$FCBV_HOME`` and ``$FCBV_OFFLINE`` say which zoo and cache): the run goes on from its global
step, epoch, optimiser and loop states, as from a local ``last.ckpt``. The run's saved config
records the pinned reference (``zoo:NAME@VERSION``) rather than the cache path.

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


def resolve_zoo_checkpoint(ckpt_path, model_class: str | None) -> tuple[str, str] | None:
    """``(pinned reference zoo:NAME@VERSION, local path)`` of a ``zoo:`` ``--ckpt_path``, the
    checkpoint downloaded and verified (:func:`fcbv.zoo.training_checkpoint`); ``None`` for any
    other value. A bad reference raises :class:`fcbv.zoo.ZooError` naming what is wrong."""
    from fcbv.zoo import CHECKPOINT_PREFIX, checkpoint_reference, training_checkpoint

    reference = checkpoint_reference(ckpt_path)
    if reference is None:
        return None
    entry, path = training_checkpoint(*reference, model_class=model_class)
    print(f"fcbv: resuming from {entry.label} of the zoo ({path}, sha256 verified)", file=sys.stderr)
    return f"{CHECKPOINT_PREFIX}{entry.name}@{entry.version}", str(path)


def _fail(subcommand: str | None, message: str) -> None:
    print(f"fcbv {subcommand}: error: {message}", file=sys.stderr)
    raise SystemExit(2)


class FcbvCLI(LightningCLI):
    """LightningCLI with fcbv's default logger; a ``--ckpt_path`` URL is refused
    (:func:`remote_checkpoint_error`) and a ``zoo:`` one is resolved
    (:func:`resolve_zoo_checkpoint`)."""

    def parse_arguments(self, parser, args) -> None:
        """Parse, then resolve a ``zoo:`` checkpoint to its local file before Lightning reads it
        (Lightning takes a local checkpoint's hyper-parameters into the model's config, as for
        any ``--ckpt_path FILE``)."""
        super().parse_arguments(parser, args)
        self._zoo_checkpoint = None
        subcommand = self.config.get("subcommand")
        if not subcommand:
            return
        config = self.config[subcommand]
        from fcbv.zoo import ZooError

        try:
            self._zoo_checkpoint = resolve_zoo_checkpoint(config.get("ckpt_path"), (config.get("model") or {}).get("class_path"))
        except ZooError as error:
            _fail(subcommand, f"--ckpt_path {config.get('ckpt_path')}: {error}")
        if self._zoo_checkpoint is not None:
            config.ckpt_path = self._zoo_checkpoint[1]

    def before_instantiate_classes(self) -> None:
        config = self.config[self.subcommand] if self.subcommand else self.config
        refused = remote_checkpoint_error(config.get("ckpt_path"))
        if refused is not None:
            _fail(self.subcommand, refused)
        if self._zoo_checkpoint is not None:
            config.ckpt_path = self._zoo_checkpoint[0]  # what the saved config records
            init_args = config.model.get("init_args") if config.get("model") else None
            if init_args is not None and init_args.get("init_features") is not None:
                # the checkpoint's weights replace the export a first stretch started from,
                # which a fresh machine need not have
                init_args.init_features = None
        self._check_feature_files(config)
        self._default_logger_dir = None
        if config.trainer.get("logger") in (None, True):
            config.trainer.logger = None
            self._default_logger_dir = config.trainer.get("default_root_dir") or RUNS_DIR

    def _check_feature_files(self, config) -> None:
        """The model's F_feat settings (``features``, ``init_features``), each a file or a
        ``zoo:NAME[@VERSION]`` features entry (fetched and verified here, once), or one line
        naming the setting and what is wrong, exit code 2, before any model is built."""
        from fcbv.zoo import ZooError, resolve_features

        init_args = config.model.get("init_args") if config.get("model") else None
        if init_args is None:
            return
        for key in ("features", "init_features"):
            value = init_args.get(key)
            if value is None or (key == "features" and init_args.get("input_features") == "xyz"):
                continue
            try:
                path = resolve_features(value)
            except ZooError as error:
                _fail(self.subcommand, f"--model.init_args.{key} {value}: {error}")
            if not path.is_file():  # a zoo reference resolves to its downloaded, verified file
                _fail(self.subcommand, f"--model.init_args.{key} {value}: no such F_feat export "
                                       f"(write one with fcbv features export, or name a zoo entry: zoo:NAME)")

    def instantiate_classes(self) -> None:
        super().instantiate_classes()
        if self._zoo_checkpoint is not None:  # the run itself reads the local file
            self.config_init[self.subcommand].ckpt_path = self._zoo_checkpoint[1]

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
