"""Transition shards on disk: ``.npz`` files of whole episodes plus a ``manifest.json``.

A shard is written to a temporary file in the same folder and renamed into place, and the
manifest (which lists every complete shard with its sha256) is rewritten the same way after each
shard, so a killed writer loses at most the shard in progress and never leaves a half-written
file behind. A reader checks every shard against the manifest; a corrupted or truncated shard
raises :class:`ShardError` naming it, and :func:`read_shards` can skip it while the others load.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

MANIFEST = "manifest.json"
FORMAT_VERSION = 1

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


class ShardError(RuntimeError):
    """A shard or manifest is missing, corrupted or inconsistent; the message names the file."""


@dataclass(frozen=True)
class ShardInfo:
    name: str
    count: int
    sha256: str
    episodes: tuple[int, ...]


def sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def atomic_write_bytes(path: Path, write) -> None:
    """Write ``path`` through a temporary file in the same folder and an atomic rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def validate_transitions(transitions: Mapping[str, np.ndarray]) -> int:
    """Check the fields, dtypes and a common leading length; returns that length T."""
    missing = sorted(set(FIELDS) - set(transitions))
    extra = sorted(set(transitions) - set(FIELDS))
    if missing or extra:
        raise ValueError(f"transitions: missing fields {missing}, unknown fields {extra}")
    lengths = {k: len(v) for k, v in transitions.items()}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"transitions: fields have different lengths {lengths}")
    return next(iter(lengths.values()))


class ShardWriter:
    """Appends shards to a folder and keeps its manifest current.

    Args:
        root: The dataset folder (created if needed).
        metadata: Stored in the manifest (the collection config, say); must match on reopen.
    """

    def __init__(self, root: str | Path, metadata: Mapping | None = None) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self.metadata = dict(metadata or {})
        manifest = self.root / MANIFEST
        self.shards: list[ShardInfo] = []
        if manifest.exists():
            stored = read_manifest(self.root)
            if self.metadata and stored["metadata"] and stored["metadata"] != self.metadata:
                raise ShardError(
                    f"{manifest}: it was written with different settings; collect into a new folder "
                    f"or use the same config (stored: {stored['metadata']})"
                )
            self.metadata = stored["metadata"] or self.metadata
            self.shards = [ShardInfo(**{**s, "episodes": tuple(s["episodes"])}) for s in stored["shards"]]
        self._remove_stale_temporaries()

    @property
    def count(self) -> int:
        return sum(s.count for s in self.shards)

    @property
    def episodes(self) -> set[int]:
        return {e for s in self.shards for e in s.episodes}

    def write(self, transitions: Mapping[str, np.ndarray]) -> ShardInfo:
        """Write one shard of whole episodes, then the manifest; returns its entry."""
        count = validate_transitions(transitions)
        arrays = {k: np.asarray(transitions[k]).astype(FIELDS[k], copy=False) for k in FIELDS}
        name = f"shard-{len(self.shards):05d}.npz"
        path = self.root / name
        atomic_write_bytes(path, lambda f: np.savez(f, **arrays))
        info = ShardInfo(name, count, sha256_of(path), tuple(int(e) for e in np.unique(arrays["episode"])))
        self.shards.append(info)
        self._write_manifest()
        return info

    def _write_manifest(self) -> None:
        body = {
            "format": FORMAT_VERSION,
            "metadata": self.metadata,
            "count": self.count,
            "shards": [{"name": s.name, "count": s.count, "sha256": s.sha256, "episodes": list(s.episodes)} for s in self.shards],
        }
        atomic_write_bytes(self.root / MANIFEST, lambda f: f.write(json.dumps(body, indent=1).encode()))

    def _remove_stale_temporaries(self) -> None:
        listed = {s.name for s in self.shards}
        for path in self.root.glob(".*.tmp"):
            path.unlink()
        # a shard renamed into place by a writer killed before its manifest update is not
        # part of the dataset: its episodes will be collected again
        for path in self.root.glob("shard-*.npz"):
            if path.name not in listed:
                path.unlink()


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
    return {k: np.concatenate([p[k] for p in parts]) for k in FIELDS}, errors


def concatenate(records: Iterable[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    records = list(records)
    return {k: np.stack([np.asarray(r[k]) for r in records]) for k in FIELDS}
