"""Transition shards on disk: ``.npz`` files of whole episodes plus a ``manifest.json``.

A shard is written to a temporary file in the same folder, recorded in the manifest as
``pending`` with its sha256, renamed into place and then listed; the manifest is rewritten the
same way, so a killed writer loses at most the shard in progress, never leaves a half-written
file behind, and a reopened writer tells its own shard (pending, matching hash) from anyone
else's file. A writer touches only what it owns: the shards its manifest names, its temporary
files (:data:`TEMP_PREFIX`) and the folder's lock (:class:`FolderLock`); it refuses a folder
without a manifest that holds anything else. A reader checks every shard against the manifest;
a corrupted or truncated shard raises :class:`ShardError` naming it, and :func:`read_shards`
can skip it while the others load.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import time
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from fcbv.io import atomic_write_bytes, settings_fingerprint, sha256_of, unlink_quietly, write_temporary  # noqa: F401  (also imported from here)

MANIFEST = "manifest.json"
FORMAT_VERSION = 1
#: The lock file of a folder being written (:class:`FolderLock`).
LOCK = ".fcbv-lock"
#: How the names of a writer's temporary files start; nothing else in a folder is taken for one.
TEMP_PREFIX = ".fcbv-tmp-"
#: The metadata key of the sha256 of a collection's settings (:func:`settings_fingerprint`).
FINGERPRINT = "fingerprint"

#: Per-transition fields and their dtypes; leading axis T (transitions).
FIELDS: dict[str, str] = {
    "points": "float32",  # (T, N, 3) world metres
    "colors": "uint8",  # (T, N, 3)
    "pixels": "float32",  # (T, N, 2) continuous (u, v)
    "depth": "float16",  # (T, H, W) metres
    "rgb": "uint8",  # (T, H, W, 3)
    "mask": "bool",  # (T, H, W)
    "primitive": "int8",  # (T,) index into fcbv.sim.primitives.Primitive
    "p1": "float32",  # (T, 2) pixels
    "p2": "float32",  # (T, 2) pixels
    "coverage_before": "float32",  # (T,)
    "coverage_after": "float32",  # (T,)
    "reward": "float32",  # (T,)
    "source": "U16",  # (T,) "annotated" | "self_supervised"
    "policy": "U32",  # (T,) which policy acted ("oracle", "random", ...)
    "garment_id": "int32",  # (T,) registry id
    "seed": "int64",  # (T,) crumple seed of the episode
    "step": "int32",  # (T,) action index within the episode
    "episode": "int64",  # (T,) collector episode index
}

#: Per-transition fields that a shard may hold: written where the transitions have them, read
#: where every shard of the read has them (a folder collected before they existed lacks them).
OPTIONAL_FIELDS: dict[str, str] = {
    "canonical": "float16",  # (T, N, 3) privileged: each point's canonical (u, v, side) on the flat garment
}


def present_fields(parts: Iterable[Mapping[str, np.ndarray]]) -> dict[str, str]:
    """The fields and dtypes common to every one of ``parts``: :data:`FIELDS` and each
    :data:`OPTIONAL_FIELDS` entry that all of them hold."""
    parts = list(parts)
    return {**FIELDS, **{k: v for k, v in OPTIONAL_FIELDS.items() if parts and all(k in p for p in parts)}}


class ShardError(RuntimeError):
    """A shard or manifest is missing, corrupted or inconsistent; the message names the file."""


class FolderLockedError(ShardError):
    """Another process is writing the folder; the message names the folder and that process."""


class ShardWarning(UserWarning):
    """A writer repaired its folder (a stale lock taken over, a bad shard left out to be
    written again); the message says what it did."""


@dataclass(frozen=True)
class ShardInfo:
    name: str
    count: int
    sha256: str
    episodes: tuple[int, ...]


def settings_differences(stored: Mapping, current: Mapping, keys: Iterable[str] | None = None) -> list[str]:
    """``"key: <stored> stored, <current> now"`` for every dotted key (nested mappings are
    flattened: ``sim.cloth.substeps``) whose values differ, sorted; only ``keys`` if given.
    The :data:`FINGERPRINT` itself is left out: it differs exactly when something else does."""
    a, b = _flatten(stored), _flatten(current)
    names = sorted(set(a) | set(b) if keys is None else set(keys))
    absent = "(absent)"
    return [f"{k}: {a.get(k, absent)} stored, {b.get(k, absent)} now"
            for k in names if k != FINGERPRINT and a.get(k, absent) != b.get(k, absent)]


def _flatten(mapping: Mapping, prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in mapping.items():
        if isinstance(value, Mapping):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _as_json(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples become lists, paths strings)."""
    return json.loads(json.dumps(value, default=str))


class FolderLock:
    """An exclusive lock on a dataset folder: one writing process at a time.

    ``fcntl.flock`` on ``<root>/.fcbv-lock``, a file that records the holder's pid, host and
    start so that a refused process can name it. The kernel drops a flock when its process ends,
    however it ends, so a lock file whose process is gone (killed, crashed) is stale: the next
    writer takes it over with a :class:`ShardWarning` naming that process. The file is removed
    on :meth:`release`.

    Raises:
        FolderLockedError: On :meth:`acquire`, when another process holds the lock.
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.path = self.root / LOCK
        self._fd: int | None = None

    def __enter__(self) -> "FolderLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> "FolderLock":
        """Take the lock (creating the folder if needed) or raise :class:`FolderLockedError`."""
        if self.held:
            return self
        self.root.mkdir(parents=True, exist_ok=True)
        fd = self._lock_current_file()
        previous = _read_holder(fd)
        if previous and previous.get("host") != socket.gethostname():
            os.close(fd)  # its process may still run there: only a person can tell
            raise FolderLockedError(
                f"{self.root}: its lock was left by {_describe_holder(previous)}, another host; if no "
                f"writer runs there any more, remove {self.path} and run again"
            )
        if previous:
            warnings.warn(f"{self.root}: took over the lock left by {_describe_holder(previous)}, "
                          "which no longer runs", ShardWarning, stacklevel=2)
        holder = {"pid": os.getpid(), "host": socket.gethostname(), "started": time.strftime("%Y-%m-%d %H:%M:%S")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(holder).encode(), 0)
        os.fsync(fd)
        self._fd = fd
        return self

    def release(self) -> None:
        """Give the lock up and remove its file (nothing if not held)."""
        if self._fd is None:
            return
        unlink_quietly(self.path)  # while still locked: no one can hold this file meanwhile
        os.close(self._fd)
        self._fd = None

    def _lock_current_file(self) -> int:
        """An fd holding the flock of the file now at :attr:`path` (a file that its holder
        removed as this process opened it is let go, and the new one tried)."""
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_holder(fd)
                os.close(fd)
                raise FolderLockedError(
                    f"{self.root} is being written by another process ({_describe_holder(holder)}); "
                    "wait for it to finish or stop it, or write into another folder"
                ) from None
            except BaseException:
                os.close(fd)
                raise
            try:
                if os.fstat(fd).st_ino == os.stat(self.path).st_ino:
                    return fd
            except FileNotFoundError:
                pass
            os.close(fd)


def _read_holder(fd: int) -> dict:
    """The holder a lock file records (``{}`` if empty or unreadable)."""
    try:
        holder = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
    except (OSError, ValueError):
        return {}
    return holder if isinstance(holder, dict) else {}


def _describe_holder(holder: Mapping) -> str:
    if not holder:
        return "a process that has not recorded itself yet"
    return f"pid {holder.get('pid')} on {holder.get('host')}, since {holder.get('started')}"


def validate_transitions(transitions: Mapping[str, np.ndarray]) -> int:
    """Check the fields (every one of :data:`FIELDS`, any of :data:`OPTIONAL_FIELDS`) and a
    common leading length; returns that length T."""
    missing = sorted(set(FIELDS) - set(transitions))
    extra = sorted(set(transitions) - set(FIELDS) - set(OPTIONAL_FIELDS))
    if missing or extra:
        raise ValueError(f"transitions: missing fields {missing}, unknown fields {extra}")
    lengths = {k: len(v) for k, v in transitions.items()}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"transitions: fields have different lengths {lengths}")
    return next(iter(lengths.values()))


class ShardWriter:
    """Appends shards to a folder and keeps its manifest current.

    Opening a folder without a manifest writes one (holding ``metadata``), after checking that
    the folder holds nothing but what a writer may have left (its lock and temporaries); a
    folder with a manifest is reopened: its metadata must match, its shard renamed into place
    just before a kill (the manifest's ``pending`` entry, same sha256) is listed, and the
    writer's own temporary files are removed. Nothing else in the folder is touched, and a new
    shard never takes the name of a file already there. Hold the folder's :class:`FolderLock`
    while writing.

    Args:
        root: The dataset folder (created if needed).
        metadata: Stored in the manifest (the collection's settings, say); must match on
            reopen. With a :data:`FINGERPRINT` every key must match; a manifest written without
            one is checked on the keys it holds.

    Raises:
        ShardError: The folder holds other files but no manifest, or its manifest was written
            with other metadata (the message names each differing key).
    """

    def __init__(self, root: str | Path, metadata: Mapping | None = None) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self.metadata = _as_json(dict(metadata or {}))
        self.shards: list[ShardInfo] = []
        pending = None
        if (self.root / MANIFEST).exists():
            stored = read_manifest(self.root)
            self._check_metadata(stored["metadata"])
            self.metadata = stored["metadata"] or self.metadata
            self.shards = [_shard_info(s) for s in stored["shards"]]
            pending = stored.get("pending")
        else:
            self._check_folder_is_free()
        self._remove_own_temporaries()
        if pending is not None or not (self.root / MANIFEST).exists():
            self._settle(pending)
            self._write_manifest()

    @property
    def count(self) -> int:
        return sum(s.count for s in self.shards)

    @property
    def episodes(self) -> set[int]:
        return {e for s in self.shards for e in s.episodes}

    def write(self, transitions: Mapping[str, np.ndarray]) -> ShardInfo:
        """Write one shard of whole episodes, then the manifest; returns its entry."""
        count = validate_transitions(transitions)
        fields = present_fields([transitions])
        arrays = {k: np.asarray(transitions[k]).astype(fields[k], copy=False) for k in fields}
        path = self.root / self._next_name()
        tmp = write_temporary(path, lambda f: np.savez(f, **arrays), TEMP_PREFIX)
        try:
            info = ShardInfo(path.name, count, sha256_of(tmp), tuple(int(e) for e in np.unique(arrays["episode"])))
            self._write_manifest(pending=info)
            os.replace(tmp, path)
        except BaseException:
            unlink_quietly(tmp)
            raise
        self.shards.append(info)
        self._write_manifest()
        return info

    def verify(self) -> list[str]:
        """Check every listed shard against its sha256. A missing or changed shard leaves the
        manifest (a changed file is removed: the manifest names it, so it is this writer's) and
        its episodes count as not written; returns one message per such shard, naming it."""
        kept, problems = [], []
        for info in self.shards:
            path = self.root / info.name
            if not path.exists():
                problem = "missing"
            elif sha256_of(path) != info.sha256:
                path.unlink()
                problem = "corrupted or changed (sha256 differs from the manifest), removed"
            else:
                kept.append(info)
                continue
            problems.append(f"{path}: {problem}; its {info.count} transitions (episodes "
                            f"{_episode_ranges(info.episodes)}) are to be written again")
        if problems:
            self.shards = kept
            self._write_manifest()
        return problems

    def _check_metadata(self, stored: Mapping) -> None:
        if not (self.metadata and stored):
            return
        keys = None if FINGERPRINT in stored else _flatten(stored).keys()
        differences = settings_differences(stored, self.metadata, keys)
        if differences:
            raise ShardError(
                f"{self.root / MANIFEST}: written with other settings ({'; '.join(differences)}); resume "
                "with the stored settings, or write into a new folder"
            )

    def _check_folder_is_free(self) -> None:
        """A folder without a manifest may hold only what a writer leaves (lock, temporaries)."""
        foreign = sorted(p.name for p in self.root.iterdir() if not _is_own_file(p.name))
        if foreign:
            shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
            raise ShardError(
                f"{self.root}: holds files that no fcbv writer wrote ({shown}) and no {MANIFEST}; "
                "write into an empty or new folder"
            )

    def _remove_own_temporaries(self) -> None:
        for path in self.root.glob(f"{TEMP_PREFIX}*.tmp"):
            unlink_quietly(path)

    def _settle(self, pending: Mapping | None) -> None:
        """List the pending shard if it was renamed into place (its file has its sha256)."""
        if pending is None:
            return
        path = self.root / pending["name"]
        if path.exists() and sha256_of(path) == pending["sha256"]:
            self.shards.append(_shard_info(pending))

    def _next_name(self) -> str:
        listed = {s.name for s in self.shards}
        index = len(self.shards)
        while (name := f"shard-{index:05d}.npz") in listed or (self.root / name).exists():
            index += 1
        return name

    def _write_manifest(self, pending: ShardInfo | None = None) -> None:
        body = {
            "format": FORMAT_VERSION,
            "metadata": self.metadata,
            "count": self.count,
            "shards": [_shard_entry(s) for s in self.shards],
        }
        if pending is not None:
            body["pending"] = _shard_entry(pending)
        atomic_write_bytes(self.root / MANIFEST, lambda f: f.write(json.dumps(body, indent=1).encode()), TEMP_PREFIX)


def _shard_info(entry: Mapping) -> ShardInfo:
    return ShardInfo(entry["name"], int(entry["count"]), entry["sha256"], tuple(int(e) for e in entry["episodes"]))


def _shard_entry(info: ShardInfo) -> dict:
    return {"name": info.name, "count": info.count, "sha256": info.sha256, "episodes": list(info.episodes)}


def _is_own_file(name: str) -> bool:
    """Whether a writer may have left a file of this name in a folder without a manifest."""
    return name == LOCK or (name.startswith(TEMP_PREFIX) and name.endswith(".tmp"))


def _episode_ranges(episodes: Iterable[int]) -> str:
    """``0-3, 7, 9-10`` for episodes 0, 1, 2, 3, 7, 9, 10."""
    runs: list[list[int]] = []
    for e in sorted(episodes):
        if runs and e == runs[-1][1] + 1:
            runs[-1][1] = e
        else:
            runs.append([e, e])
    return ", ".join(str(a) if a == b else f"{a}-{b}" for a, b in runs) or "none"


def read_manifest(root: str | Path) -> dict:
    path = Path(root) / MANIFEST
    if not path.exists():
        raise ShardError(f"{path}: no manifest; is {Path(root)} a folder written by fcbv collect?")
    try:
        body = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ShardError(f"{path}: unreadable manifest ({error})") from None
    if body.get("format") != FORMAT_VERSION:
        raise ShardError(f"{path}: format {body.get('format')!r}, expected {FORMAT_VERSION}")
    return body


def read_shard(root: str | Path, entry: Mapping) -> dict[str, np.ndarray]:
    """Load one shard listed in the manifest, checking its hash, fields and length."""
    path = Path(root) / entry["name"]
    if not path.exists():
        raise ShardError(f"{path}: listed in the manifest but missing")
    if sha256_of(path) != entry["sha256"]:
        raise ShardError(f"{path}: corrupted or truncated (sha256 differs from the manifest)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as error:
        raise ShardError(f"{path}: unreadable ({error})") from None
    try:
        count = validate_transitions(arrays)
    except ValueError as error:
        raise ShardError(f"{path}: {error}") from None
    if count != entry["count"]:
        raise ShardError(f"{path}: holds {count} transitions, the manifest says {entry['count']}")
    return arrays


def read_shards(root: str | Path, skip_bad: bool = False) -> tuple[dict[str, np.ndarray], list[str]]:
    """All transitions of a folder, concatenated; with ``skip_bad`` a bad shard is left out
    (its error message returned) while the others load."""
    manifest = read_manifest(root)
    parts, errors = [], []
    for entry in manifest["shards"]:
        try:
            parts.append(read_shard(root, entry))
        except ShardError as error:
            if not skip_bad:
                raise
            errors.append(str(error))
    if not parts:
        return {k: np.zeros((0,), dtype=v) for k, v in FIELDS.items()}, errors
    return concatenate_columns(parts), errors


def concatenate_columns(parts: Iterable[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Columnar transitions of several reads joined along T, in the fields they all hold
    (:func:`present_fields`)."""
    parts = list(parts)
    return {k: np.concatenate([p[k] for p in parts]) for k in present_fields(parts)}


def concatenate(records: Iterable[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Per-transition records (:func:`fcbv.data.collect.transition_record`) stacked into columns,
    in the fields they all hold."""
    records = list(records)
    return {k: np.stack([np.asarray(r[k]) for r in records]) for k in present_fields(records)}
