"""The shared names: one definition that the simulator's primitives, the networks, the data, the
numpy policy and the exports all agree with."""

from __future__ import annotations

import subprocess
import sys

from fcbv import vocabulary
from fcbv.data.datamodule import _HEAD_PIXELS
from fcbv.models.fcbv_net import PRIMITIVE_HEADS, PRIMITIVES
from fcbv.vocabulary import Primitive


def test_primitive_names_are_the_simulators_primitives_in_logit_order() -> None:
    assert tuple(p.value for p in Primitive) == vocabulary.PRIMITIVE_NAMES
    assert tuple(p.value for p in PRIMITIVES) == vocabulary.PRIMITIVE_NAMES


def test_pair_heads_name_the_heads_each_primitive_uses() -> None:
    assert vocabulary.PAIR_HEADS == {"fling": (0, 0), "drag": (3, 3), "pick_place": (1, 2)}
    assert {p.value: heads for p, heads in PRIMITIVE_HEADS.items()} == vocabulary.PRIMITIVE_HEADS
    # the heatmap targets put p1 and p2 on the same heads the policy reads them from
    assert {p.value: tuple(sorted(h)) for p, h in _HEAD_PIXELS.items() if h} == \
        {p: tuple(sorted(set(heads))) for p, heads in vocabulary.PRIMITIVE_HEADS.items()}
    assert set(vocabulary.TWO_GRIPPER_PRIMITIVES) < set(vocabulary.PRIMITIVE_NAMES)


def test_the_vocabulary_imports_nothing_heavy() -> None:
    code = ("import sys, fcbv.vocabulary; heavy = [m for m in ('numpy', 'torch', 'warp', 'trimesh') if m in sys.modules]; "
            "print(heavy); sys.exit(1 if heavy else 0)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


def test_actions_keep_pixels_at_the_float32_precision_datasets_store() -> None:
    import numpy as np
    import pytest

    from fcbv.vocabulary import Action

    u, v = 100.123456789, np.float64(3.3)
    action = Action("pick-and-place", (u, v), np.array([1.0, 2.0]))
    assert action.primitive is Primitive.PICK_PLACE
    assert action.p1 == (float(np.float32(u)), float(np.float32(v))) and action.p1 != (u, float(v))
    assert Action(action.primitive, *[np.asarray(p, dtype=np.float32) for p in (action.p1, action.p2)]) == action
    assert Action(np.int64(3)).primitive is Primitive.DONE
    for bad in ((1.0, 2.0, 3.0), 5.0, ("a", "b"), np.zeros((2, 2))):
        with pytest.raises(ValueError, match=r"Action.p2 must be a pixel \(u, v\)"):
            Action("fling", (0, 0), bad)
    with pytest.raises(ValueError, match="unknown primitive 'jump'"):
        Action("jump")


def test_actions_carry_optional_3d_points_that_are_checked_and_round_trip() -> None:
    import numpy as np
    import pytest

    from fcbv.vocabulary import Action

    fling = Action("fling", (10, 20), (30, 20), points=np.array([[0.1, 0.2, 0.03], [-0.3, 0.2, 0.01]]))
    assert fling.points == ((float(np.float32(0.1)), float(np.float32(0.2)), float(np.float32(0.03))),
                            (float(np.float32(-0.3)), float(np.float32(0.2)), float(np.float32(0.01))))
    assert fling.to_dict()["points"] == [list(p) for p in fling.points] and Action(**fling.to_dict()) == fling
    plain = Action("drag", (1, 2), (3, 4))
    assert plain.points is None and "points" not in plain.to_dict() and Action(**plain.to_dict()) == plain
    pick = Action("pick_place", (1, 2), (3, 4), points=[(0.0, 0.1, 0.02), None])  # places under p2
    assert pick.points[1] is None and Action(**pick.to_dict()) == pick
    assert Action("pick_place", (1, 2), (3, 4), points=[(0.0, 0.1, 0.02), (0.3, 0.1, 0.0)]).points[1] == (
        float(np.float32(0.3)), float(np.float32(0.1)), 0.0)
    for bad, message in [
        ([(0.0, 0.0, 0.0)], r"Action.points must be two points \(first, second\) or None, got \[\(0.0, 0.0, 0.0\)\]"),
        ("ab", r"Action.points must be two points"),
        (5, r"Action.points must be two points .* got 5"),
        ([(0.0, 0.0), (0.0, 0.0, 0.0)], r"Action.points\[0\] must be a 3D point \(x, y, z\) .* got \(0.0, 0.0\)"),
        ([(0.0, 0.0, 0.0), (0.0, float("nan"), 0.0)], r"Action.points\[1\] must be a 3D point .* got \(0.0, nan, 0.0\)"),
        ([(0.0, 0.0, 0.0), ("x", 0.0, 0.0)], r"Action.points\[1\] must be a 3D point"),
        ([(0.0, 0.0, 0.0), None], r"Action.points\[1\]: fling grasps with both grippers"),
    ]:
        with pytest.raises(ValueError, match=message):
            Action("fling", (0, 0), (1, 1), points=bad)
    with pytest.raises(ValueError, match="Action.points: done grasps nothing"):
        Action("done", points=[(0.0, 0.0, 0.0), None])
