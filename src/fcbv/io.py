"""Files written whole or not at all: a temporary file beside the target, flushed to disk, then
an atomic rename; files get the permissions a plain ``open`` would give them. And their sha256,
and an error message as the one line that goes into another message or onto stderr."""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, BinaryIO, Callable, Mapping


def sha256_of(path: Path) -> str:
    """The hex sha256 of a file's bytes (read in 1 MiB blocks)."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def ordinary_file_mode() -> int:
    """The mode a plain ``open(path, "w")`` would give a new file: ``0o666`` less the umask."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def write_temporary(path: Path, write: Callable[[BinaryIO], Any], prefix: str = ".") -> Path:
    """Write a temporary file beside ``path`` (named ``<prefix><name>.<random>.tmp``) with
    ``write(file)``, flushed to disk; returns its path (nothing is left behind on an error)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f"{prefix}{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, ordinary_file_mode())  # mkstemp's 0600 would make every result private
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
    except BaseException:
        unlink_quietly(Path(tmp))
        raise
    return Path(tmp)


def atomic_write_bytes(path: Path, write: Callable[[BinaryIO], Any], prefix: str = ".") -> None:
    """Write ``path`` through a temporary file in the same folder and an atomic rename."""
    tmp = write_temporary(path, write, prefix)
    try:
        os.replace(tmp, path)
    except BaseException:
        unlink_quietly(tmp)
        raise


def unlink_quietly(path: Path) -> None:
    """Remove ``path`` if it is there."""
    try:
        path.unlink()
    except FileNotFoundError:
        pass


def file_fingerprint(path: str | Path) -> dict:
    """``{"path", "sha256"}`` of a file a run reads (``sha256`` ``None`` while the file is
    missing): what of it decides the run's results."""
    return {"path": str(path), "sha256": sha256_of(Path(path)) if Path(path).is_file() else None}


def settings_fingerprint(settings: Mapping) -> str:
    """The sha256 of ``settings`` as canonical JSON (sorted keys; what JSON cannot hold as its
    ``str``): equal settings, equal fingerprints, whatever their order."""
    return hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()


def one_line(message: object) -> str:
    """``message`` as one line: its non-blank lines stripped and joined by spaces."""
    return " ".join(part.strip() for part in str(message).splitlines() if part.strip())


def check_writable(folder: str | Path, message: str = "output folder {folder!r} is not writable ({reason})") -> Path:
    """Create ``folder`` if needed and prove a file can be written there, before any work that
    would write into it; else an ``OSError`` with ``message`` (``{folder}``, ``{reason}``
    filled in)."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".fcbv-write-test-"):
            pass
    except OSError as error:
        raise OSError(message.format(folder=str(folder), reason=error.strerror or error)) from None
    return folder
