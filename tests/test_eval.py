"""Smoothing metrics on hand-made trajectories, identical starts, a one-trial evaluation, and the
action diagnostics of a scripted policy."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fcbv.eval.metrics import (coverage_after, drop80, mean_ci95, pad_trajectory, paired_comparison, paired_difference, steps_to,
                               summarise)
from fcbv.eval.diagnostics import summarise_actions
from fcbv.eval.evaluate import EvalConfig, MethodConfig
from fcbv.eval.rollout import trial_starts
from fakes import tiny_network

#: The tests' coarse, briefly crumpled garments start smooth; they measure other things than smoothing.
SMOOTH_STARTS_KEPT = ["--evaluate.redraw_smooth_starts", "false"]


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


def test_paired_differences_by_hand() -> None:
    d = paired_difference(np.array([0.9, 0.8, 0.7, 0.6]), np.array([0.5, 0.6, 0.6, 0.6]))
    diffs = np.array([0.4, 0.2, 0.1, 0.0])
    assert d["mean"] == pytest.approx(diffs.mean())
    assert d["t"] == pytest.approx(diffs.mean() / (diffs.std(ddof=1) / 2.0))
    assert (d["above"], d["equal"], d["below"], d["trials"]) == (3, 1, 0, 4)
    assert paired_difference(np.ones(3), np.ones(3))["t"] == 0.0
    assert paired_difference(np.ones(3), np.zeros(3))["t"] == np.inf
    with pytest.raises(ValueError, match="at least 2"):
        paired_difference(np.ones(1), np.zeros(1))
    # trial k of one method meets trial k of the other: Steps80 3 vs 1 and 1 vs 3 cancel
    a = np.array([[0.5, 0.6, 0.7, 0.85, 0.9, 0.9], [0.5, 0.85, 0.9, 0.9, 0.9, 0.9]])
    b = a[::-1].copy()
    c = paired_comparison(a, b, threshold=0.8, final_actions=5)
    assert c["steps80"]["mean"] == 0.0 and (c["steps80"]["above"], c["steps80"]["below"]) == (1, 1)
    with pytest.raises(ValueError, match="must match"):
        paired_comparison(a, b[:1])


def test_trial_starts_are_identical_across_methods(tmp_path: Path) -> None:
    """Two methods evaluated together start every trial from the same crumpled state."""
    from conftest import coarse_sim_config
    from fcbv.cli import main
    from fcbv.sim.camera import CameraConfig

    assert trial_starts([5, 7], 3, seed=2) == [(5, 2000), (7, 2001), (5, 2002)]
    sim = coarse_sim_config(camera=CameraConfig(num_points=300))
    out = tmp_path / "eval"
    args = ["evaluate", *SMOOTH_STARTS_KEPT, "--evaluate.methods", '[{name: Oracle, policy: oracle}, {name: Random, policy: random}]',
            "--evaluate.conditions", "[seen, unseen]", "--evaluate.trials", "2", "--evaluate.max_actions", "1", "--evaluate.final_actions", "1",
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
    paired = results["paired"]["Random"]["unseen"]["Oracle"]["final_cov_h5"]
    a, b = (np.array([t[-1] for t in results["methods"][m]["unseen"]["trajectories"]]) for m in ("Oracle", "Random"))
    assert paired["mean"] == pytest.approx(float((a - b).mean())) and paired["trials"] == 2
    assert "Paired against Random, unseen garments" in (out / "table.md").read_text()
    for method in ("Oracle", "Random"):
        for condition in ("seen", "unseen"):
            per = results["methods"][method][condition]
            d, log = per["diagnostics"], per["action_log"]
            assert d["actions"] == sum(len(t) for t in log) == sum(p["count"] for p in d["primitives"].values())
            executed = d["actions"] - d["primitives"]["done"]["count"]
            assert executed == sum(len(t) - 1 for t in per["trajectories"])  # a coverage per non-Done action
            assert f"| {method} | {condition} |" in (out / "diagnostics.md").read_text()
    assert main(args[:1] + ["--evaluate.conditions", "[elsewhere]"]) == 2


def test_every_method_starts_from_the_one_crumple_of_each_start(tmp_path: Path, monkeypatch) -> None:
    """On a GPU two crumples of one seed differ; here every crumple call spreads the garment a
    little more than the last, and both methods must still see identical starts: the
    evaluation crumples each start once and resets every method from those states."""
    from conftest import coarse_sim_config
    from fcbv.eval import evaluate as evaluation
    from fcbv.sim import env as env_module
    from fcbv.sim.camera import CameraConfig

    calls = []
    real = env_module.crumple

    def drifting_crumple(sim, rngs, *args, **kwargs):
        real(sim, rngs, *args, **kwargs)
        calls.append(len(rngs))
        q = sim.positions()
        for b in range(sim.num_envs):
            part = q[sim.batch.env_slice(b)]
            centre = part.mean(axis=0)
            part[:, :2] = centre[:2] + (part[:, :2] - centre[:2]) * (1.0 + 0.15 * len(calls))
        sim.reset(q)

    monkeypatch.setattr(env_module, "crumple", drifting_crumple)
    sim = coarse_sim_config(camera=CameraConfig(num_points=300))
    methods = [MethodConfig("Random", "random"), MethodConfig("Random again", "random")]
    config = EvalConfig(methods=methods, conditions=["unseen"], trials=3, max_actions=1, final_actions=1, batch_size=2, redraw_smooth_starts=False,
                        out=str(tmp_path / "eval"), sim=sim)
    results = evaluation.evaluate(config, progress=False)
    assert calls == [2, 1]  # 3 starts crumpled once, in batches of 2, for both methods
    first = [[t[0] for t in results["methods"][m]["unseen"]["trajectories"]] for m in ("Random", "Random again")]
    assert first[0] == first[1]
    assert len(set(first[0])) == 3


def test_two_workers_evaluate_exactly_as_one(tmp_path: Path) -> None:
    """Methods evaluated in two spawned processes give the one-process results, in config order."""
    from conftest import coarse_sim_config
    from fcbv.cli import main

    sim = coarse_sim_config()
    results = {}
    for workers in (1, 2):
        out = tmp_path / f"eval-{workers}"
        args = ["evaluate", *SMOOTH_STARTS_KEPT, "--evaluate.methods", '[{name: Random, policy: random}, {name: Oracle, policy: oracle}]',
                "--evaluate.conditions", "[unseen]", "--evaluate.trials", "2", "--evaluate.max_actions", "2", "--evaluate.final_actions", "2",
                "--evaluate.workers", str(workers), "--evaluate.out", str(out),
                "--evaluate.sim.garments.edge_length", str(sim.garments.edge_length), "--evaluate.sim.camera.num_points", "300",
                "--evaluate.sim.primitives.grasp_radius", "0.04"]
        assert main(args) == 0
        results[workers] = json.loads((out / "results.json").read_text())
    one, two = results[1], results[2]
    assert list(two["methods"]) == ["Random", "Oracle"]
    for method in ("Random", "Oracle"):
        for key in ("starts", "trajectories", "action_log"):
            assert two["methods"][method]["unseen"][key] == one["methods"][method]["unseen"][key], (method, key)
    assert two["table"] == one["table"]


def test_an_evaluation_resumes_with_the_rows_it_kept(tmp_path: Path, monkeypatch) -> None:
    """A run stopped after its first method (here: a config of that method alone), run again
    with both, evaluates only the second and writes what one uninterrupted run writes; a
    changed setting or a retrained checkpoint file evaluates again."""
    from conftest import coarse_sim_config
    from fcbv.eval import evaluate as evaluation
    from fcbv.sim.camera import CameraConfig

    sim = coarse_sim_config(camera=CameraConfig(num_points=300))
    methods = [MethodConfig("Random", "random"), MethodConfig("Oracle", "oracle")]

    def config(out: Path, chosen, **changes) -> EvalConfig:
        settings = dict(methods=chosen, conditions=["unseen"], trials=2, max_actions=2, final_actions=2, out=str(out), sim=sim,
                        redraw_smooth_starts=False)
        return EvalConfig(**{**settings, **changes})

    evaluation.evaluate(config(tmp_path / "whole", methods), progress=False)
    ran = []
    real = evaluation.evaluate_method
    monkeypatch.setattr(evaluation, "evaluate_method", lambda env, method, *a, **k: ran.append(method.name) or real(env, method, *a, **k))
    evaluation.evaluate(config(tmp_path / "resumed", methods[:1]), progress=False)
    evaluation.evaluate(config(tmp_path / "resumed", methods), progress=False)
    assert ran == ["Random", "Oracle"]  # Random once, from the first call; kept for the second
    for name in ("results.json", "table.md", "diagnostics.md", "results.csv"):
        whole, resumed = ((tmp_path / run / name).read_text() for run in ("whole", "resumed"))
        assert resumed.replace("resumed", "whole") == whole, name
    evaluation.evaluate(config(tmp_path / "resumed", methods, max_actions=3), progress=False)
    assert ran[2:] == ["Random", "Oracle"]
    checkpoint = tmp_path / "model.ckpt"
    checkpoint.write_bytes(b"weights 1")
    first = evaluation.method_fingerprint(MethodConfig("A", "fcbv", checkpoint=str(checkpoint)), config(tmp_path, methods))
    renamed = evaluation.method_fingerprint(MethodConfig("B", "fcbv", checkpoint=str(checkpoint)), config(tmp_path, methods))
    checkpoint.write_bytes(b"weights 2")
    retrained = evaluation.method_fingerprint(MethodConfig("A", "fcbv", checkpoint=str(checkpoint)), config(tmp_path, methods))
    assert first == renamed != retrained
    monkeypatch.setattr(evaluation, "code_fingerprint", lambda: "other code")
    assert evaluation.method_fingerprint(MethodConfig("A", "fcbv", checkpoint=str(checkpoint)), config(tmp_path, methods)) != retrained
    member = tmp_path / "member.ckpt"
    member.write_bytes(b"member 1")
    ensemble = evaluation.method_fingerprint(MethodConfig("A", "fcbv", checkpoint=str(checkpoint), ensemble=[str(member)]), config(tmp_path, methods))
    member.write_bytes(b"member 2")
    assert evaluation.method_fingerprint(MethodConfig("A", "fcbv", checkpoint=str(checkpoint), ensemble=[str(member)]), config(tmp_path, methods)) != ensemble


@pytest.mark.parametrize("flags, message", [
    (["--evaluate.trials", "0"], "EvalConfig.trials must be >= 1, got 0"),
    (["--evaluate.batch_size", "0"], "EvalConfig.batch_size must be >= 1, got 0"),
    (["--evaluate.threshold", "80"], r"EvalConfig.threshold must be in \[0, 1\], got 80"),
    (["--evaluate.max_actions", "3"], r"EvalConfig.final_actions \(5\) must be <= max_actions \(3\)"),
    (["--evaluate.methods", '[{"name": "O", "policy": "oracle", "oracle": {"landmark_reach": -0.1}}]'],
     r"OracleConfig.landmark_reach must be >= 0, got -0.1"),
])
def test_bad_evaluation_settings_exit_2_with_the_field(flags, message: str, capsys) -> None:
    import re

    from fcbv.cli import main

    assert main(["evaluate", *flags]) == 2
    assert re.search(message, capsys.readouterr().err)


def test_a_missing_checkpoint_fails_before_any_rollout(tmp_path: Path, capsys, monkeypatch) -> None:
    from fcbv.cli import main
    from fcbv.eval import evaluate as evaluation

    monkeypatch.setattr(evaluation, "GarmentEnv", lambda *a, **k: pytest.fail("a rollout started"))
    methods = f"[{{name: Random, policy: random}}, {{name: Late, policy: fcbv, checkpoint: {tmp_path}/none.ckpt}}]"
    assert main(["evaluate", "--evaluate.methods", methods, "--evaluate.workers", "2", "--evaluate.out", str(tmp_path / "eval")]) == 2
    assert f"no such file for method 'Late': checkpoint {tmp_path}/none.ckpt" in capsys.readouterr().err
    (tmp_path / "one.ckpt").write_bytes(b"weights")
    methods = f"[{{name: Both, policy: fcbv, checkpoint: {tmp_path}/one.ckpt, ensemble: [{tmp_path}/two.ckpt]}}]"
    assert main(["evaluate", "--evaluate.methods", methods, "--evaluate.out", str(tmp_path / "eval")]) == 2
    assert f"no such file for method 'Both': ensemble {tmp_path}/two.ckpt" in capsys.readouterr().err


def test_ctrl_c_in_fcbv_evaluate_names_the_kept_methods_and_exits_130(tmp_path: Path, capsys, monkeypatch) -> None:
    """Interrupted during its second method, an evaluation says the first is kept; the same
    command then evaluates only the second."""
    from conftest import coarse_sim_config
    from fcbv.cli import main
    from fcbv.eval import evaluate as evaluation

    sim = coarse_sim_config()
    args = ["evaluate", *SMOOTH_STARTS_KEPT, "--evaluate.methods", "[{name: Random, policy: random}, {name: Oracle, policy: oracle}]",
            "--evaluate.conditions", "[unseen]", "--evaluate.trials", "2", "--evaluate.max_actions", "1", "--evaluate.final_actions", "1",
            "--evaluate.out", str(tmp_path / "eval"), "--evaluate.sim.garments.edge_length", str(sim.garments.edge_length),
            "--evaluate.sim.camera.num_points", "300", "--evaluate.sim.primitives.grasp_radius", "0.04"]
    real, ran = evaluation.evaluate_method, []

    def interrupted_at_the_oracle(env, method, *a, **k):
        ran.append(method.name)
        if method.name == "Oracle" and len(ran) == 2:
            raise KeyboardInterrupt
        return real(env, method, *a, **k)

    monkeypatch.setattr(evaluation, "evaluate_method", interrupted_at_the_oracle)
    assert main(args) == 130
    err = capsys.readouterr().err
    assert f"fcbv evaluate: interrupted; methods finished and kept in {tmp_path / 'eval' / 'methods'}: 'Random'; run the same command again" in err
    assert "Traceback" not in err
    assert main(args) == 0 and ran == ["Random", "Oracle", "Oracle"]


def test_an_unwritable_output_folder_fails_before_any_rollout(tmp_path: Path, capsys, monkeypatch) -> None:
    from fcbv.cli import main
    from fcbv.eval import evaluate as evaluation

    monkeypatch.setattr(evaluation, "GarmentEnv", lambda *a, **k: pytest.fail("a rollout started"))
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    assert main(["evaluate", "--evaluate.out", str(blocked / "eval")]) == 2
    assert f"--evaluate.out {blocked / 'eval'}: cannot write results there" in capsys.readouterr().err


def test_ugm_policy_transfer_flings_by_the_template_matches(tmp_path: Path) -> None:
    """Shown the flat template garment itself, UGM grasps exactly the template's shoulder points
    (a unit feature is most similar to itself); one-trial evaluations of it run through
    fcbv evaluate."""
    from conftest import coarse_sim_config
    from fcbv.cli import main
    from fcbv.policy.ugm import UGMPolicyTransfer
    from fcbv.models.features import FeatureExtractor, export_features
    from fcbv.sim.camera import CameraConfig
    from fcbv.sim.env import GarmentEnv
    from fcbv.vocabulary import Primitive

    sim = coarse_sim_config(camera=CameraConfig(num_points=300))
    features = export_features(FeatureExtractor(tiny_network()), tmp_path / "f.pt")
    policy = UGMPolicyTransfer(str(features), template_garment=0)
    env = GarmentEnv(sim)
    obs = env.reset(0, seed=0, crumpled=False)
    policy.reset(env)
    action = policy.act([obs])[0]
    assert action.primitive is Primitive.FLING
    garment, rest = env.batch.garments[0], env.sim.positions()
    for pixel, name in ((action.p1, "left_shoulder"), (action.p2, "right_shoulder")):
        nearest = int(np.argmin(np.linalg.norm(obs.points - rest[garment.labels[name]].mean(axis=0), axis=1)))
        assert np.allclose(pixel, obs.pixels[nearest]), name
    assert action.points is None  # by default the simulator casts its pixels
    policy.points = True  # asked, its actions carry the two matched cloud points
    with_points = policy.act([obs])[0]
    assert (with_points.p1, with_points.p2) == (action.p1, action.p2)
    for pixel, point in zip((action.p1, action.p2), with_points.points):
        assert point == tuple(obs.points[int(np.flatnonzero((obs.pixels == pixel).all(axis=1))[0])].tolist())
    args = ["evaluate", *SMOOTH_STARTS_KEPT, "--evaluate.methods", f'[{{name: UGM, policy: ugm, features: {features}}}]', "--evaluate.conditions", "[unseen]",
            "--evaluate.trials", "1", "--evaluate.max_actions", "1", "--evaluate.final_actions", "1", "--evaluate.out", str(tmp_path / "eval"),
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
    args = ["evaluate", *SMOOTH_STARTS_KEPT, "--evaluate.methods", "[{name: Random, policy: random}]", "--evaluate.conditions", "[unseen]",
            "--evaluate.meshes", str(meshes), "--evaluate.meshes_up_axis", "y", "--evaluate.trials", "2", "--evaluate.max_actions", "1", "--evaluate.final_actions", "1",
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


def test_the_oracle_on_meshes_without_its_landmarks_fails_before_any_rollout(tmp_path: Path, capsys, monkeypatch) -> None:
    """A tube (two openings) gives the loader a collar and a hem but no cuffs: random actions
    evaluate it; the oracle, which flings by the cuffs too, is refused up front, naming itself,
    the mesh and the landmarks."""
    from cloth_fixtures import two_layer_square
    from conftest import coarse_sim_config
    from fcbv.cli import main
    import fcbv.eval.evaluate as evaluate_module

    sim = coarse_sim_config()
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    two_layer_square(cells=20).to_trimesh().export(meshes / "tube.obj")
    args = ["evaluate", *SMOOTH_STARTS_KEPT, "--evaluate.conditions", "[]", "--evaluate.meshes", str(meshes),
            "--evaluate.meshes_up_axis", "y", "--evaluate.meshes_scale", "1.0", "--evaluate.trials", "1",
            "--evaluate.max_actions", "1", "--evaluate.final_actions", "1", "--evaluate.out", str(tmp_path / "eval"),
            "--evaluate.sim.garments.edge_length", str(sim.garments.edge_length), "--evaluate.sim.camera.num_points", "300",
            "--evaluate.sim.primitives.grasp_radius", "0.04"]
    rollouts = []
    real_rollout = evaluate_module.rollout_with_log
    monkeypatch.setattr(evaluate_module, "rollout_with_log", lambda *a, **k: rollouts.append(1) or real_rollout(*a, **k))
    assert main([*args, "--evaluate.methods", "[{name: Random, policy: random}]"]) == 0 and len(rollouts) == 1
    capsys.readouterr()
    assert main([*args, "--evaluate.methods", "[{name: Random, policy: random}, {name: Oracle, policy: oracle}]",
                 "--evaluate.out", str(tmp_path / "eval-oracle")]) == 2
    err = capsys.readouterr().err
    assert "method 'Oracle' (policy oracle) needs the landmarks left_cuff, right_cuff, which mesh 'tube' lacks" in err
    assert len(rollouts) == 1  # nothing ran, not even the random actions


class ScriptedActions:
    """Per step: a Fling on bare table 20 px apart; a PickPlace picked on bare table
    (environment 0) or on the garment (environment 1), placed 38 px / 30 px to the right; a Drag
    of the garment's leftmost and rightmost observed points (kept in ``meant``); Done."""

    name, source = "scripted-actions", "self_supervised"

    def __init__(self) -> None:
        self.step, self.meant = 0, []

    def reset(self, env) -> None:
        self.step = 0

    def act(self, observations):
        from fcbv.vocabulary import Action

        step, self.step = self.step, self.step + 1
        actions = []
        for b, obs in enumerate(observations):
            left, right = int(np.argmin(obs.pixels[:, 0])), int(np.argmax(obs.pixels[:, 0]))
            if step == 0:
                actions.append(Action("fling", (2.5, 2.5), (22.5, 2.5)))
            elif step == 1:
                pick = (2.5, 2.5) if b == 0 else tuple(obs.pixels[left])
                actions.append(Action("pick_place", pick, (pick[0] + (38.0 if b == 0 else 30.0), pick[1])))
            elif step == 2:
                self.meant.append(obs.points[[left, right]])
                actions.append(Action("drag", obs.pixels[left], obs.pixels[right]))
            else:
                actions.append(Action("done"))
        return actions


def test_diagnostics_of_a_scripted_policy() -> None:
    """The camera sees 1 cm of table per pixel, so the bare-table Fling is 0.20 m wide and the
    bare-table PickPlace carries 0.38 m; both hold nothing (two empty grippers, one), do nothing
    (dCov 0) and count as missed. The Drag's width is that of the two observed points it meant;
    the PickPlace on the garment holds cloth (its idle second gripper is not counted)."""
    from conftest import coarse_sim_config
    from fcbv.eval.diagnostics import format_diagnostics, grasp_width, pick_to_place, summarise_actions
    from fcbv.eval.rollout import rollout_with_log
    from fcbv.sim.camera import CameraConfig
    from fcbv.sim.env import GarmentEnv

    env = GarmentEnv(coarse_sim_config(camera=CameraConfig(num_points=300)))
    policy = ScriptedActions()
    trajectories, log = rollout_with_log(env, policy, [(0, 0), (3, 1)], max_actions=6, batch_size=2)
    assert [[r["primitive"] for r in t] for t in log] == [["fling", "pick_place", "drag", "done"]] * 2
    assert [len(t) for t in trajectories] == [4, 4]  # start + three actions before Done
    d = summarise_actions(log)
    p = d["primitives"]
    assert d["actions"] == 8 and all(p[k]["count"] == 2 and p[k]["share"] == 0.25 for k in p)

    assert p["fling"]["grasp_width"]["median"] == pytest.approx(0.20, abs=0.002)
    assert (p["fling"]["grippers"], p["fling"]["empty_grippers"], p["fling"]["missed_actions"]) == (4, 4, 2)
    assert p["fling"]["dcov_mean"] == 0.0

    assert pick_to_place(log[0][1]) == pytest.approx(0.38, abs=0.002)
    assert log[1][1]["grasped"][0] > 0 and log[1][1]["grasped"][1] == 0
    assert pick_to_place(log[1][1]) == pytest.approx(0.30, abs=0.02)  # the picked cloth is above the table
    assert (p["pick_place"]["grippers"], p["pick_place"]["empty_grippers"], p["pick_place"]["missed_actions"]) == (2, 1, 1)
    assert p["pick_place"]["empty_rate"] == 0.5

    for trial, meant in zip(log, policy.meant):
        np.testing.assert_allclose(trial[2]["grasp_points"], meant, atol=1e-4)
        assert min(trial[2]["grasped"]) >= 1
    widths = [float(np.linalg.norm(m[0] - m[1])) for m in policy.meant]
    assert [grasp_width(t[2]) for t in log] == pytest.approx(widths, abs=1e-4)
    drag = p["drag"]
    assert drag["grasp_width"]["median"] == pytest.approx(np.median(widths), abs=1e-4)
    assert drag["grasp_width"]["q10"] == pytest.approx(np.quantile(widths, 0.1), abs=1e-4) and drag["grasp_width"]["q10"] < drag["grasp_width"]["median"]
    assert (drag["grippers"], drag["empty_grippers"]) == (4, 0)
    assert drag["dcov_mean"] == pytest.approx(np.mean([t[3] - t[2] for t in trajectories]))

    assert (d["grippers"], d["empty_grippers"], d["empty_rate"]) == (10, 5, 0.5)
    table = format_diagnostics({"methods": {"Scripted": {"unseen": {"diagnostics": d}}}}, ["unseen"])
    row = table.splitlines()[2]
    assert row.startswith("| Scripted | unseen | 8 | 2 (25 %) | 2 (25 %) | 2 (25 %) | 2 (25 %) | 0.200 |")
    assert "| 50 % (5/10) | +0.000 (2) |" in row


def action(primitive: str, before: float, after: float, width: float = 0.3) -> dict:
    """A hand-made action record: grippers ``width`` metres apart."""
    return {"primitive": primitive, "coverage_before": before, "coverage_after": after, "dcov": after - before,
            "grasp_points": [[0.0, 0.0, 0.0], [width, 0.0, 0.0]], "place_point": [0.1, 0.0, 0.0], "grasped": [3, 3]}


def diagnostics_text(tmp_path: Path, log: list) -> str:
    """``diagnostics.md`` of a one-method results.json holding ``log``."""
    from fcbv.eval.diagnostics import rewrite_diagnostics

    results = {"config": {"conditions": ["unseen"]},
               "methods": {"Hand": {"unseen": {"diagnostics": summarise_actions(log), "action_log": log}}}}
    (tmp_path / "results.json").write_text(json.dumps(results))
    return rewrite_diagnostics(tmp_path / "results.json").read_text()


def test_coverage_bands_split_actions_by_the_coverage_before_them(tmp_path: Path) -> None:
    from fcbv.eval.diagnostics import coverage_bands

    log = [[action("fling", 0.40, 0.60), action("fling", 0.60, 0.62), action("pick_place", 0.70, 0.66), action("done", 0.66, 0.66)],
           [action("fling", 0.55, 0.75), action("drag", 0.80, 0.85), action("done", 0.85, 0.85)]]
    bands = coverage_bands(log)
    assert [(b["low"], b["high"], b["actions"]) for b in bands] == [(0.0, 0.5, 1), (0.5, 0.65, 2), (0.65, 0.8, 2), (0.8, None, 2)]
    assert bands[1]["primitives"]["fling"] == {"count": 2, "dcov_mean": pytest.approx(0.11)}
    assert bands[2]["primitives"]["pick_place"]["dcov_mean"] == pytest.approx(-0.04)
    assert bands[2]["primitives"]["done"] == {"count": 1, "dcov_mean": None}
    assert bands[3]["primitives"]["drag"]["count"] == 1 and bands[3]["primitives"]["fling"]["count"] == 0
    text = diagnostics_text(tmp_path, log)
    assert "| method | condition | [0.00, 0.50) | [0.50, 0.65) | [0.65, 0.80) | >= 0.80 |" in text
    assert "| Hand | unseen | 1: fling 1 (+0.200) | 2: fling 2 (+0.110) | 2: pick_place 1 (-0.040), done 1 | 2: drag 1 (+0.050), done 1 |" in text


def test_fling_widths_split_flings_by_the_distance_between_their_grasps(tmp_path: Path) -> None:
    from fcbv.eval.diagnostics import fling_widths

    def fling(width: float, dcov: float) -> dict:
        return action("fling", 0.5, 0.5 + dcov, width)

    drag = action("drag", 0.5, 0.8, 0.1)  # not a fling: in no bin
    log = [[fling(0.20, 0.00), fling(0.29, 0.10), drag], [fling(0.30, 0.20), fling(0.70, -0.05)]]
    bins = fling_widths(log)
    assert [(b["low"], b["high"], b["count"]) for b in bins] == [(0.0, 0.3, 2), (0.3, 0.45, 1), (0.45, 0.6, 0), (0.6, None, 1)]
    assert bins[0]["dcov_mean"] == pytest.approx(0.05) and bins[2]["dcov_mean"] is None
    text = diagnostics_text(tmp_path, log)
    assert "| method | condition | [0.00, 0.30) m | [0.30, 0.45) m | [0.45, 0.60) m | >= 0.60 m |" in text
    assert "| Hand | unseen | 2 (+0.050) | 1 (+0.200) | 0 | 1 (-0.050) |" in text


def test_a_start_that_crumples_smooth_is_crumpled_again_and_counted(coarse_config) -> None:
    """The coarse garment's crumples leave coverage near 0.9: against a threshold of 0.8 such a
    start is re-drawn with another seed until it lies below (and the count is kept), and a
    garment that never does is refused by name."""
    from fcbv.eval.rollout import REDRAW_SEED_STRIDE, crumpled_starts
    from fcbv.sim.env import GarmentEnv

    env = GarmentEnv(coarse_config)
    kept = crumpled_starts(env, [(0, 1), (1, 2)], batch_size=2)
    assert kept.redrawn == 0 and kept.starts == [(0, 1), (1, 2)]
    below = float(np.sort(kept.coverage)[0]) + 1e-6  # the lower of the two is kept, the other re-drawn
    redrawn = crumpled_starts(env, [(0, 1), (1, 2)], batch_size=2, below=max(below, 0.5), max_redraws=30)
    assert (redrawn.coverage < max(below, 0.5)).all() and redrawn.redrawn >= 1
    assert all(s[1] % REDRAW_SEED_STRIDE in (1, 2) for s in redrawn.starts)
    assert any(s[1] >= REDRAW_SEED_STRIDE for s in redrawn.starts)
    with pytest.raises(ValueError, match=r"garment 0: 3 crumples all left coverage at or above 0.01"):
        crumpled_starts(env, [(0, 1)], below=0.01, max_redraws=2)


def test_done_at_the_threshold_holds_the_first_coverage_above_it(tmp_path: Path) -> None:
    """Trial 1 passes 0.8 after 2 actions and then loses coverage (a Done there keeps 0.85);
    trial 2 passes it and gains on (a Done would lose 0.1); trial 3 never reaches it (as run);
    trial 4 stops early with Done (as run)."""
    from fcbv.eval.diagnostics import rewrite_diagnostics, stopping_at_threshold
    from fcbv.eval.metrics import stopped_at

    raw = [[0.4, 0.6, 0.85, 0.7, 0.6, 0.5], [0.5, 0.82, 0.9, 0.92, 0.92, 0.92], [0.3, 0.5, 0.6, 0.7, 0.75, 0.79], [0.6, 0.81]]
    t = np.stack([pad_trajectory(r, 5) for r in raw])
    held = stopped_at(t, 0.8)
    assert held[0].tolist() == [0.4, 0.6, 0.85, 0.85, 0.85, 0.85]
    assert held[1].tolist() == [0.5, 0.82, 0.82, 0.82, 0.82, 0.82]
    assert held[2].tolist() == t[2].tolist() and held[3].tolist() == t[3].tolist()
    s = stopping_at_threshold(raw, max_actions=5, threshold=0.8, final_actions=5)
    assert s["final_cov"] == pytest.approx((0.5 + 0.92 + 0.79 + 0.81) / 4)
    assert s["final_cov_done_at_threshold"] == pytest.approx((0.85 + 0.82 + 0.79 + 0.81) / 4)
    assert s["difference"]["mean"] == pytest.approx((0.35 - 0.10) / 4)
    assert (s["difference"]["above"], s["difference"]["below"], s["trials_acting_past_threshold"]) == (1, 1, 2)
    # the episodes end at 0.5, 0.92, 0.79, 0.81: two at or above 0.8; trial 1 reached it and lost it
    assert s["end_cov"] == pytest.approx((0.5 + 0.92 + 0.79 + 0.81) / 4)
    assert (s["ended_above"], s["lost_after_reaching"], s["trials"]) == (2, 1, 4)
    results = {"config": {"conditions": ["unseen"], "max_actions": 5, "threshold": 0.8, "final_actions": 5},
               "methods": {"Hand": {"unseen": {"diagnostics": summarise_actions([]), "trajectories": raw}}}}
    (tmp_path / "results.json").write_text(json.dumps(results))
    text = rewrite_diagnostics(tmp_path / "results.json").read_text()
    assert ("| method | condition | FinalCovH5 | with Done at 0.80 | difference | t | trials acting past it | end coverage | "
            "ending >= 0.80 | reached it, ended below |") in text
    assert "| Hand | unseen | 0.755 | 0.818 | +0.062" in text and "| 2 | 0.755 | 2/4 | 1 |" in text
    # end coverage paired against a reference of paired_with, trial by trial
    other = [[0.4, 0.6, 0.85], [0.5, 0.82, 0.9, 0.92, 0.92, 0.90], [0.3, 0.5, 0.6, 0.7, 0.75, 0.84], [0.6, 0.81]]
    results["config"]["paired_with"] = ["Hand"]
    results["methods"]["Other"] = {"unseen": {"diagnostics": summarise_actions([]), "trajectories": other}}
    (tmp_path / "results.json").write_text(json.dumps(results))
    text = rewrite_diagnostics(tmp_path / "results.json").read_text()
    assert "End coverage paired against Hand, unseen garments (4 identical starts):" in text
    assert "| Other | +0.095 ± " in text and "| 2/1/1 |" in text  # ends 0.85 0.90 0.84 0.81: +0.35, -0.02, +0.05, 0


def test_diagnostics_split_the_trials_by_garment_style(tmp_path: Path) -> None:
    """The style table reads each start's style off its garment id with the run's garment
    settings (non-default ones included) and averages FinalCovH5 and end coverage per style; a
    condition whose starts are not procedural tops has none."""
    from dataclasses import asdict

    from fcbv.eval.diagnostics import rewrite_diagnostics, trial_styles
    from fcbv.sim.garments import GarmentConfig, sample_params

    garments = GarmentConfig(base_seed=7)
    by_style = {}
    for g in range(450, 499):
        by_style.setdefault(sample_params(g, garments)[0], []).append(g)
    first, second = sorted(by_style)[:2]
    starts = [[by_style[first][0], 0], [by_style[second][0], 1], [by_style[first][1], 2]]
    raw = [[0.4, 0.6, 0.7, 0.8, 0.9, 0.9, 0.5], [0.5, 0.82, 0.9, 0.92, 0.92, 0.92], [0.3, 0.5]]
    results = {"config": {"conditions": ["unseen"], "max_actions": 6, "final_actions": 5,
                          "sim": {"garments": json.loads(json.dumps(asdict(garments)))}},
               "methods": {"Hand": {"unseen": {"diagnostics": summarise_actions([]), "trajectories": raw, "starts": starts}}}}
    assert trial_styles(results, "unseen") == [first, second, first]
    (tmp_path / "results.json").write_text(json.dumps(results))
    text = rewrite_diagnostics(tmp_path / "results.json").read_text()
    assert f"| method | condition | {first} (2) | {second} (1) |" in text
    # first: FinalCovH5 (0.9 + 0.5) / 2, end (0.5 + 0.5) / 2; second: 0.92 and 0.92
    assert "| Hand | unseen | 0.70 / 0.50 | 0.92 / 0.92 |" in text
    results["methods"]["Hand"]["unseen"]["starts"] = [["shirt.obj", 0], ["shirt.obj", 1], ["shirt.obj", 2]]
    assert trial_styles(results, "unseen") is None
    (tmp_path / "results.json").write_text(json.dumps(results))
    assert "By garment style" not in rewrite_diagnostics(tmp_path / "results.json").read_text()


def test_a_method_s_oracle_settings_reach_its_policy_and_its_fingerprint(tmp_path: Path) -> None:
    from fcbv.eval import evaluate as evaluation
    from fcbv.policy.oracle import OracleConfig

    config = EvalConfig(out=str(tmp_path / "out"))
    reaching = MethodConfig("O", "oracle", oracle=OracleConfig(landmark_reach=0.1))
    assert evaluation.make_method(reaching, config).config.landmark_reach == 0.1
    assert evaluation.make_method(MethodConfig("O", "oracle"), config).config == OracleConfig()
    assert evaluation.method_fingerprint(reaching, config) != evaluation.method_fingerprint(MethodConfig("O", "oracle"), config)
