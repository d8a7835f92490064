"""Every YAML file under configs/ parses as the command it documents, with the settings' range
checks run: a renamed field or a typo in a shipped config fails here, not in a user's run."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest
import yaml

from fcbv.config import REPO_ROOT

CONFIGS = REPO_ROOT / "configs"

#: The data-job subcommand that reads the configs of each folder (fit configs sit at the top).
FOLDER_COMMANDS = {"collect": "collect", "data": "data pools", "eval": "evaluate", "sim": "demo"}


def _relative(path: Path) -> str:
    return path.relative_to(REPO_ROOT).as_posix() if path.is_relative_to(REPO_ROOT) else str(path)


def _header_commands(path: Path) -> list[str]:
    """The shell commands quoted in a config's leading comment, continuation lines joined."""
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    return re.split(r"(?<!\\)\n", "\n".join(lines).replace("\\\n", " "))


def fit_chain(path: Path) -> list[str]:
    """The ``--config`` files of the ``fcbv fit`` command a fit config documents, or the file
    alone when it is a whole config (has a ``model``)."""
    name = _relative(path)
    for line in _header_commands(path):
        for command in re.findall(r"fcbv fit ((?:--config \S+\s*)+)", line):
            chain = re.findall(r"--config (\S+)", command)
            chain = [c.rstrip("`.,)") for c in chain]
            if name in chain:
                return chain
    if "model" in (yaml.safe_load(path.read_text()) or {}):
        return [name]
    raise AssertionError(f"{name}: an overlay config whose header names no `fcbv fit --config ...` command containing it")


def _data_command(path: Path) -> str:
    folder = path.parent.name
    if folder == "collect" and "source" in (yaml.safe_load(path.read_text()) or {}):
        return "data relabel"
    return FOLDER_COMMANDS[folder]


FIT_CONFIGS = sorted(CONFIGS.glob("*.yaml"))
DATA_CONFIGS = sorted(p for p in CONFIGS.glob("*/*.yaml"))


def test_every_shipped_config_is_covered() -> None:
    assert len(FIT_CONFIGS) >= 10 and len(DATA_CONFIGS) >= 20
    assert {p.parent.name for p in DATA_CONFIGS} <= set(FOLDER_COMMANDS), "a configs/ folder without a command"


@pytest.mark.parametrize("path", FIT_CONFIGS, ids=lambda p: p.name)
def test_fit_configs_parse_as_their_documented_command(path: Path, monkeypatch) -> None:
    from fcbv.cli import main

    monkeypatch.chdir(REPO_ROOT)
    chain = fit_chain(path)
    args = ["fit", *[a for c in chain for a in ("--config", c)], "--print_config"]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(args)
        except SystemExit as stop:
            code = stop.code
    assert code in (0, None), f"fcbv {' '.join(args)}:\n{err.getvalue()[-1500:]}"
    resolved = yaml.safe_load(out.getvalue())
    assert {"trainer", "model", "data"} <= set(resolved), sorted(resolved)


@pytest.mark.parametrize("path", DATA_CONFIGS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_data_and_evaluation_configs_parse_and_pass_their_range_checks(path: Path) -> None:
    from fcbv.cli import SUBCOMMANDS, parse_subcommand

    name = _data_command(path)
    settings = parse_subcommand(name, ["--config", str(path)])[SUBCOMMANDS[name].config_group]
    given = yaml.safe_load(path.read_text())
    for key, value in given.items():
        if not isinstance(value, (dict, list)):
            assert getattr(settings, key) == value, f"{_relative(path)}: {key}"


def test_the_header_parser_finds_overlays_and_whole_configs(tmp_path: Path) -> None:
    assert fit_chain(CONFIGS / "fcbv-cpu-long.yaml") == ["configs/fcbv-cpu.yaml", "configs/fcbv-cpu-long.yaml"]
    assert fit_chain(CONFIGS / "fcbv.yaml") == ["configs/fcbv.yaml"]
    overlay = tmp_path / "overlay.yaml"
    overlay.write_text("# an overlay that says nothing of how to use it\ntrainer: {max_epochs: 1}\n")
    with pytest.raises(AssertionError, match="names no `fcbv fit --config ...` command"):
        fit_chain(overlay)
    overlay.write_text(f"# two lines:\n#   fcbv fit --config configs/fcbv.yaml \\\n#     --config {overlay}\ntrainer: {{max_epochs: 1}}\n")
    assert fit_chain(overlay) == ["configs/fcbv.yaml", str(overlay)]
