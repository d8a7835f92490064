"""The policy: candidates, pair scoring, argmax, and the model in the collector."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from fcbv.policy.select import (PAIR_HEADS, PolicyConfig, SelectingPolicy, best_pair, choose_candidates, decision_action, farthest_pair,
                                place_pixel)
from fcbv.policy.torch_backend import EnsembleBackend, torch_policy
from fcbv.vocabulary import Primitive
from fakes import fake_batch, trained_checkpoint


class FixedBackend:
    """Hand-made scores: NN_Q value = sum of the two descriptors' first entries (their Q)."""

    def __init__(self, logits, q):
        self.logits, self.q = np.asarray(logits, np.float32), np.asarray(q, np.float32)

    def scores(self, points, colors, pixels):
        b, n = points.shape[:2]
        d = np.zeros((b, 4, n, 11), np.float32)
        d[..., 0] = self.q
        return {"logits": np.tile(self.logits, (b, 1)), "q": np.tile(self.q, (b, 1, 1)), "descriptors": d}

    def pair_values(self, first, second):
        return first[:, 0] + second[:, 0]


def observation(n: int = 6):
    pixels = np.array([[10.0 * i, 5.0] for i in range(n)], np.float32)
    return SimpleNamespace(points=np.column_stack([pixels / 100.0, np.zeros(n)]).astype(np.float32),
                           colors=np.zeros((n, 3), np.float32), pixels=pixels)


def test_choose_candidates_topk_and_stochastic() -> None:
    q = np.array([0.1, 3.0, -1.0, 2.0])
    assert choose_candidates(q, PolicyConfig(candidates=2, sampling="topk"), np.random.default_rng(0)).tolist() == [1, 3]
    draws = {tuple(sorted(choose_candidates(q, PolicyConfig(candidates=2, sampling="stochastic", temperature=5.0), np.random.default_rng(s))))
             for s in range(20)}
    assert len(draws) > 1 and all(len(set(d)) == 2 for d in draws)
    with pytest.raises(ValueError, match="sampling must be"):
        PolicyConfig(sampling="greedy")


def grid_observation(columns: int = 30, rows: int = 20) -> SimpleNamespace:
    """A flat ``0.3 x 0.2`` m garment: points 1 cm apart, 1 px apart on the image."""
    u, v = np.meshgrid(np.arange(columns, dtype=np.float32), np.arange(rows, dtype=np.float32))
    pixels = np.column_stack([u.ravel() + 40.0, v.ravel() + 40.0]).astype(np.float32)
    points = np.column_stack([0.01 * u.ravel(), 0.01 * v.ravel(), np.full(u.size, 0.01)]).astype(np.float32)
    return SimpleNamespace(points=points, colors=np.zeros_like(points), pixels=pixels)


def sharp_blob(points: np.ndarray, centre=(0.05, 0.05), sigma: float = 0.015) -> np.ndarray:
    """``(N,)`` a Q map with one sharp peak and a gentle slope away from it elsewhere."""
    d = np.linalg.norm(points[:, :2] - np.asarray(centre), axis=1)
    return (10.0 * np.exp(-0.5 * (d / sigma) ** 2) - 0.5 * d).astype(np.float32)


def pairwise(points: np.ndarray) -> np.ndarray:
    d = np.linalg.norm(points[:, None] - points[None], axis=-1)
    return d[~np.eye(len(points), dtype=bool)]


def test_spread_candidates_cover_the_garment_where_topk_stays_on_the_blob() -> None:
    obs = grid_observation()
    q = sharp_blob(obs.points)
    rng = np.random.default_rng(0)
    config = PolicyConfig()
    assert config.sampling == "spread"  # the default
    spread = choose_candidates(q, config, rng, points=obs.points)
    assert spread[0] == np.argmax(q) and 10 <= len(spread) <= config.candidates
    assert pairwise(obs.points[spread]).min() >= config.spread - 1e-6
    assert pairwise(obs.points[spread]).max() >= 0.3  # across the garment
    topk = choose_candidates(q, PolicyConfig(sampling="topk"), rng, points=obs.points)
    assert topk.tolist() == np.argsort(-q, kind="stable")[:32].tolist()  # as before: the 32 highest
    assert pairwise(obs.points[topk]).max() < config.min_grasp_width  # all on the blob
    valid = obs.points[:, 0] >= 0.15  # a mask: the right half only
    masked = choose_candidates(q, config, rng, valid, obs.points)
    assert valid[masked].all() and pairwise(obs.points[masked]).min() >= config.spread - 1e-6
    assert len(choose_candidates(q, PolicyConfig(spread=1.0), rng, points=obs.points)) == 1  # the garment is narrower
    with pytest.raises(ValueError, match="3D points"):
        choose_candidates(q, config, rng)
    with pytest.raises(ValueError, match="spread"):
        PolicyConfig(spread=-0.01)


@pytest.mark.parametrize("primitive", ["fling", "drag"])
def test_spread_candidates_give_a_fling_or_drag_off_the_blob(primitive: str) -> None:
    obs = grid_observation()
    q = np.zeros((4, len(obs.points)), np.float32)
    head = PAIR_HEADS[primitive][0]
    q[head] = sharp_blob(obs.points)
    policy = SelectingPolicy(FixedBackend([5, 0, 0, 0] if primitive == "fling" else [0, 5, 0, 0], q))
    decision = policy.decide([obs])[0]
    assert decision["primitive"] == primitive and np.argmax(q[head]) in decision["index"]
    width = np.linalg.norm(np.subtract(decision["p1_xyz"], decision["p2_xyz"]))
    assert width >= policy.config.min_grasp_width - 1e-6


def test_the_best_pair_respects_the_grasp_width_in_metres() -> None:
    q = np.zeros((4, 6), np.float32)
    q[0] = [0, 5, 4.9, 0, 0, 3]  # points 1 and 2 are best but only 0.1 m apart
    backend = FixedBackend([5, 0, 0, 0], q)
    obs = observation()
    d = backend.scores(obs.points[None], obs.colors[None], obs.pixels[None])["descriptors"][0]
    i, j, value = best_pair(np.arange(6), np.arange(6), d, obs.points, (0, 0), backend, min_width=0.15)
    assert {i, j} == {1, 5} and value == pytest.approx(8.0)
    i, j, _ = best_pair(np.arange(6), np.arange(6), d, obs.points, (0, 0), backend, min_width=0.05)
    assert {i, j} == {1, 2}
    i, j, _ = best_pair(np.arange(6), np.arange(6), d, obs.points, (0, 0), backend, min_width=0.0)
    assert i != j  # never one point twice, even without a width
    i, j, _ = best_pair(np.arange(6), np.arange(6), d, obs.points, (0, 0), backend, min_width=None)
    assert (i, j) == (1, 1)  # no width rule (PickPlace: one gripper's two moments)


def test_a_maximum_grasp_width_keeps_the_best_pair_narrower_where_one_fits() -> None:
    q = np.zeros((4, 6), np.float32)
    q[0] = [0, 5, 4.9, 0, 0, 3]  # points 0.1 m apart; the best pair at least 0.15 m apart is 1-5, 0.4 m
    backend = FixedBackend([5, 0, 0, 0], q)
    obs = observation()
    d = backend.scores(obs.points[None], obs.colors[None], obs.pixels[None])["descriptors"][0]
    i, j, value = best_pair(np.arange(6), np.arange(6), d, obs.points, (0, 0), backend, min_width=0.15, max_width=0.35)
    assert {i, j} == {2, 5} and value == pytest.approx(7.9)  # 0.3 m: the best between the two widths
    i, j, _ = best_pair(np.arange(6), np.arange(6), d, obs.points, (0, 0), backend, min_width=0.45, max_width=0.48)
    assert {i, j} == {0, 5}  # no pair in [0.45, 0.48]: the minimum alone (0.5 m)
    fling = SelectingPolicy(backend, PolicyConfig(candidates=6, max_grasp_width=0.35)).decide([obs])[0]
    assert set(fling["index"]) == {2, 5}
    pick = SelectingPolicy(FixedBackend([0, 0, 5, 0], q), PolicyConfig(candidates=6, max_grasp_width=0.15)).decide([obs])[0]
    assert pick["primitive"] == "pick_place"  # one gripper: no width rule either way
    with pytest.raises(ValueError, match="max_grasp_width"):
        PolicyConfig(min_grasp_width=0.4, max_grasp_width=0.3)


def blob_observation(n: int = 40) -> SimpleNamespace:
    """``n`` points on a line 1.07 cm apart (1 px apart on the image): 14 steps are 0.1498 m."""
    pixels = np.array([[50.0 + i, 50.0] for i in range(n)], np.float32)
    return SimpleNamespace(points=np.column_stack([0.0107 * np.arange(n), np.zeros(n), np.full(n, 0.02)]).astype(np.float32),
                           colors=np.zeros((n, 3), np.float32), pixels=pixels)


@pytest.mark.parametrize("primitive", ["fling", "drag"])
def test_a_sharp_blob_gives_a_pair_at_least_the_grasp_width_apart(primitive: str) -> None:
    obs = blob_observation()
    q = np.zeros((4, 40), np.float32)
    head = PAIR_HEADS[primitive][0]
    q[head] = 10.0 - np.arange(40) * 0.1  # a blob at point 0, falling off along the line
    q[head, :5] += 20.0  # a sharp peak 4 cm wide
    logits = [5, 0, 0, 0] if primitive == "fling" else [0, 5, 0, 0]
    config = PolicyConfig(candidates=20, sampling="topk")
    decision = SelectingPolicy(FixedBackend(logits, q), config).decide([obs])[0]
    assert decision["primitive"] == primitive
    width = np.linalg.norm(np.subtract(decision["p1_xyz"], decision["p2_xyz"]))
    assert width >= config.min_grasp_width - 1e-6
    assert set(decision["index"]) == {0, 15}  # the peak and the best point at least 0.15 m from it
    with pytest.raises(ValueError, match="min_grasp_width"):
        PolicyConfig(min_grasp_width=-0.1)


def test_farthest_pair_is_exact() -> None:
    rng = np.random.default_rng(0)
    ring = np.column_stack([np.cos(np.linspace(0, 6.0, 50)), np.sin(np.linspace(0, 6.0, 50)), np.zeros(50)])
    for cloud in [rng.random((300, 3)), rng.normal(size=(200, 3)) * [0.1, 0.02, 0.01], ring, np.repeat(rng.random((5, 3)), 4, axis=0)]:
        a, b = farthest_pair(cloud)
        d = np.linalg.norm(cloud[:, None] - cloud[None], axis=-1)
        assert a != b and np.linalg.norm(cloud[a] - cloud[b]) == pytest.approx(d.max())
    assert farthest_pair(np.zeros((3, 3))) in ((0, 1), (1, 0))  # coincident points: still two


def fling_scores(obs: SimpleNamespace, q0: np.ndarray) -> tuple[FixedBackend, np.ndarray]:
    q = np.zeros((4, len(obs.points)), np.float32)
    q[0] = q0
    backend = FixedBackend([5, 0, 0, 0], q)
    return backend, backend.scores(obs.points[None], obs.colors[None], obs.pixels[None])["descriptors"][0]


def test_without_a_wide_enough_candidate_pair_the_widest_is_taken() -> None:
    obs = grid_observation()
    q = sharp_blob(obs.points)
    backend, d = fling_scores(obs, q)
    topk = choose_candidates(q, PolicyConfig(sampling="topk"), np.random.default_rng(0))  # all on the blob
    i, j, value = best_pair(topk, topk, d, obs.points, (0, 0), backend, min_width=0.15)
    widths = np.linalg.norm(obs.points[topk][:, None] - obs.points[topk][None], axis=-1)
    assert i != j and i in topk and j in topk
    assert np.linalg.norm(obs.points[i] - obs.points[j]) == pytest.approx(widths.max())
    assert value == pytest.approx(q[i] + q[j])
    one = np.array([int(np.argmax(q))])  # a single candidate: the garment's farthest-apart points
    i, j, _ = best_pair(one, one, d, obs.points, (0, 0), backend, min_width=0.15)
    assert i != j and np.linalg.norm(obs.points[i] - obs.points[j]) == pytest.approx(np.hypot(0.29, 0.19))


@pytest.mark.parametrize("sampling", ["spread", "topk", "stochastic"])
def test_a_garment_narrower_than_the_width_is_grasped_at_its_farthest_points(sampling: str) -> None:
    obs = grid_observation(columns=8, rows=6)  # 7 x 5 cm: every pair is narrower than 0.15 m
    backend, _ = fling_scores(obs, sharp_blob(obs.points, centre=(0.02, 0.02)))
    decision = SelectingPolicy(backend, PolicyConfig(sampling=sampling, candidates=4)).decide([obs])[0]
    i, j = decision["index"]
    assert decision["primitive"] == "fling" and i != j
    assert np.linalg.norm(np.subtract(decision["p1_xyz"], decision["p2_xyz"])) == pytest.approx(np.hypot(0.07, 0.05), abs=1e-6)
    same = SimpleNamespace(points=np.zeros((3, 3), np.float32), colors=np.zeros((3, 3), np.float32),
                           pixels=np.zeros((3, 2), np.float32))  # one spot seen three times
    backend, _ = fling_scores(same, np.array([1.0, 2.0, 3.0]))
    i, j = SelectingPolicy(backend).decide([same])[0]["index"]
    assert i != j
    single = SimpleNamespace(points=np.zeros((1, 3), np.float32), colors=np.zeros((1, 3), np.float32), pixels=np.zeros((1, 2), np.float32))
    backend, _ = fling_scores(single, np.array([1.0]))
    with pytest.raises(ValueError, match="two locations"):
        SelectingPolicy(backend).decide([single])


def test_policy_picks_the_primitive_and_its_heads() -> None:
    q = np.zeros((4, 6), np.float32)
    q[1, 4], q[2, 0] = 2.0, 3.0  # pick head prefers point 4, place head point 0
    policy = SelectingPolicy(FixedBackend([0, 0, 5, 0], q), PolicyConfig(candidates=6))
    obs = observation()
    action = policy.act(obs)
    assert action.primitive is Primitive.PICK_PLACE
    assert action.p1 == tuple(obs.pixels[4]) and action.p2 == tuple(obs.pixels[0])
    decision = policy.decide([obs])[0]
    assert decision["p1_xyz"] == pytest.approx(tuple(obs.points[4])) and decision["value"] == pytest.approx(5.0)
    done = SelectingPolicy(FixedBackend([0, 0, 0, 9], q)).act(obs)
    assert done.primitive is Primitive.DONE
    assert PAIR_HEADS["fling"] == (0, 0)


def test_actions_carry_the_chosen_cloud_points_only_when_asked() -> None:
    """``points=True``: a Fling's two grasps and a PickPlace's pick are the chosen cloud points
    themselves (float32, as observed); a PickPlace places under its pixel (second point None);
    Done carries none. The default leaves the points out (the simulator casts the pixels)."""
    q = np.zeros((4, 6), np.float32)
    q[0, 1], q[0, 5] = 5.0, 4.0  # fling: points 1 and 5, 0.4 m apart
    q[1, 4], q[2, 0] = 2.0, 3.0  # pick point 4, place point 0
    obs = observation()
    fling = SelectingPolicy(FixedBackend([5, 0, 0, 0], q), PolicyConfig(candidates=6), points=True).act(obs)
    assert fling.primitive is Primitive.FLING and {fling.p1, fling.p2} == {tuple(obs.pixels[1]), tuple(obs.pixels[5])}
    for pixel, point in zip((fling.p1, fling.p2), fling.points):
        assert point == tuple(obs.points[int(np.flatnonzero((obs.pixels == pixel).all(axis=1))[0])].tolist())
    pick = SelectingPolicy(FixedBackend([0, 0, 5, 0], q), PolicyConfig(candidates=6), points=True).act([obs])[0]
    assert pick.points == (tuple(obs.points[4].tolist()), None) and pick.p2 == tuple(obs.pixels[0])
    assert SelectingPolicy(FixedBackend([0, 0, 0, 9], q), points=True).act(obs).points is None
    assert SelectingPolicy(FixedBackend([5, 0, 0, 0], q), PolicyConfig(candidates=6)).act(obs).points is None
    decision = SelectingPolicy(FixedBackend([5, 0, 0, 0], q), PolicyConfig(candidates=6)).decide([obs])[0]
    assert decision_action(decision, points=True) == fling and decision_action(decision).points is None


def test_torch_policy_from_a_checkpoint_acts_on_an_observation(features_file, tmp_path: Path) -> None:  # noqa: F811
    model, _ = trained_checkpoint(features_file, tmp_path / "m.ckpt")
    policy = torch_policy(tmp_path / "m.ckpt", PolicyConfig(candidates=8))
    batch = fake_batch()
    obs = SimpleNamespace(points=batch["points"][0].numpy(), colors=batch["colors"][0].numpy(), pixels=batch["pixels"][0].numpy())
    decision = policy.decide([obs])[0]
    model.eval()
    with torch.no_grad():
        logits = model(batch["points"][:1], batch["colors"][:1], batch["pixels"][:1])["logits"][0]
    assert decision["primitive"] == ["fling", "drag", "pick_place", "done"][int(logits.argmax())]
    action = policy.act(obs)
    if action.primitive is not Primitive.DONE:
        assert any(np.allclose(action.p1, px) for px in obs.pixels)


class ScaledBackend(FixedBackend):
    """FixedBackend whose NN_Q values are its descriptors' Q sum times ``scale``, with 3-wide
    descriptors (so an ensemble of members of different widths can be told apart)."""

    def __init__(self, logits, q, scale: float):
        super().__init__(logits, q)
        self.scale = scale

    def scores(self, points, colors, pixels):
        out = super().scores(points, colors, pixels)
        out["descriptors"] = out["descriptors"][..., :3] * self.scale
        return out

    def pair_values(self, first, second):
        assert first.shape[-1] == 3 and second.shape[-1] == 3
        return first[:, 0] + second[:, 0]


def test_ensemble_averages_logits_q_and_each_members_own_pair_values() -> None:
    q1, q2 = np.zeros((4, 6), np.float32), np.zeros((4, 6), np.float32)
    q1[0, 1], q2[0, 1] = 4.0, 2.0
    a, b = FixedBackend([1, 0, 0, 0], q1), ScaledBackend([0, 3, 0, 0], q2, scale=10.0)
    ensemble = EnsembleBackend([a, b])
    obs = observation()
    out = ensemble.scores(obs.points[None], obs.colors[None], obs.pixels[None])
    np.testing.assert_allclose(out["logits"][0], [0.5, 1.5, 0, 0])
    np.testing.assert_allclose(out["q"][0, 0, 1], 3.0)
    assert out["descriptors"].shape == (1, 4, 6, 11 + 3)
    d = out["descriptors"][0, 0]
    # member a: 4 + 0 = 4; member b: its own descriptors, 10 * (2 + 0) = 20; the mean is 12
    np.testing.assert_allclose(ensemble.pair_values(d[[1]], d[[0]]), [12.0])
    with pytest.raises(ValueError, match="width 14"):
        ensemble.pair_values(d[[1], :11], d[[0], :11])
    with pytest.raises(RuntimeError, match="scores call"):
        EnsembleBackend([a]).pair_values(d[[1]], d[[0]])
    with pytest.raises(ValueError, match="at least one member"):
        EnsembleBackend([])


def test_an_ensemble_decides_by_the_mean_where_its_members_disagree() -> None:
    """Member a ranks fling pair (1, 5) first, member b pair (2, 5); by their mean (2, 5) wins,
    and the mean primitive logits pick Fling although b alone would Drag."""
    q1, q2 = np.zeros((4, 6), np.float32), np.zeros((4, 6), np.float32)
    q1[0, [1, 2, 5]] = [3.0, 2.0, 1.0]
    q2[0, [1, 2, 5]] = [0.0, 4.0, 1.0]
    a, b = FixedBackend([4, 0, 0, 0], q1), FixedBackend([0, 1, 0, 0], q2)
    config = PolicyConfig(candidates=6, min_grasp_width=0.25)
    obs = observation()
    alone = [SelectingPolicy(m, config).decide([obs])[0] for m in (a, b)]
    both = SelectingPolicy(EnsembleBackend([a, b]), config).decide([obs])[0]
    assert alone[0]["primitive"] == "fling" and sorted(alone[0]["index"]) == [1, 5]
    assert alone[1]["primitive"] == "drag"
    assert both["primitive"] == "fling" and sorted(both["index"]) == [2, 5]


def test_torch_policy_of_one_checkpoint_twice_decides_as_the_checkpoint(features_file, tmp_path: Path) -> None:  # noqa: F811
    trained_checkpoint(features_file, tmp_path / "m.ckpt")
    batch = fake_batch()
    obs = SimpleNamespace(points=batch["points"][0].numpy(), colors=batch["colors"][0].numpy(), pixels=batch["pixels"][0].numpy())
    config = PolicyConfig(candidates=8)
    single = torch_policy(tmp_path / "m.ckpt", config).decide([obs])[0]
    twice = torch_policy(tmp_path / "m.ckpt", config, ensemble=[tmp_path / "m.ckpt"])
    assert isinstance(twice.backend, EnsembleBackend)
    decision = twice.decide([obs])[0]
    assert decision["primitive"] == single["primitive"] and decision["index"] == single["index"]
    np.testing.assert_allclose(decision["probabilities"], single["probabilities"], rtol=1e-5)
    if single["value"] is not None:
        assert decision["value"] == pytest.approx(single["value"], rel=1e-5)


def test_place_pixel_lays_on_the_point_or_mirrors_the_pick_through_it() -> None:
    assert place_pixel((10.0, 20.0), (30.0, 25.0), "point") == (30.0, 25.0)
    assert place_pixel((10.0, 20.0), (30.0, 25.0), "mirror") == (50.0, 30.0)
    assert place_pixel((10.0, 20.0), (60.0, 5.0), "mirror", image_size=64) == pytest.approx((64 - 1e-3, 0.0))
    with pytest.raises(ValueError, match="place rule"):
        place_pixel((0, 0), (1, 1), "table")
    with pytest.raises(ValueError, match="place must be one of"):
        PolicyConfig(place="table")


def test_a_mirrored_pick_place_lays_the_pick_across_the_place_point() -> None:
    q = np.zeros((4, 6), np.float32)
    q[1, 4], q[2, 2] = 2.0, 3.0  # pick at point 4 (pixel 40, 5), place head at point 2 (pixel 20, 5)
    obs = observation()
    decision = SelectingPolicy(FixedBackend([0, 0, 5, 0], q), PolicyConfig(candidates=6, place="mirror")).decide([obs])[0]
    assert decision["p1"] == tuple(obs.pixels[4]) and decision["p2"] == pytest.approx((0.0, 5.0))
    assert decision["p2_xyz"] == pytest.approx((0.0, 0.05, 0.0))
    obs.mask = np.zeros((32, 32), bool)  # an image 32 px wide: the mirror of pick 4 through point 5 leaves it
    q[2] = 0.0
    q[2, 5] = 3.0
    decision = SelectingPolicy(FixedBackend([0, 0, 5, 0], q), PolicyConfig(candidates=6, place="mirror")).decide([obs])[0]
    assert decision["p2"] == pytest.approx((32 - 1e-3, 5.0))
    fling = SelectingPolicy(FixedBackend([5, 0, 0, 0], q), PolicyConfig(candidates=6, place="mirror", min_grasp_width=0.0)).decide([obs])[0]
    unmirrored = SelectingPolicy(FixedBackend([5, 0, 0, 0], q), PolicyConfig(candidates=6, min_grasp_width=0.0)).decide([obs])[0]
    assert fling["p2"] == unmirrored["p2"]  # only PickPlace is laid by the rule


def test_a_decision_depends_on_its_observation_alone() -> None:
    """Resampled and stochastic draws come from the observation's own generator: the same cloud
    is decided the same way alone, after other clouds, or beside them in a batch."""
    rng = np.random.default_rng(0)
    clouds = []
    for _ in range(3):
        points = rng.uniform(0, 0.5, (40, 3)).astype(np.float32)
        clouds.append(SimpleNamespace(points=points, colors=np.zeros((40, 3), np.float32), pixels=points[:, :2] * 100))
    q = rng.normal(size=(4, 20)).astype(np.float32)
    config = PolicyConfig(num_points=20, sampling="stochastic", candidates=5, min_grasp_width=0.0)

    def decide(batch):
        return SelectingPolicy(FixedBackend([5, 0, 0, 0], q), config).decide(batch)

    alone = decide([clouds[0]])[0]
    policy = SelectingPolicy(FixedBackend([5, 0, 0, 0], q), config)
    policy.decide([clouds[1]])
    assert policy.decide([clouds[0]])[0]["p1"] == alone["p1"]
    batched = decide([clouds[2], clouds[0], clouds[1]])
    assert batched[1]["p1"] == alone["p1"] and batched[1]["p2"] == alone["p2"]
    assert len({decide([c])[0]["p1"] for c in clouds}) > 1  # the draws do depend on the cloud


def test_primitives_outside_the_allowed_set_are_never_chosen() -> None:
    q = np.zeros((4, 6), np.float32)
    q[0, 0], q[0, 5] = 2.0, 1.0
    obs = observation()
    backend = FixedBackend([1, 0, 5, 3], q)  # PickPlace most likely, then Done, then Fling
    assert SelectingPolicy(backend, PolicyConfig(candidates=6)).act(obs).primitive is Primitive.PICK_PLACE
    assert SelectingPolicy(backend, PolicyConfig(candidates=6, primitives=("fling", "drag", "done"))).act(obs).primitive is Primitive.DONE
    fling = SelectingPolicy(backend, PolicyConfig(candidates=6, min_grasp_width=0.0, primitives=["fling"])).decide([obs])[0]
    assert fling["primitive"] == "fling" and fling["index"] == (0, 5)
    with pytest.raises(ValueError, match="primitives must be"):
        PolicyConfig(primitives=("fling", "fold"))


class CountingBackend(FixedBackend):
    """:class:`FixedBackend` whose every call adds ``10 * k`` (``k``: the call's index) to its
    logits and Q, so an average over draws is visible."""

    calls = 0

    def scores(self, points, colors, pixels):
        out = super().scores(points, colors, pixels)
        offset = 10.0 * self.calls
        self.calls += 1
        return {"logits": out["logits"] + offset, "q": out["q"] + offset, "descriptors": out["descriptors"] + offset}


def test_draws_average_the_scores_of_several_clouds_on_the_first_draws_locations() -> None:
    q = np.arange(24, dtype=np.float32).reshape(4, 6)
    obs = observation()
    policy = SelectingPolicy(CountingBackend([0, 0, 0, 5], q), PolicyConfig(num_points=6, draws=4))
    decision = policy.decide([obs], maps=True)[0]
    assert policy.backend.calls == 4  # one network call a draw
    np.testing.assert_allclose(decision["q"], q + 15.0)  # mean of the offsets 0, 10, 20, 30 (6 of 6 points: the same cloud each draw)
    with pytest.raises(ValueError, match="draws must be >= 1"):
        PolicyConfig(draws=0)
    with pytest.raises(ValueError, match="set num_points"):
        PolicyConfig(draws=2)


class NoisyBumpBackend:
    """PickPlace, its pick Q a bump at pixel u = 100 under noise drawn afresh for every point of
    every call (a network whose argmax a random subset moves); NN_Q = the two Q values summed."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def scores(self, points, colors, pixels):
        b, n = points.shape[:2]
        q = np.zeros((b, 4, n), np.float32)
        q[:, 1] = -np.abs(pixels[..., 0] - 100.0) / 20.0 + self.rng.normal(0.0, 1.0, (b, n))
        d = np.zeros((b, 4, n, 11), np.float32)
        d[..., 0] = q
        return {"logits": np.tile(np.array([0, 0, 5, 0], np.float32), (b, 1)), "q": q, "descriptors": d}

    def pair_values(self, first, second):
        return first[:, 0] + second[:, 0]


def test_more_draws_put_the_choice_nearer_the_value_under_the_noise() -> None:
    """Where Q is a smooth bump under per-point noise, one subset's argmax strays from the bump;
    the average of several subsets strays less."""
    rng = np.random.default_rng(0)
    errors = {1: [], 8: []}
    for trial in range(30):
        u = rng.uniform(0, 200, 400).astype(np.float32)
        pixels = np.column_stack([u, np.full(400, 50.0, np.float32)])
        obs = SimpleNamespace(points=np.column_stack([pixels / 100.0, np.zeros(400)]).astype(np.float32),
                              colors=np.zeros((400, 3), np.float32), pixels=pixels)
        for draws in errors:
            config = PolicyConfig(num_points=100, draws=draws, candidates=1, sampling="topk")
            decision = SelectingPolicy(NoisyBumpBackend(trial), config).decide([obs])[0]
            errors[draws].append(abs(decision["p1"][0] - 100.0))
    assert np.mean(errors[8]) < 0.6 * np.mean(errors[1])


class CoverageBackend(FixedBackend):
    """:class:`FixedBackend` with a coverage head whose estimate is ``coverage``."""

    def __init__(self, logits, q, coverage: float):
        super().__init__(logits, q)
        self.coverage = coverage

    def scores(self, points, colors, pixels):
        return {**super().scores(points, colors, pixels), "coverage": np.full(len(points), self.coverage, np.float32)}


@pytest.mark.parametrize("estimate, expected", [(0.95, "done"), (0.90, "done"), (0.89, "fling")])
def test_done_at_coverage_ends_the_episode_where_the_estimate_reaches_it(estimate: float, expected: str) -> None:
    q = np.zeros((4, 6), np.float32)
    q[0, 0], q[0, 5] = 2.0, 1.0
    backend = CoverageBackend([5, 0, 0, 0], q, estimate)  # the primitive head says Fling
    decision = SelectingPolicy(backend, PolicyConfig(candidates=6, min_grasp_width=0.0, done_at_coverage=0.9)).decide([observation()])[0]
    assert decision["primitive"] == expected and decision["coverage_estimate"] == pytest.approx(estimate)
    assert (decision["value"] is None) == (expected == "done")
    # without the setting the estimate is recorded and the primitive head decides
    plain = SelectingPolicy(backend, PolicyConfig(candidates=6, min_grasp_width=0.0)).decide([observation()])[0]
    assert plain["primitive"] == "fling" and plain["coverage_estimate"] == pytest.approx(estimate)
    # Done not allowed: the rule does not apply
    fling = PolicyConfig(candidates=6, min_grasp_width=0.0, done_at_coverage=0.9, primitives=("fling",))
    assert SelectingPolicy(backend, fling).decide([observation()])[0]["primitive"] == "fling"


def test_done_at_coverage_needs_a_network_with_a_coverage_head() -> None:
    backend = FixedBackend([5, 0, 0, 0], np.zeros((4, 6), np.float32))
    with pytest.raises(ValueError, match="done_at_coverage needs a network with a coverage head"):
        SelectingPolicy(backend, PolicyConfig(candidates=6, done_at_coverage=0.9)).act(observation())
    with pytest.raises(ValueError, match="done_at_coverage must be a coverage"):
        PolicyConfig(done_at_coverage=0.0)


def test_ensembles_and_draws_average_the_coverage_estimate() -> None:
    q = np.zeros((4, 6), np.float32)
    a, b = CoverageBackend([1, 0, 0, 0], q, 0.8), CoverageBackend([1, 0, 0, 0], q, 0.9)
    obs = observation()
    np.testing.assert_allclose(EnsembleBackend([a, b]).scores(obs.points[None], obs.colors[None], obs.pixels[None])["coverage"], [0.85])
    assert "coverage" not in EnsembleBackend([a, FixedBackend([1, 0, 0, 0], q)]).scores(obs.points[None], obs.colors[None], obs.pixels[None])
    from fcbv.policy.select import average_draws

    first, second = a.scores(obs.points[None], obs.colors[None], obs.pixels[None]), b.scores(obs.points[None], obs.colors[None], obs.pixels[None])
    np.testing.assert_allclose(average_draws(first, obs.pixels[None], [(obs.pixels[None], second)])["coverage"], [0.85])


def test_candidate_pairs_are_the_pairs_nn_q_ranks_and_hold_the_grasp_width() -> None:
    obs = grid_observation()
    q = np.tile(sharp_blob(obs.points), (4, 1)) + obs.points[:, 0]  # a peak plus a slope along x
    config = PolicyConfig(candidates=20, spread=0.04, min_grasp_width=0.15)
    fling = SelectingPolicy(FixedBackend([5, 0, 0, 0], q), config)
    pairs = fling.candidate_pairs(obs, "fling")
    decision = fling.decide([obs])[0]
    assert (decision["p1"], decision["p2"]) in pairs  # the chosen pair is one of them
    index = {tuple(map(float, p)): k for k, p in enumerate(obs.pixels)}
    widths = [np.linalg.norm(obs.points[index[a]] - obs.points[index[b]]) for a, b in pairs]
    assert 0 < len(pairs) < 400 and min(widths) >= 0.15  # the narrow ones of the 20 x 20 are left out
    assert len(SelectingPolicy(FixedBackend([0, 0, 5, 0], q), config).candidate_pairs(obs, "pick_place")) == 400
    assert fling.candidate_pairs(obs, "done") == []
