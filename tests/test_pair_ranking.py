"""examples/pair_ranking.py: grouping a branching dataset by state and scoring rankings."""

from __future__ import annotations

import numpy as np
import pytest

from fcbv.vocabulary import Primitive
from fakes import load_example


@pytest.fixture(scope="module")
def pair_ranking():
    return load_example("pair_ranking")


def test_states_group_the_fling_and_drag_pairs_of_one_episode_step(pair_ranking) -> None:
    fling, drag, done = (list(Primitive).index(p) for p in (Primitive.FLING, Primitive.DRAG, Primitive.DONE))
    data = {"episode": np.array([0, 0, 0, 0, 1, 1, 1, 2]), "step": np.array([0, 0, 0, 1, 0, 0, 0, 0]),
            "primitive": np.array([fling, fling, fling, drag, drag, drag, done, fling])}
    groups = pair_ranking.states(data, min_pairs=2)
    assert [g.tolist() for g in groups] == [[0, 1, 2], [4, 5]]  # a lone pair and the Done are left out


def test_ranking_scores_a_perfect_a_reversed_and_a_constant_order(pair_ranking) -> None:
    gains = [np.array([0.1, 0.3, 0.2]), np.array([0.0, 0.5, 0.4, 0.1])]
    perfect = pair_ranking.ranking([g * 2 for g in gains], gains)
    assert perfect["spearman"]["mean"] == pytest.approx(1.0)
    assert perfect["best_scored_minus_mean_gain"]["mean"] == pytest.approx(np.mean([0.3 - 0.2, 0.5 - 0.25]))
    reversed_ = pair_ranking.ranking([-g for g in gains], gains)
    assert reversed_["spearman"]["mean"] == pytest.approx(-1.0)
    flat = pair_ranking.ranking([np.zeros(3), np.array([1.0, 0, 0, 0])], gains)
    assert flat["spearman"]["n"] == 1  # a state whose scores do not vary has no rank correlation
