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
  p2)`` in image pixels, optionally with the 3D points the policy chose (``points``).
"""

from __future__ import annotations

import enum
import math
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


#: A 3D point ``(x, y, z)`` in metres, in the world (table) frame: z up, the table at z = 0.
Point = tuple[float, float, float]


@dataclass(frozen=True)
class Action:
    """A bimanual action ``(primitive, p1, p2)``; pixels are continuous ``(u, v)``.

    ``p1`` and ``p2`` are kept at float32 precision, as datasets store them, so a recorded
    action replays exactly. Fling and Drag: the two grippers' pixels; PickPlace: the pick and
    the place pixel of one gripper; Done: ignored.

    ``points`` optionally says where, in 3D, the action grasps, so that the environment need not
    find it from the pixels (by casting the camera ray through each pixel onto the garment):
    world metres ``(x, y, z)``, float32 like the pixels. Fling and Drag: the two grasp points,
    both given. PickPlace: the pick point, then the place target on the table or ``None``; of a
    target only ``x, y`` are used (what is picked is laid down above that table point), and
    ``None`` places at the table point under ``p2``, as without points. Done: no points.
    ``None`` (the default): every point comes from the pixels. The pixels stay the action's
    record either way (datasets store them, and the training labels are drawn on them), so they
    should show the points: the points' projections into the observation.
    """

    primitive: Primitive | str
    p1: tuple[float, float] = (0.0, 0.0)
    p2: tuple[float, float] = (0.0, 0.0)
    points: tuple[Point, Point | None] | None = None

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
        if self.points is not None:
            object.__setattr__(self, "points", _action_points(self.primitive, self.points))

    def to_dict(self) -> dict:
        """``primitive``, ``p1``, ``p2`` and, only when given, ``points``; ``Action(**d)`` reads it back."""
        out = {"primitive": self.primitive.value, "p1": list(self.p1), "p2": list(self.p2)}
        if self.points is not None:
            out["points"] = [None if p is None else list(p) for p in self.points]
        return out


def _point(given, where: str) -> Point:
    """``given`` as three finite float32-rounded numbers, else a ``ValueError`` naming ``where``."""
    try:
        point = tuple(_float32(float(v)) for v in given)
    except (TypeError, ValueError, OverflowError):
        point = ()
    if len(point) != 3 or not all(math.isfinite(v) for v in point):
        raise ValueError(f"{where} must be a 3D point (x, y, z) of three finite numbers in metres, got {given!r}")
    return point


def _action_points(primitive: Primitive, given) -> tuple[Point, Point | None]:
    """An action's ``points`` checked against its primitive (see :class:`Action`)."""
    if primitive is Primitive.DONE:
        raise ValueError(f"Action.points: done grasps nothing and takes no points (None), got {given!r}")
    try:
        pair = list(given)
    except TypeError:
        pair = None
    if pair is None or len(pair) != 2 or isinstance(given, (str, bytes)):
        raise ValueError(f"Action.points must be two points (first, second) or None, got {given!r}")
    first = _point(pair[0], "Action.points[0]")
    if pair[1] is None:
        if primitive is not Primitive.PICK_PLACE:
            raise ValueError(f"Action.points[1]: {primitive.value} grasps with both grippers, so it needs both points, "
                             f"got {given!r}")
        return first, None
    return first, _point(pair[1], "Action.points[1]")
