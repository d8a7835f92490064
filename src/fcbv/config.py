"""Config helpers: range checks of numeric fields, dataclass <-> plain dict / YAML, and locating
the shipped ``configs/`` files.

``configs/sim/default.yaml`` is :func:`dataclass_yaml` of ``SimConfig()``
(:func:`fcbv.sim.env.write_default_sim_yaml` regenerates it; ``tests/test_cli.py`` fails when
the file and the dataclass defaults disagree).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import numbers
import operator
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

#: Repository root when fcbv runs from a source checkout (editable install).
REPO_ROOT = Path(__file__).resolve().parents[2]
#: Where a built wheel keeps the checkout's ``configs/`` and ``checkpoints/`` (setup.py copies them
#: in): ``fcbv/_data/`` inside the installed package, read through importlib.resources.
PACKAGE_DATA = "_data"


def is_checkout() -> bool:
    """Whether fcbv runs from a source checkout (its pyproject.toml beside ``src/``)."""
    return (REPO_ROOT / "pyproject.toml").is_file() and (REPO_ROOT / "src" / "fcbv").is_dir()


def resource(relative: str | Path) -> Path | None:
    """A file the project ships (``configs/sim/demo.yaml``, ``checkpoints/manifest.json``): the
    source checkout's when fcbv runs from one, else the installed package's copy
    (:data:`PACKAGE_DATA`); ``None`` if neither has it."""
    relative = Path(relative)
    if is_checkout():
        candidate = REPO_ROOT / relative
        return candidate if candidate.exists() else None
    from importlib.resources import as_file, files

    traversable = files("fcbv").joinpath(PACKAGE_DATA, *relative.parts)
    if not traversable.is_file() and not traversable.is_dir():
        return None
    with as_file(traversable) as path:  # a real path for an installed (unzipped) wheel
        return Path(path)


def plain(value: Any) -> Any:
    """Dataclasses -> dicts, tuples -> lists, numpy scalars -> Python: what YAML holds."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        return value.item()
    return value


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_BOUND = re.compile(rf"(>=|<=|>|<)\s*({_NUMBER})")
_INTERVAL = re.compile(rf"({_NUMBER})\.\.({_NUMBER})")
_COMPARE = {">": operator.gt, ">=": operator.ge, "<": operator.lt, "<=": operator.le}

_Condition = tuple[str, Callable[[float], bool]]


def _parse_rule(rule: str) -> tuple[bool, list[_Condition]]:
    """``rule`` -> (is it a ``range`` rule, [(description, test), ...])."""
    text = rule.strip()
    is_range = text.startswith("range")
    conditions: list[_Condition] = []
    for part in text.removeprefix("range").split(" and "):
        part = part.strip()
        if match := _INTERVAL.fullmatch(part):
            low, high = float(match[1]), float(match[2])
            conditions.append((f"in [{match[1]}, {match[2]}]", lambda x, low=low, high=high: low <= x <= high))
        elif match := _BOUND.fullmatch(part):
            compare, bound = _COMPARE[match[1]], float(match[2])
            conditions.append((f"{match[1]} {match[2]}", lambda x, compare=compare, bound=bound: compare(x, bound)))
        else:
            raise ValueError(f"unknown range rule {rule!r}")
    return is_range, conditions


def _satisfies(value: Any, conditions: list[_Condition]) -> bool:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    if not isinstance(value, numbers.Integral) and not math.isfinite(value):
        return False
    return all(test(value) for _, test in conditions)


def check_ranges(config: Any, **rules: str) -> None:
    """Raise ``ValueError`` unless every field named in ``rules`` satisfies its rule.

    Called from a config dataclass's ``__post_init__``, e.g.
    ``check_ranges(self, num_points=">=1", inside_mix="0..1", drop_height="range>0")``.
    The error names class, field, rule and value:
    ``CameraConfig.num_points must be >= 1, got -5``.

    Rule grammar::

        rule      := ["range"] condition (" and " condition)*
        condition := (">" | ">=" | "<" | "<=") NUMBER     e.g. ">0", ">=1", "<180"
                   | NUMBER ".." NUMBER                     closed interval, e.g. "0..1"

    A ``range`` rule takes a ``(low, high)`` pair: both ends must satisfy the conditions and
    ``low <= high``. A plain rule on a tuple or list applies to every element. Non-numbers
    (``bool`` included) and non-finite floats (nan, inf) fail every rule.
    """
    cls = type(config).__name__
    for name, rule in rules.items():
        value = getattr(config, name)
        is_range, conditions = _parse_rule(rule)
        wanted = " and ".join(description for description, _ in conditions)
        if is_range:
            ok = (
                isinstance(value, (tuple, list))
                and len(value) == 2
                and all(_satisfies(end, conditions) for end in value)
                and value[0] <= value[1]
            )
            wanted = f"a (low, high) range with low <= high and both ends {wanted}"
        else:
            items = value if isinstance(value, (tuple, list)) else (value,)
            ok = all(_satisfies(item, conditions) for item in items)
        if not ok:
            raise ValueError(f"{cls}.{name} must be {wanted}, got {value!r}")


def _field_comments(cls: type) -> dict[str, str]:
    """Field name -> its comment in the class source (the trailing ``# ...``, else the comment
    lines right above the field)."""
    try:
        lines = inspect.getsource(cls).splitlines()
    except (OSError, TypeError):
        return {}
    comments: dict[str, str] = {}
    above: list[str] = []
    pattern = re.compile(r"^\s{4}(\w+)\s*:[^#]*?(?:#\s*(.*))?$")
    last: str | None = None
    for line in lines[1:]:
        stripped = line.strip()
        if stripped.startswith("#   ") and last in comments:  # continuation of the last field's comment
            comments[last] += " " + stripped[1:].strip()
            continue
        if stripped.startswith("#"):
            above.append(stripped.lstrip("#").strip())
            last = None
            continue
        match = pattern.match(line)
        last = None
        if match and not stripped.startswith(("def ", "@")):
            text = match.group(2) or " ".join(above)
            if text:
                comments[match.group(1)] = text
                last = match.group(1)
        if stripped and not line.startswith(" " * 8):
            above = []
    return comments


def _flow(value: Any) -> str:
    return yaml.safe_dump(value, default_flow_style=True, width=10_000, sort_keys=False).strip().removesuffix("...").strip()


def dataclass_yaml(config: Any, indent: int = 0) -> str:
    """``config`` (a dataclass instance) as commented YAML: one line per field, nested
    dataclasses as sections, each field carrying its comment from the source."""
    comments = _field_comments(type(config))
    pad = "  " * indent
    out: list[str] = []
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        note = comments.get(f.name)
        if dataclasses.is_dataclass(value):
            if note:
                out.append(f"{pad}# {note}")
            out.append(f"{pad}{f.name}:")
            out.append(dataclass_yaml(value, indent + 1).rstrip("\n"))
            continue
        line = f"{pad}{f.name}: {_flow(plain(value))}"
        out.append(f"{line}  # {note}" if note else line)
    return "\n".join(out) + "\n"


def find_config(relative: str | Path) -> Path | None:
    """``relative`` (e.g. ``configs/sim/demo.yaml``) in the working directory, else the copy fcbv
    ships (:func:`resource`: the source checkout's, or the installed package's); ``None`` if
    none has it."""
    candidate = Path.cwd() / relative
    if candidate.is_file():
        return candidate
    shipped = resource(relative)
    return shipped if shipped is not None and shipped.is_file() else None
