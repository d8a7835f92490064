"""examples/fling_label_noise.py: how much of a Fling's outcome the grasp pair decides."""

from __future__ import annotations

import numpy as np
import pytest

from fcbv.sim.env import GarmentEnv
from fakes import load_example


@pytest.fixture(scope="module")
def noise():
    return load_example("fling_label_noise")


def rows_of(values: np.ndarray) -> list[dict]:
    """Rows of :func:`state_rollouts`'s layout from a ``(starts, pairs, rollouts)`` array of
    coverage changes (reward = twice the change)."""
    return [{"garment": s, "seed": 0, "pair": m, "rollout": r, "before": 0.5, "after": 0.5 + float(v), "reward": 2 * float(v)}
            for s, start in enumerate(values) for m, pair in enumerate(start) for r, v in enumerate(pair)]


def test_outcomes_set_by_the_pair_alone_are_explained_by_it(noise) -> None:
    pair_effect = np.random.default_rng(0).normal(0.0, 0.1, (5, 6, 1))
    stats = noise.label_noise(rows_of(np.repeat(pair_effect, 5, axis=2)))
    for s in stats.values():
        assert s["icc"] == pytest.approx(1.0) and s["within_sd"] == pytest.approx(0.0, abs=1e-12)
        assert s["retest_r"] == pytest.approx(1.0) and s["best_agrees"] == 1.0 and s["repeat_max_abs"] == 0.0
    assert stats["dcov"]["between_sd"] == pytest.approx(pair_effect.std(), rel=0.25)
    assert stats["reward"]["between_sd"] == pytest.approx(2 * stats["dcov"]["between_sd"])


def test_outcomes_unrelated_to_the_pair_are_not_explained_by_it(noise) -> None:
    rng = np.random.default_rng(1)
    stats = noise.label_noise(rows_of(rng.normal(0.0, 0.1, (40, 6, 5))))["dcov"]
    assert stats["icc"] < 0.1 and abs(stats["retest_r"]) < 0.15
    assert stats["within_sd"] == pytest.approx(0.1, rel=0.1)
    assert stats["repeat_max_abs"] > 0  # rollouts 0 and 1 differ: a simulator that does not repeat itself shows


def test_a_moved_grasp_stays_within_the_jitter_on_another_point(noise) -> None:
    rng = np.random.default_rng(2)
    points = rng.uniform(0.0, 0.1, (500, 3))  # dense: every point has neighbours within 2 cm
    for _ in range(20):
        pair = tuple(int(i) for i in rng.choice(500, 2, replace=False))
        moved = noise.moved_pair(points, pair, 0.02, rng)
        for a, b in zip(pair, moved):
            assert a != b and np.linalg.norm(points[a] - points[b]) <= 0.02
    lonely = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    assert noise.moved_pair(lonely, (0, 1), 0.02, rng) == (0, 1)  # no neighbour: kept


def test_a_start_repeats_its_drawn_pairs_exactly_in_the_simulator(noise, coarse_config) -> None:
    """Rollouts 0 and 1 of a pair are the same Fling from copies of one state, and the simulator
    repeats it to the digit; the moved rollouts grasp within the jitter."""
    env, side = GarmentEnv(coarse_config), GarmentEnv(coarse_config)
    rows = noise.state_rollouts(env, side, garment=0, seed=1, pairs=1, rollouts=3, jitter=0.03, min_width=0.1)
    assert [r["rollout"] for r in rows] == [0, 1, 2] and len({r["before"] for r in rows}) == 1
    assert rows[0]["after"] == rows[1]["after"] and rows[0]["grasps"] == rows[1]["grasps"]
    for drawn, moved in zip(rows[0]["grasps"], rows[2]["grasps"]):
        assert np.linalg.norm(np.subtract(drawn, moved)) <= 0.03
