"""The names every part of fcbv shares, in one place and in plain Python (no numpy, torch or
warp), so the numpy-only policy, the networks, the data and the exports agree on them.

- :data:`PRIMITIVE_NAMES`: the four primitives in the order of the primitive head's logits and
  of a shard's ``primitive`` index (:class:`fcbv.sim.primitives.Primitive` has the same values
  in the same order).
- :data:`HEADS`: the four per-location Q heads in output order (paper: one Fling, two PickPlace
  and one Drag decoder).
- :data:`PRIMITIVE_HEADS`: which heads score a primitive's ``p1`` and ``p2`` (Done has none);
  :data:`PAIR_HEADS` the same as head indices.
- :data:`TWO_GRIPPER_PRIMITIVES`: the primitives whose ``p1`` and ``p2`` are two grippers at
  once (PickPlace's are one gripper's pick and place).
"""

from __future__ import annotations

PRIMITIVE_NAMES: tuple[str, ...] = ("fling", "drag", "pick_place", "done")
HEADS: tuple[str, ...] = ("fling", "pick", "place", "drag")
PRIMITIVE_HEADS: dict[str, tuple[str, str]] = {"fling": ("fling", "fling"), "drag": ("drag", "drag"), "pick_place": ("pick", "place")}
PAIR_HEADS: dict[str, tuple[int, int]] = {p: (HEADS.index(a), HEADS.index(b)) for p, (a, b) in PRIMITIVE_HEADS.items()}
TWO_GRIPPER_PRIMITIVES: tuple[str, ...] = ("fling", "drag")
