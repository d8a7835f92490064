"""Smoothing metrics on hand-made trajectories, identical starts, and a one-trial evaluation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fcbv.eval.metrics import coverage_after, drop80, mean_ci95, pad_trajectory, steps_to, summarise
from fcbv.eval.rollout import trial_starts


def test_metrics_on_hand_made_trajectories() -> None:
    """Reaches 80 % after 2 actions; never reaches (counts 8 + 1); stops early with Done after
    1 action at 0.85 (keeps it); already flat at the start (0 actions)."""
    raw = [[0.4, 0.6, 0.82, 0.9], [0.3, 0.5, 0.55, 0.6, 0.62, 0.7, 0.71, 0.75, 0.78], [0.45, 0.85], [0.81]]
    t = np.stack([pad_trajectory(r, 8) for r in raw])
    assert t.shape == (4, 9) and t[2, -1] == 0.85 and t[0, 5] == 0.9
    steps, ever = steps_to(t, 0.8)
    assert steps.tolist() == [2, 9, 1, 0] and ever.tolist() == [True, False, True, True]
    assert coverage_after(t, 5).tolist() == [0.9, 0.7, 0.85, 0.81]
    s = summarise(t)
    assert s["steps80"] == pytest.approx(3.0) and s["never_reached_80"] == 1
    assert s["final_cov_h5"] == pytest.approx((0.9 + 0.7 + 0.85 + 0.81) / 4)
    # t-interval: 3.182 (t_0.975, 3 dof) * std / sqrt(4)
    assert s["steps80_ci95"] == pytest.approx(3.182446 * np.std([2, 9, 1, 0], ddof=1) / 2, rel=1e-5)
    assert drop80(2.0, 3.0) == pytest.approx(0.5)
    assert mean_ci95(np.array([1.0]))[0] == 1.0
    with pytest.raises(ValueError, match="1 to 9 coverages"):
        pad_trajectory([0.5] * 10, 8)


def test_trial_starts_are_identical_across_methods(tmp_path: Path) -> None:
    """Two methods evaluated together start every trial from the same crumpled state."""
    from conftest import coarse_sim_config
    from fcbv.cli import main
    from fcbv.sim.camera import CameraConfig

    assert trial_starts([5, 7], 3, seed=2) == [(5, 2000), (7, 2001), (5, 2002)]
    sim = coarse_sim_config(camera=CameraConfig(num_points=300))
    out = tmp_path / "eval"
    args = ["evaluate", "--evaluate.methods", '[{name: Oracle, policy: oracle}, {name: Random, policy: random}]',
            "--evaluate.conditions", "[seen, unseen]", "--evaluate.trials", "1", "--evaluate.max_actions", "1",
            "--evaluate.out", str(out), "--evaluate.sim.garments.edge_length", str(sim.garments.edge_length),
            "--evaluate.sim.camera.num_points", "300", "--evaluate.sim.primitives.grasp_radius", "0.04"]
    assert main(args) == 0
    results = json.loads((out / "results.json").read_text())
    for condition in ("seen", "unseen"):
        a, b = (results["methods"][m][condition] for m in ("Oracle", "Random"))
        assert a["starts"] == b["starts"]
        assert a["trajectories"][0][0] == b["trajectories"][0][0]  # same crumpled start coverage
    assert "drop80" in results["methods"]["Oracle"]
    assert (out / "coverage.png").stat().st_size > 1000 and (out / "results.csv").read_text().count("\n") == 5
    assert "| Oracle |" in (out / "table.md").read_text()
    assert main(args[:1] + ["--evaluate.conditions", "[elsewhere]"]) == 2


def test_ugm_policy_transfer_flings_by_the_template_matches(tmp_path: Path) -> None:
    """Shown the flat template garment itself, UGM grasps exactly the template's shoulder points
    (a unit feature is most similar to itself); one-trial evaluations of it run through
    fcbv evaluate."""
    from conftest import coarse_sim_config
    from fcbv.cli import main
    from fcbv.models.baselines import UGMPolicyTransfer
    from fcbv.models.features import FeatureExtractor, export_features
    from fcbv.sim.camera import CameraConfig
    from fcbv.sim.env import GarmentEnv
    from fcbv.sim.primitives import Primitive
    from test_models_ops import tiny_network

    sim = coarse_sim_config(camera=CameraConfig(num_points=300))
    features = export_features(FeatureExtractor(tiny_network()), tmp_path / "f.pt")
    policy = UGMPolicyTransfer(str(features), template_garment=0)
    env = GarmentEnv(sim)
    obs = env.reset(0, seed=0, crumpled=False)
    action = policy.act(env, [obs])[0]
    assert action.primitive is Primitive.FLING
    garment, rest = env.batch.garments[0], env.sim.positions()
    for pixel, name in ((action.p1, "left_shoulder"), (action.p2, "right_shoulder")):
        nearest = int(np.argmin(np.linalg.norm(obs.points - rest[garment.labels[name]].mean(axis=0), axis=1)))
        assert np.allclose(pixel, obs.pixels[nearest]), name
    args = ["evaluate", "--evaluate.methods", f'[{{name: UGM, policy: ugm, features: {features}}}]', "--evaluate.conditions", "[unseen]",
            "--evaluate.trials", "1", "--evaluate.max_actions", "1", "--evaluate.out", str(tmp_path / "eval"),
            "--evaluate.sim.garments.edge_length", str(sim.garments.edge_length), "--evaluate.sim.camera.num_points", "300",
            "--evaluate.sim.primitives.grasp_radius", "0.04"]
    assert main(args) == 0
    results = json.loads((tmp_path / "eval" / "results.json").read_text())
    assert len(results["methods"]["UGM"]["unseen"]["trajectories"][0]) == 2  # start + one Fling


def test_a_folder_of_meshes_is_a_third_condition(tmp_path: Path) -> None:
    from conftest import coarse_sim_config
    from fcbv.cli import main
    from fcbv.sim.garments import GarmentRegistry

    sim = coarse_sim_config()
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    registry = GarmentRegistry(sim.garments)
    for gid in (3, 470):
        registry[gid].to_trimesh().export(meshes / f"top-{gid}.obj")
    out = tmp_path / "eval"
    args = ["evaluate", "--evaluate.methods", "[{name: Random, policy: random}]", "--evaluate.conditions", "[unseen]",
            "--evaluate.meshes", str(meshes), "--evaluate.meshes_up_axis", "y", "--evaluate.trials", "2", "--evaluate.max_actions", "1",
            "--evaluate.out", str(out), "--evaluate.sim.garments.edge_length", str(sim.garments.edge_length),
            "--evaluate.sim.camera.num_points", "300", "--evaluate.sim.primitives.grasp_radius", "0.04"]
    assert main(args) == 0
    results = json.loads((out / "results.json").read_text())
    per = results["methods"]["Random"]
    assert {s[0] for s in per["meshes"]["starts"]} <= {"top-3", "top-470"} and len(per["meshes"]["trajectories"]) == 2
    assert "Steps80 meshes" in (out / "table.md").read_text()
    empty = tmp_path / "none"
    empty.mkdir()
    assert main(args[:7] + ["--evaluate.meshes", str(empty)] + args[9:]) == 2
