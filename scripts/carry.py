"""Carry a campaign's state from one short GPU window to the next: ``scripts/paper_scale.sh
save`` and ``restore`` call this (docs/training.md, "The paper-scale campaign").

What may travel is small: files back from a window at most 16 MiB each (8 of them, 64 MiB
together), and the whole working tree into one at most 64 MiB. So ``pack`` writes the given
files as one uncompressed tar archive cut into parts of at most ``--part-mib`` (default 15 MiB)
plus ``SHA256SUMS``, and slims the checkpoints on the way:

- tensors of a checkpoint's ``state_dict`` under ``--shared-prefix`` (default ``features.``, the
  frozen F_feat inside every FCBV-Net) are stored once for all checkpoints that hold the same
  ones (byte for byte), and put back on ``unpack``;
- a checkpoint named with ``--finished`` (a run that is done) loses its optimizer's state
  (Adam's moments: twice the trainable weights), which only resuming needs; another one keeps
  it while the checkpoint stays under ``--optimizer-mib`` (default 20 MiB) and loses it above.
  Epoch, step, loops, learning-rate schedule and callbacks' states are always kept, so
  ``fcbv fit --ckpt_path`` continues the run at its next epoch; where the optimizer's state
  was dropped Adam starts its moments afresh there (``CARRY.json`` and ``unpack`` say so).

``unpack DIR`` checks every part against ``SHA256SUMS``, joins them and writes each file back to
its path (relative to the working directory), atomically; a file already there is kept
(``--force`` replaces it), so a newer local checkpoint is never overwritten by an older one.

    python scripts/carry.py pack OUT [--finished CKPT]... PATH...
    python scripts/carry.py unpack DIR [--force]
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import os
import sys
import tarfile
import tempfile
from pathlib import Path

FORMAT = "fcbv-carry/1"
ARCHIVE, SUMS, MANIFEST = "carry.tar", "SHA256SUMS", "CARRY.json"
MIB = 1 << 20


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def torch_bytes(obj) -> bytes:
    import torch

    buffer = io.BytesIO()
    torch.save(obj, buffer)
    return buffer.getvalue()


def load_checkpoint(data: bytes | Path):
    import torch

    source = io.BytesIO(data) if isinstance(data, bytes) else data
    return torch.load(source, map_location="cpu", weights_only=False)  # our own files: Lightning's loops and callbacks states


def shared_key(tensors: dict) -> str:
    """A name for a group of shared tensors: the sha256 of their names, dtypes, shapes and bytes."""
    import torch

    digest = hashlib.sha256()
    for key in sorted(tensors):
        t = tensors[key].detach().cpu().contiguous().reshape(-1)
        digest.update(f"{key}\0{t.dtype}\0{tuple(tensors[key].shape)}\0".encode())
        digest.update(t.view(torch.uint8).numpy().tobytes())
    return digest.hexdigest()[:16]


def drop_optimizer_state(checkpoint: dict) -> bool:
    """Empty each optimizer's per-parameter state, keeping its param_groups (learning rates,
    betas): Lightning then restores an optimizer with fresh moments. True if any was dropped."""
    states = checkpoint.get("optimizer_states")
    if not states:
        return False
    checkpoint["optimizer_states"] = [{"state": {}, "param_groups": s.get("param_groups", [])} for s in states]
    return True


def pack(out: Path, paths: list[Path], finished: set[Path], part_mib: float, optimizer_mib: float, prefix: str) -> dict:
    entries, shared, members = [], {}, {}
    for path in paths:
        if not path.is_file():
            raise SystemExit(f"carry: {path}: no such file")
        raw = path.read_bytes()
        entry = {"path": path.as_posix(), "size": len(raw), "sha256": sha256(raw)}
        if path.suffix == ".ckpt":
            checkpoint = load_checkpoint(raw)
            state = checkpoint.get("state_dict") or {}
            frozen = {k: v for k, v in state.items() if prefix and k.startswith(prefix)}
            if frozen:
                key = shared_key(frozen)
                shared.setdefault(key, frozen)
                checkpoint["state_dict"] = {k: v for k, v in state.items() if k not in frozen}
                entry["shared"] = key
            data = torch_bytes(checkpoint)
            if path.resolve() in finished or len(data) > optimizer_mib * MIB:
                if drop_optimizer_state(checkpoint):
                    entry["optimizer"] = "dropped"
                    data = torch_bytes(checkpoint)
            entry.setdefault("optimizer", "kept" if checkpoint.get("optimizer_states") else "none")
            entry.update(kind="checkpoint", epoch=checkpoint.get("epoch"), global_step=checkpoint.get("global_step"))
        else:
            data, entry["kind"] = raw, "file"
        members[f"files/{len(entries)}"] = data
        entries.append(entry)
    for key, tensors in shared.items():
        members[f"shared/{key}.pt"] = torch_bytes(tensors)
    manifest = {"format": FORMAT, "files": entries, "shared": sorted(shared)}
    members[MANIFEST] = json.dumps(manifest, indent=1).encode()

    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w", format=tarfile.PAX_FORMAT) as tar:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size, info.mtime, info.mode = len(data), 0, 0o644
            tar.addfile(info, io.BytesIO(data))
    archive = buffer.getvalue()
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob(f"{ARCHIVE}.*"):
        old.unlink()
    step = max(1, int(part_mib * MIB))
    sums = []
    for index, start in enumerate(range(0, len(archive), step)):
        name = f"{ARCHIVE}.{index:02d}"
        chunk = archive[start:start + step]
        (out / name).write_bytes(chunk)
        sums.append(f"{sha256(chunk)}  {name}")
    (out / SUMS).write_text("\n".join(sums) + "\n")
    (out / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")  # readable without unpacking
    for entry in entries:
        note = f", epoch {entry['epoch']}, optimizer {entry['optimizer']}" if entry["kind"] == "checkpoint" else ""
        print(f"carry: {entry['path']} ({entry['size'] / MIB:.1f} MiB{note})")
    print(f"carry: {out}: {len(sums)} part(s) of at most {part_mib:g} MiB, {len(archive) / MIB:.1f} MiB in all, "
          f"{len(sums) + 2} files with {SUMS} and {MANIFEST}")
    return manifest


def read_parts(folder: Path) -> bytes:
    sums = (folder / SUMS).read_text().split("\n")
    data = []
    for line in filter(None, sums):
        digest, name = line.split(maxsplit=1)
        part = folder / name.strip()
        if not part.is_file():
            raise SystemExit(f"carry: {part}: missing (listed in {folder / SUMS})")
        chunk = part.read_bytes()
        if sha256(chunk) != digest:
            raise SystemExit(f"carry: {part}: sha256 does not match {folder / SUMS}; refused")
        data.append(chunk)
    return b"".join(data)


def atomic_write(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(temp, path)
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise


def unpack(folder: Path, force: bool) -> list[Path]:
    with tarfile.open(fileobj=io.BytesIO(read_parts(folder)), mode="r") as tar:
        members = {m.name: tar.extractfile(m).read() for m in tar.getmembers() if m.isfile()}
    manifest = json.loads(members[MANIFEST])
    if manifest.get("format") != FORMAT:
        raise SystemExit(f"carry: {folder}: not a {FORMAT} carry ({manifest.get('format')!r})")
    shared = {}
    written = []
    for index, entry in enumerate(manifest["files"]):
        path = Path(entry["path"])
        if path.is_absolute() or ".." in path.parts:
            raise SystemExit(f"carry: {path}: not a path inside the working directory; refused")
        if path.exists() and not force:
            print(f"carry: {path} kept (already here; --force replaces it)")
            continue
        data = members[f"files/{index}"]
        if entry["kind"] == "checkpoint":
            if entry.get("shared"):
                key = entry["shared"]
                if key not in shared:
                    import torch

                    shared[key] = torch.load(io.BytesIO(members[f"shared/{key}.pt"]), map_location="cpu", weights_only=True)
                checkpoint = load_checkpoint(data)
                checkpoint["state_dict"] = {**shared[key], **checkpoint["state_dict"]}
                data = torch_bytes(checkpoint)
        elif sha256(data) != entry["sha256"]:
            raise SystemExit(f"carry: {path}: sha256 differs from {MANIFEST}; refused")
        atomic_write(path, data)
        note = f", epoch {entry['epoch']}, optimizer {entry['optimizer']}" if entry["kind"] == "checkpoint" else ""
        print(f"carry: {path} restored{note}")
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="carry.py", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("pack", help="write PATHs as parts into OUT")
    p.add_argument("out", type=Path)
    p.add_argument("paths", type=Path, nargs="+")
    p.add_argument("--finished", type=Path, action="append", default=[], help="a checkpoint of a finished run (its optimizer state is dropped)")
    p.add_argument("--part-mib", type=float, default=15.0)
    p.add_argument("--optimizer-mib", type=float, default=20.0)
    p.add_argument("--shared-prefix", default="features.")
    u = sub.add_parser("unpack", help="restore the files of a carry folder")
    u.add_argument("folder", type=Path)
    u.add_argument("--force", action="store_true")
    args = parser.parse_args(argv)
    if args.command == "pack":
        pack(args.out, args.paths, {p.resolve() for p in args.finished}, args.part_mib, args.optimizer_mib, args.shared_prefix)
    else:
        unpack(args.folder, args.force)
    return 0


if __name__ == "__main__":
    sys.exit(main())
