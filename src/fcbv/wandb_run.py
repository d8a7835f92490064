"""Whether and how fcbv's commands log to W&B: the one place that reads ``WANDB_MODE``.

``WANDB_MODE`` unset or ``offline`` (the default): an offline run on disk, which ``wandb sync
FOLDER/wandb/offline-run-*`` uploads later; ``online``: logged live; ``disabled``, or wandb not
installed: nothing. ``fcbv fit`` logs through Lightning's ``WandbLogger`` (:mod:`fcbv.trainer`);
``fcbv evaluate``, ``fcbv export`` and ``fcbv zoo add`` log their results once they are
written, through :func:`log_run`, which never fails the command: a W&B error is one warning
line and the command's own files stay as they are.

Nothing here imports wandb (or torch) until a run is logged.
"""

from __future__ import annotations

import importlib.util
import os
import re
import sys
from pathlib import Path
from typing import Any, Callable

from fcbv.io import one_line

#: The W&B project every fcbv run logs to.
PROJECT = "fcbv"


def wandb_mode() -> str | None:
    """``"online"`` or ``"offline"`` (``WANDB_MODE``, offline unless it says ``online``), or
    ``None`` when ``WANDB_MODE=disabled`` or wandb is not installed: then nothing is logged."""
    mode = os.environ.get("WANDB_MODE", "offline")
    if mode == "disabled" or importlib.util.find_spec("wandb") is None:
        return None
    return "online" if mode == "online" else "offline"


def folder_name(folder: str | Path) -> str:
    """A run's name from its folder: the last part (``runs/fcbv-cpu/`` -> ``fcbv-cpu``)."""
    return os.path.basename(os.path.normpath(str(folder)))


def artifact_name(*parts: str) -> str:
    """A W&B artifact name from ``parts`` joined by ``-``: characters W&B refuses (anything
    but letters, digits, ``-``, ``_`` and ``.``) become ``-``."""
    return re.sub(r"[^A-Za-z0-9._-]", "-", "-".join(p for p in parts if p))


def log_run(what: str, log: Callable[[Any, Any], None], *, name: str, group: str, job_type: str,
            folder: str | Path | None = None) -> bool:
    """One W&B run in :data:`PROJECT` named ``name`` in group ``group``, in which ``log(wandb,
    run)`` logs (its config too, so that everything it reads is read inside the guard below);
    finished before returning. Returns whether it was logged.

    Nothing happens when :func:`wandb_mode` is ``None``. The run's files go under
    ``WANDB_DIR/wandb/`` if it is set, else ``folder/wandb/``, else (no ``folder``) wandb's
    default, the working directory's ``wandb/``. Any error of W&B (or of ``log``), and Ctrl-C while logging, is one line
    ``fcbv: warning: W&B: ...`` on stderr naming ``what``, and ``False``.
    """
    mode = wandb_mode()
    if mode is None:
        return False
    run = None
    try:
        import wandb

        root = os.environ.get("WANDB_DIR") or folder  # given explicitly: wandb reads its environment once per process
        if root is not None:
            root = Path(root)
            root.mkdir(parents=True, exist_ok=True)
        run = wandb.init(project=PROJECT, name=name, group=group, job_type=job_type, mode=mode,
                         dir=None if root is None else str(root), settings=wandb.Settings(console="off", quiet=True))
        log(wandb, run)
        run.finish()
        return True
    except (Exception, KeyboardInterrupt) as error:
        _finish_quietly(run)
        message = one_line(error) or type(error).__name__
        print(f"fcbv: warning: W&B: {what} not logged ({message}); its files are written as they are", file=sys.stderr)
        return False


def _finish_quietly(run) -> None:
    """Mark a run whose logging failed as failed, ignoring a second error."""
    if run is None:
        return
    try:
        run.finish(exit_code=1)
    except Exception:
        pass
