"""The shared names: one definition that the simulator's primitives, the networks, the data, the
numpy policy and the exports all agree with."""

from __future__ import annotations

import subprocess
import sys

from fcbv import vocabulary
from fcbv.data.datamodule import _HEAD_PIXELS
from fcbv.models.fcbv_net import PRIMITIVE_HEADS, PRIMITIVES
from fcbv.sim.primitives import Primitive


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
