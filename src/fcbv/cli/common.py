"""What every handler of the ``fcbv`` command shares: the bad-input error that exits with code
2, the mapping of a library's known errors onto it, warnings as one line each, the device
check, and the dataclass-group arguments.

Only the standard library, jsonargparse and :mod:`fcbv.io` (whose :func:`~fcbv.io.one_line`
is the one-line form of a message) are imported here; everything a handler needs
beyond that is imported inside it, so ``fcbv --help`` and ``fcbv demo`` stay light.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from typing import Callable, Iterator, TypeVar

from jsonargparse import ArgumentParser

from fcbv.io import one_line

C = TypeVar("C")
T = TypeVar("T")


class UsageError(Exception):
    """Bad user input; the message names the fault and ``main`` exits with code 2."""


@contextmanager
def usage_errors(*errors: type[BaseException]) -> Iterator[None]:
    """Inside the block, an exception of one of ``errors`` (the library's known faults of the
    input: a missing file, a bad value, a bad dataset) becomes a :class:`UsageError` with its
    message, so the command exits 2 with one line and no traceback."""
    try:
        yield
    except errors as error:
        raise UsageError(str(error)) from None


@contextmanager
def warnings_as_lines(category: type[Warning]) -> Iterator[None]:
    """Inside the block, every warning of ``category`` (each time, not once) is one
    ``fcbv: warning: ...`` line on stderr."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("always", category)
        warnings.showwarning = lambda message, *_: print(f"fcbv: warning: {one_line(message)}", file=sys.stderr)
        yield


def check_device(device: str) -> None:
    """A :class:`UsageError` unless Warp has ``device`` (``cpu``, ``cuda:0``, ...)."""
    import warp as wp

    try:
        wp.get_device(device)
    except Exception as error:  # warp raises RuntimeError / ValueError for unknown devices
        raise UsageError(f"--device {device!r} is not available ({error})") from None


def run_job(config: C, job: Callable[[C], T], interrupted_message: Callable[[C], str], report: Callable[[T], None]) -> int:
    """The shape of a long, resumable job's command (collect, relabel, pools, evaluate): run
    ``job(config)`` on its validated ``config.device``, with bad settings and bad datasets one
    clear error line (a :class:`UsageError`), then ``report(result)``: exit code 0. Ctrl-C is
    ``interrupted_message(config)``, the line of what is stored and how to resume: exit code 130."""
    from fcbv.data.shards import ShardError

    try:
        check_device(config.device)
        with usage_errors(ShardError, ValueError, FileNotFoundError):
            result = job(config)
    except KeyboardInterrupt:
        print(interrupted_message(config), file=sys.stderr)
        return 130
    report(result)
    return 0


def class_arguments(module: str, name: str, group: str, what: str) -> Callable[[ArgumentParser], None]:
    """An ``add_arguments`` that adds dataclass ``module.name`` as group ``group`` (imported
    only when the subcommand runs)."""
    def add(parser: ArgumentParser) -> None:
        import importlib

        cls = getattr(importlib.import_module(module), name)
        parser.add_class_arguments(cls, group, help=f"{what} settings (--config FILE loads them from YAML)")

    return add


def model_version_argument(parser: ArgumentParser, help: str) -> None:
    """``--model_version``: one of a zoo name's versions."""
    parser.add_argument("--model_version", type=str | None, default=None, help=help)
