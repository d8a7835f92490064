"""What code a benchmark line measured, for every script under benchmarks/ (no torch: the
simulator's benchmark runs on the slim install)."""

from __future__ import annotations

import json
import os
import platform
import subprocess
from pathlib import Path
from typing import Iterable

REPO = Path(__file__).resolve().parents[1]


def commit() -> str:
    return subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()


def provenance() -> dict[str, str]:
    """What code a benchmark line measured: the checkout's commit (``git rev-parse``; a copied
    tree can carry older git metadata than its files) and the sha256 of fcbv's Python sources
    (``source_sha256``, the first 12 hex digits of the fingerprint ``fcbv evaluate`` keys its
    rows by), which is what the files themselves say."""
    from fcbv.eval.evaluate import code_fingerprint

    return {"commit": commit(), "source_sha256": code_fingerprint()[:12]}


def warp_machine(device) -> str:
    """The machine a Warp ``device`` is: the card's name, or the CPU and its core count."""
    return device.name if device.is_cuda else f"{platform.processor() or platform.machine()} x{os.cpu_count()} cores"


def record(rows: Iterable[dict], out: str | Path | None) -> None:
    """Print each row as a JSON line and append them to ``out`` (its folder made; ``''`` or
    ``None`` writes none): every benchmark's results file under ``benchmarks/results/``."""
    lines = [json.dumps(row) for row in rows]
    print("\n".join(lines), flush=True)
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        with open(out, "a") as f:
            f.write("".join(line + "\n" for line in lines))
