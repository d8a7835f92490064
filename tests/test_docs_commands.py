"""Every ``fcbv`` command in a fenced block of README.md and docs/*.md parses as written: its
subcommand exists, its flags and config files are accepted and the settings pass their range
checks (Lightning commands with ``--print_config``), so the docs cannot drift from the CLI."""

from __future__ import annotations

import contextlib
import io
import re
import shlex
from pathlib import Path

import pytest

from fcbv.config import REPO_ROOT

DOCS = [REPO_ROOT / "README.md", *sorted((REPO_ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```[^\n]*\n(.*?)^```", re.S | re.M)
#: Shell words that end one command and start the next.
SEPARATORS = {"&&", "||", ";", "|"}


def fenced_lines(text: str) -> list[tuple[int, str]]:
    """``(line number, logical line)`` of every fenced block's lines, ``\\`` continuations joined."""
    out = []
    for block in FENCE.finditer(text):
        first = text.count("\n", 0, block.start(1)) + 1
        pending, start = "", None
        for offset, line in enumerate(block.group(1).splitlines()):
            start = first + offset if start is None else start
            if line.rstrip().endswith("\\"):
                pending += line.rstrip()[:-1] + " "
                continue
            out.append((start, pending + line))
            pending, start = "", None
    return out


def fcbv_commands(line: str) -> list[list[str]]:
    """The argument lists of the ``fcbv`` commands on one shell line (comments dropped)."""
    try:
        words = shlex.split(line, comments=True)
    except ValueError:  # not shell (a Python snippet with an unbalanced quote)
        return []
    commands, current = [], []
    for word in [*words, ";"]:
        if word in SEPARATORS:
            if current[:1] == ["fcbv"]:
                commands.append(current[1:])
            current = []
        else:
            current.append(word)
    return commands


def documented_commands() -> list[tuple[str, list[str]]]:
    found = []
    for path in DOCS:
        for number, line in fenced_lines(path.read_text()):
            for argv in fcbv_commands(line):
                found.append((f"{path.relative_to(REPO_ROOT)}:{number}", argv))
    return found


COMMANDS = documented_commands()


def run_quietly(function, *args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            result = function(*args)
        except SystemExit as stop:
            result = stop.code
    return result, out.getvalue(), err.getvalue()


def test_the_docs_have_commands_of_every_kind() -> None:
    kinds = {argv[0] for _, argv in COMMANDS}
    assert {"demo", "fit", "collect", "evaluate", "export", "infer", "zoo", "data", "sim"} <= kinds, sorted(kinds)


def test_the_extractor_joins_continuations_splits_chains_and_drops_comments() -> None:
    text = "x\n```bash\npip install -e . && fcbv demo   # the demo\nfcbv fit --config a.yaml \\\n    --config b.yaml\necho fcbv\n```\n"
    lines = fenced_lines(text)
    assert lines[1][0] == 4 and lines[1][1].split() == ["fcbv", "fit", "--config", "a.yaml", "--config", "b.yaml"]
    assert [c for _, line in lines for c in fcbv_commands(line)] == [["demo"], ["fit", "--config", "a.yaml", "--config", "b.yaml"]]


@pytest.mark.parametrize("where,argv", COMMANDS, ids=[f"{w} fcbv {' '.join(a)[:60]}" for w, a in COMMANDS])
def test_documented_command_parses(where: str, argv: list[str], monkeypatch) -> None:
    from fcbv.cli import LIGHTNING_SUBCOMMANDS, _split_command, main, parse_subcommand

    monkeypatch.chdir(REPO_ROOT)
    shown = f"{where}: fcbv {' '.join(argv)}"
    if argv[0] in LIGHTNING_SUBCOMMANDS:
        code, out, err = run_quietly(main, [*argv, "--print_config"])
        assert code in (0, None), f"{shown}\n{err[-1500:]}"
        assert "trainer:" in out and "model:" in out, shown
        return
    name, rest = _split_command(argv)
    assert name is not None, f"{shown}: no such subcommand"
    if "--help" in rest or "-h" in rest:
        code, out, _ = run_quietly(main, argv)
        assert code == 0 and f"fcbv {name}" in out, shown
        return
    try:
        parse_subcommand(name, rest)
    except (SystemExit, Exception) as error:  # noqa: BLE001 - any failure is the docs' fault
        pytest.fail(f"{shown}\n{type(error).__name__}: {error}")


def test_a_broken_documented_command_is_caught(monkeypatch) -> None:
    from fcbv.cli import parse_subcommand

    monkeypatch.chdir(REPO_ROOT)
    with pytest.raises(Exception, match="no_such_flag|unrecognized|not expected"):
        parse_subcommand("collect", ["--config", "configs/collect/oracle.yaml", "--collect.no_such_flag", "1"])
