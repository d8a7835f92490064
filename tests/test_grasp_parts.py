"""examples/grasp_parts.py: where a policy's grasps land on the garment's flat pattern."""

from __future__ import annotations

import numpy as np
import pytest

from fcbv.sim.env import GarmentEnv
from fakes import load_example


@pytest.fixture(scope="module")
def grasp_parts():
    return load_example("grasp_parts")


def test_an_oracle_fling_by_its_shoulders_is_read_as_both_shoulders(grasp_parts, coarse_config) -> None:
    """The oracle flings a crumpled top by landmark vertices; the rows name those landmarks, the
    grasps' flat-pattern positions are those landmarks' vertices', and coverage is chained."""
    from fcbv.policy.oracle import FLING_PAIRS, OraclePolicy

    env = GarmentEnv(coarse_config)
    rows = grasp_parts.rollout(OraclePolicy(), env, [(0, 1)], max_actions=1)
    assert len(rows) == 1 and rows[0]["primitive"] == "fling"
    parts = rows[0]["parts"]
    names = tuple(p["landmark"] for p in parts)
    assert names in FLING_PAIRS  # a landmark pair, one grasp on each side
    garment = env.batch.garments[0]
    for part in parts:
        assert part["vertex"] in set(garment.labels[part["landmark"]].tolist())  # grasped the landmark itself
    assert rows[0]["width"] > 0.05
    assert rows[0]["after"] == pytest.approx(float(env.coverage[0]))  # the row holds the state it left


def test_summary_counts_landmark_pairs_with_sides_merged_and_their_gains(grasp_parts) -> None:
    part = lambda name: {"landmark": name}
    rows = [
        {"garment": 1, "seed": 0, "primitive": "fling", "before": 0.4, "after": 0.6, "width": 0.3,
         "parts": [part("left_shoulder"), part("right_shoulder")]},
        {"garment": 1, "seed": 0, "primitive": "fling", "before": 0.6, "after": 0.6, "width": 0.9,
         "parts": [part("right_cuff"), part("left_cuff")]},
        {"garment": 2, "seed": 0, "primitive": "fling", "before": 0.5, "after": 0.9, "width": 0.5,
         "parts": [part("left_shoulder"), part("right_shoulder")]},
        {"garment": 2, "seed": 0, "primitive": "done", "before": 0.9, "after": 0.9},
    ]
    text = grasp_parts.summary(rows)
    assert "fling: 3 actions, mean gain +0.200, median width 0.50 m" in text
    assert "shoulder+shoulder      2  gain +0.300" in text
    assert "cuff+cuff              1  gain +0.000" in text
    assert "episodes: 2, end coverage mean 0.750, ending >= 0.80: 1" in text


def test_landmark_of_is_the_nearest_mean_position(grasp_parts) -> None:
    marks = {"a": np.array([0.0, 0.0]), "b": np.array([1.0, 0.0])}
    assert grasp_parts.landmark_of(np.array([0.8, 0.1]), marks)[0] == "b"
    assert grasp_parts.landmark_of(np.array([0.2, 0.0]), marks) == ("a", pytest.approx(0.2))
