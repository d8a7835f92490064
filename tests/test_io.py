"""Whole-or-nothing writes (fcbv.io): content, permissions of a plain open, nothing left on error;
an error message as one line."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

from fcbv.io import atomic_write_bytes, one_line, sha256_of


def test_an_atomic_write_has_ordinary_permissions_and_leaves_no_temporary(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        atomic_write_bytes(tmp_path / "table.md", lambda f: f.write(b"| a |\n"))
    finally:
        os.umask(old)
    assert (tmp_path / "table.md").read_bytes() == b"| a |\n"
    assert (tmp_path / "table.md").stat().st_mode & 0o777 == 0o640  # 0o666 less the umask, not mkstemp's 0o600
    assert [p.name for p in tmp_path.iterdir()] == ["table.md"]
    assert sha256_of(tmp_path / "table.md") == hashlib.sha256(b"| a |\n").hexdigest()


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    (tmp_path / "results.json").write_text("old")

    def fails(f):
        f.write(b"half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic_write_bytes(tmp_path / "results.json", fails)
    assert (tmp_path / "results.json").read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["results.json"]


def test_one_line_strips_and_joins_the_non_blank_lines() -> None:
    assert one_line(ValueError("bad value\n  in \"a.yaml\", line 2:\n\n    key:  [1\n        ^\n")) == \
        'bad value in "a.yaml", line 2: key:  [1 ^'
    assert one_line(RuntimeError(" \n ")) == ""
