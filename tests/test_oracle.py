"""The oracle annotator: decisions on hand-made states and its flat-pattern alignment."""

from __future__ import annotations

import numpy as np
import pytest

from fcbv.policy.oracle import OraclePolicy
from fcbv.policy.oracle import Oracle, OracleConfig, _rigid_fit_2d
from fcbv.sim.env import GarmentEnv


@pytest.fixture(scope="module")
def env(coarse_config) -> GarmentEnv:
    return GarmentEnv(coarse_config)


def test_flat_garment_is_done(env) -> None:
    env.reset([0, 3], seed=0, crumpled=False)
    assert [a.primitive.value for a in Oracle(env).act()] == ["done", "done"]


def test_crumpled_garment_is_flung_by_two_separated_visible_points(env) -> None:
    env.reset([0, 3, 5, 7], seed=[1, 2, 3, 4])
    crumpled = env.coverage < Oracle(env).config.fling_below
    assert crumpled.sum() >= 2, env.coverage
    for b, action in enumerate(Oracle(env).act()):
        if not crumpled[b]:
            continue
        assert action.primitive.value == "fling"
        p1, p2 = np.array(action.p1), np.array(action.p2)
        assert np.linalg.norm(p1 - p2) > 5.0  # pixels
    pixels = np.array([[a.p1, a.p2] for a in Oracle(env).act()])
    _, hit = env.raycast_each(pixels)
    assert hit[crumpled].all(), "a fling grasp must land on the garment"


def test_drag_below_drags_a_half_open_garment_open_by_two_visible_points(env) -> None:
    env.reset([0, 3, 5, 7], seed=[1, 2, 3, 4])
    below = (env.coverage >= 0.1) & (env.coverage < 0.9)
    assert below.sum() >= 2, env.coverage
    default = Oracle(env, OracleConfig(fling_below=0.1)).act()  # drag_below 0: flaps first, as before
    actions = Oracle(env, OracleConfig(fling_below=0.1, drag_below=0.9)).act()
    assert [a.primitive.value for a, b in zip(actions, below) if b] == ["drag"] * int(below.sum())
    assert any(d.primitive.value == "pick_place" for d, b in zip(default, below) if b)
    pixels = np.array([[a.p1, a.p2] for a in actions])
    _, hit = env.raycast_each(pixels)
    assert hit[below].all(), "both drag grasps must land on the garment"


def fold_left_flap(env) -> float:
    """Fold the left 30 % of garment 0 over onto the rest, like a closed book cover; the hinge x."""
    env.reset([0], seed=0, crumpled=False)
    q = env.sim.rest_state()
    x = q[:, 0]
    hinge = x.min() + 0.3 * (x.max() - x.min())
    flap = x < hinge
    q[flap, 0] = 2 * hinge - x[flap]
    q[flap, 2] = q[flap, 2].max() + 0.03 + (q[flap, 2] - q[flap, 2].min())
    env.sim.reset(q)
    env.coverage = env.current_coverage()
    return hinge


def test_a_folded_flap_is_picked_and_laid_back(env) -> None:
    hinge = fold_left_flap(env)
    assert env.coverage[0] < 0.9
    action = Oracle(env).act()[0]
    assert action.primitive.value == "pick_place"
    pick = env.camera.pixel_rays(np.array([action.p1]))[0][0]  # a point on the ray through p1
    place_world = env.table_points(np.array([action.p2]))[0]
    # the pick lies on the flap (right of the hinge now) and the place back where it came from
    assert pick[0] > hinge - 0.02 and place_world[0] < hinge


def test_the_oracle_confined_to_garment_points_places_on_the_fold_or_mirrors_across_it(env) -> None:
    hinge = fold_left_flap(env)
    obs = env.observe()
    places = {}
    for rule in (None, "point", "mirror"):
        policy = OraclePolicy(place=rule)
        policy.reset(env)
        action = policy.act(obs)[0]
        assert action.primitive.value == "pick_place"
        places[rule] = np.asarray(action.p2)
    mask = obs[0].mask
    on_garment = {rule: bool(mask[int(p[1]), int(p[0])]) for rule, p in places.items()}
    assert on_garment == {None: False, "point": True, "mirror": False}
    table = {rule: env.table_points(p[None])[0] for rule, p in places.items()}
    assert abs(table["point"][0] - hinge) < 0.03  # the garment point nearest the flap's place lies on the fold
    assert table["mirror"][0] < hinge - 0.15 and abs(table["mirror"][0] - table[None][0]) < 0.03
    with pytest.raises(ValueError, match="oracle place"):
        OraclePolicy(place="table")


@pytest.mark.parametrize("mirrored", [False, True])
def test_rigid_fit_recovers_a_rotation_or_reflection(mirrored: bool) -> None:
    rng = np.random.default_rng(0)
    source = rng.normal(size=(50, 2))
    angle = 0.7
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    if mirrored:
        rotation = rotation @ np.diag([-1.0, 1.0])
    target = source @ rotation.T + np.array([0.3, -0.2])
    fit, shift = _rigid_fit_2d(source, target, mirrored)
    np.testing.assert_allclose(fit, rotation, atol=1e-9)
    np.testing.assert_allclose(shift, [0.3, -0.2], atol=1e-9)


def test_alignment_of_a_flipped_garment_has_no_residual(env) -> None:
    env.reset([0], seed=0, crumpled=False)
    garment = env.batch.garments[0]
    q = env.sim.rest_state().astype(np.float64)
    q[:, 0] = -q[:, 0] + 0.1  # back side up, shifted
    _, residual = Oracle(env).aligned_flat_positions(garment, q)
    assert residual.max() < 1e-5


def test_a_garment_without_landmarks_runs_with_every_policy_but_the_oracle(env, coarse_registry) -> None:
    """A loaded mesh may carry no landmarks (the loader derives none from a mesh of fewer than
    two openings): random and scripted actions act on it; the oracle, which flings by them, names
    what it misses and that it is the oracle that needs them."""
    import dataclasses

    from fcbv.policy.factory import make_policy, needed_landmarks
    from fcbv.policy.oracle import NEEDED_LANDMARKS
    from fcbv.sim.garments import GarmentError
    from fcbv.sim.scripted import ScriptedPolicy

    bare = dataclasses.replace(coarse_registry[3], name="bare", labels={}, garment_id=None, split="external")
    obs = env.reset([bare], seed=1)
    assert env.coverage[0] < OracleConfig().fling_below  # so the oracle would fling
    oracle = make_policy("oracle")
    oracle.reset(env)
    with pytest.raises(GarmentError) as info:
        oracle.act(obs)
    message = str(info.value)
    assert "garment 'bare' has no landmark(s) left_cuff, left_hem, left_shoulder, right_cuff, right_hem, right_shoulder" in message
    assert "the oracle (it flings and drags by them) needs them" in message
    assert needed_landmarks("oracle") == needed_landmarks("mixture") == NEEDED_LANDMARKS
    for name in ("random", "fcbv", "sim_sf", "ugm"):  # the learned policies act on observations alone
        assert needed_landmarks(name) == ()
    random = make_policy("random", seed=0)
    random.reset(env)
    obs, _, _, info = env.step(random.act(obs))
    obs, _, _, info = env.step([ScriptedPolicy().act(obs[0])])
    assert env.steps[0] == 2


def test_a_hidden_shoulder_is_stood_in_for_by_the_nearest_visible_cloth_within_reach(env) -> None:
    """With ``landmark_reach`` the oracle takes hold of a hidden landmark by the visible vertex
    nearest to it in the flat pattern (within reach); without it, it falls back to the next
    landmark pair (the hem corners)."""
    from fcbv.policy.oracle import FLING_PAIRS

    env.reset([0], seed=0, crumpled=False)
    garment = env.batch.garments[0]
    q = env.garment_positions()[0]
    rest = garment.vertices
    shoulder = garment.labels["left_shoulder"]
    near = np.linalg.norm(rest[:, None] - rest[None, shoulder], axis=-1).min(axis=1)
    visible = near > 0.03  # the shoulder and the cloth within 3 cm of it hidden
    plain = Oracle(env)
    assert plain._landmark_vertex(garment, q, visible, "left_shoulder") is None
    pair = plain._landmark_pair(garment, q, visible, FLING_PAIRS)
    assert set(pair) <= set(garment.labels["left_hem"]) | set(garment.labels["right_hem"])

    reaching = Oracle(env, OracleConfig(landmark_reach=0.10))
    stand_in = reaching._landmark_vertex(garment, q, visible, "left_shoulder")
    assert visible[stand_in] and 0.03 < near[stand_in] <= 0.10
    assert near[stand_in] == pytest.approx(near[visible].min())  # the nearest visible vertex
    first, second = reaching._landmark_pair(garment, q, visible, FLING_PAIRS)
    assert first == stand_in and second in set(garment.labels["right_shoulder"])
    # a landmark with a visible vertex of its own is taken as before
    assert reaching._landmark_vertex(garment, q, visible, "right_shoulder") == plain._landmark_vertex(garment, q, visible, "right_shoulder")
    # out of reach: no stand-in
    assert Oracle(env, OracleConfig(landmark_reach=0.02))._landmark_vertex(garment, q, visible, "left_shoulder") is None


def test_oracle_settings_out_of_range_are_refused_by_name() -> None:
    with pytest.raises(ValueError, match="OracleConfig.landmark_reach must be >= 0"):
        OracleConfig(landmark_reach=-0.1)
    with pytest.raises(ValueError, match="OracleConfig.fling_below must be"):
        OracleConfig(fling_below=1.5)
