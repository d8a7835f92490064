"""What code a benchmark line measured, for every script under benchmarks/ (no torch: the
simulator's benchmark runs on the slim install)."""

from __future__ import annotations

import subprocess
from pathlib import Path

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
