"""The names every part of fcbv shares, in one place and in plain Python (no numpy, torch or
warp), so the numpy-only policy, the networks, the data and the exports agree on them.

- :data:`PRIMITIVE_NAMES`: the four primitives in the order of the primitive head's logits and
  of a shard's ``primitive`` index; :class:`Primitive` is the same set as an enum (same values,
  same order), what actions carry.
- :data:`HEADS`: the four per-location Q heads in output order (paper: one Fling, two PickPlace
  and one Drag decoder).
- :data:`PRIMITIVE_HEADS`: which heads score a primitive's ``p1`` and ``p2`` (Done has none);
  :data:`PAIR_HEADS` the same as head indices.
- :data:`TWO_GRIPPER_PRIMITIVES`: the primitives whose ``p1`` and ``p2`` are two grippers at
  once (PickPlace's are one gripper's pick and place).
- :class:`Action`: what every policy returns and the environment executes, ``(primitive, p1,
  p2)`` in image pixels.
"""

from __future__ import annotations

import enum
import numbers
import struct
from dataclasses import dataclass

PRIMITIVE_NAMES: tuple[str, ...] = ("fling", "drag", "pick_place", "done")
HEADS: tuple[str, ...] = ("fling", "pick", "place", "drag")
PRIMITIVE_HEADS: dict[str, tuple[str, str]] = {"fling": ("fling", "fling"), "drag": ("drag", "drag"), "pick_place": ("pick", "place")}
PAIR_HEADS: dict[str, tuple[int, int]] = {p: (HEADS.index(a), HEADS.index(b)) for p, (a, b) in PRIMITIVE_HEADS.items()}
TWO_GRIPPER_PRIMITIVES: tuple[str, ...] = ("fling", "drag")


class Primitive(str, enum.Enum):
    """The paper's action set M = {Fling, Drag, PickPlace, Done}."""

    FLING = "fling"
    DRAG = "drag"
    PICK_PLACE = "pick_place"
    DONE = "done"

    @classmethod
    def parse(cls, value: "Primitive | str | int") -> "Primitive":
        if isinstance(value, Primitive):
            return value
        if isinstance(value, numbers.Integral) and 0 <= int(value) < len(cls):
            return list(cls)[int(value)]
        if isinstance(value, str):
            key = value.strip().lower().replace("-", "_").replace("&", "_")
            aliases = {"pickplace": "pick_place", "pick_and_place": "pick_place"}
            key = aliases.get(key, key)
            for member in cls:
                if member.value == key:
                    return member
        valid = ", ".join(m.value for m in cls)
        raise ValueError(f"unknown primitive {value!r}; expected one of: {valid} (or an index 0-{len(cls) - 1})")


assert tuple(p.value for p in Primitive) == PRIMITIVE_NAMES


def _float32(value: float) -> float:
    """``value`` rounded to the nearest float32, as datasets store pixels."""
    return struct.unpack("f", struct.pack("f", value))[0]


@dataclass(frozen=True)
class Action:
    """A bimanual action ``(primitive, p1, p2)``; pixels are continuous ``(u, v)``.

    ``p1`` and ``p2`` are kept at float32 precision, as datasets store them, so a recorded
    action replays exactly. Fling and Drag: the two grippers' pixels; PickPlace: the pick and
    the place pixel of one gripper; Done: ignored.
    """

    primitive: Primitive | str
    p1: tuple[float, float] = (0.0, 0.0)
    p2: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "primitive", Primitive.parse(self.primitive))
        for name in ("p1", "p2"):
            given = getattr(self, name)
            try:
                pixel = tuple(_float32(float(v)) for v in given)
            except (TypeError, ValueError, OverflowError):
                pixel = ()
            if len(pixel) != 2:
                raise ValueError(f"Action.{name} must be a pixel (u, v) of two numbers, got {given!r}")
            object.__setattr__(self, name, pixel)

    def to_dict(self) -> dict:
        return {"primitive": self.primitive.value, "p1": list(self.p1), "p2": list(self.p2)}
