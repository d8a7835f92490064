"""Shards (round trip, corruption), the resumable collector, and `fcbv collect` / `fcbv data info`."""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from conftest import InterruptedPolicy
from fcbv.cli import main
from fcbv.data.collect import CollectConfig, CollectWorkerError, collect, episode_seed
from fcbv.policy.exploration import RandomPolicy
from fcbv.policy.oracle import OraclePolicy
from fcbv.data.shards import FIELDS, TEMP_PREFIX, ShardError, ShardWriter, read_shard, read_manifest, read_shards
from fcbv.vocabulary import Primitive
from fakes import fake_transitions, small_collect_config



def test_shard_round_trip_is_exact(tmp_path: Path) -> None:
    writer = ShardWriter(tmp_path, {"policy": "oracle"})
    a, b = fake_transitions(3, 0), fake_transitions(2, 3)
    writer.write(a)
    writer.write(b)
    data, errors = read_shards(tmp_path)
    assert errors == [] and read_manifest(tmp_path)["count"] == 5
    for key in FIELDS:
        np.testing.assert_array_equal(data[key], np.concatenate([a[key], b[key]]))
    assert ShardWriter(tmp_path).episodes == {0, 1, 2, 3, 4}  # reopened from the manifest


def test_canonical_coordinates_are_kept_where_every_shard_has_them(tmp_path: Path) -> None:
    """The optional ``canonical`` field round-trips (as float16) and is read only where every
    shard of the read holds it: a folder continued from one collected without it reads as before.
    A field that is neither required nor optional is refused by name."""
    a, b = fake_transitions(3, 0), fake_transitions(2, 3)
    a["canonical"] = np.random.default_rng(0).random(a["points"].shape).astype(np.float32)
    writer = ShardWriter(tmp_path / "with", {"policy": "oracle"})
    writer.write(a)
    data, _ = read_shards(tmp_path / "with")
    np.testing.assert_array_equal(data["canonical"], a["canonical"].astype(np.float16))
    writer = ShardWriter(tmp_path / "mixed", {"policy": "oracle"})
    writer.write(b)
    writer.write(a)
    data, _ = read_shards(tmp_path / "mixed")
    assert "canonical" not in data and len(data["points"]) == 5
    with pytest.raises(ValueError, match=r"unknown fields \['normals'\]"):
        writer.write({**b, "normals": b["points"]})


@pytest.mark.parametrize("damage", ["flip", "truncate"])
def test_a_bad_shard_is_named_and_the_others_still_load(tmp_path: Path, damage: str) -> None:
    writer = ShardWriter(tmp_path)
    writer.write(fake_transitions(3, 0))
    writer.write(fake_transitions(2, 3))
    path = tmp_path / writer.shards[0].name
    blob = bytearray(path.read_bytes())
    if damage == "flip":
        blob[len(blob) // 2] ^= 0xFF
    else:
        blob = blob[: len(blob) // 3]
    path.write_bytes(bytes(blob))
    with pytest.raises(ShardError, match=writer.shards[0].name):
        read_shard(tmp_path, read_manifest(tmp_path)["shards"][0])
    data, errors = read_shards(tmp_path, skip_bad=True)
    assert len(data["reward"]) == 2 and len(errors) == 1 and writer.shards[0].name in errors[0]


def test_writer_rejects_malformed_transitions(tmp_path: Path) -> None:
    bad = fake_transitions(2)
    bad["reward"] = bad["reward"][:1]
    with pytest.raises(ValueError, match="different lengths"):
        ShardWriter(tmp_path).write(bad)
    del bad["reward"]
    with pytest.raises(ValueError, match="missing fields"):
        ShardWriter(tmp_path).write(bad)



def test_killed_collector_resumes_to_the_target_without_duplicates(tmp_path: Path) -> None:
    config = small_collect_config(tmp_path / "ds", target=7)
    with pytest.raises(KeyboardInterrupt):
        collect(config, policy=InterruptedPolicy(interrupt_at=4), progress=False)  # dies in its 2nd batch
    first = ShardWriter(config.out).count
    assert first == 4  # one batch: 2 episodes x 2 steps; the batch in progress is lost
    (Path(config.out) / f"{TEMP_PREFIX}shard-00001.npz.k1ll3d.tmp").write_bytes(b"half written")
    writer = collect(config, policy=RandomPolicy(seed=0), progress=False)
    data, errors = read_shards(config.out)
    assert writer.count == 7 and len(data["reward"]) == 7 and errors == []
    keys = set(zip(data["garment_id"].tolist(), data["seed"].tolist(), data["step"].tolist()))
    assert len(keys) == 7
    assert not list(Path(config.out).glob(f"{TEMP_PREFIX}*"))
    assert set(data["source"]) == {"self_supervised"}
    # every recorded point keeps its canonical (u, v, side) on the flat garment
    assert data["canonical"].shape == data["points"].shape
    uv, side = data["canonical"][..., :2].astype(np.float32), data["canonical"][..., 2]
    assert uv.min() >= 0.0 and uv.max() <= 1.0 and uv.std() > 0.1 and set(np.unique(np.rint(side))) <= {-1.0, 0.0, 1.0}


def test_collect_and_data_info_commands(tmp_path: Path, capsys) -> None:
    out = tmp_path / "ds"
    config = tmp_path / "collect.yaml"
    config.write_text(
        f"out: {out}\ntarget: 3\npolicy: random\nbatch_size: 2\nmax_steps: 2\n"
        "sim:\n  garments:\n    edge_length: 0.05\n  camera:\n    num_points: 300\n  primitives:\n    grasp_radius: 0.04\n"
    )
    assert main(["collect", "--config", str(config)]) == 0
    assert main(["data", "info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "3 transitions" in text and "self_supervised 3" in text
    assert main(["data", "info", str(tmp_path / "nowhere")]) == 2
    assert "no manifest" in capsys.readouterr().err


def test_relabelling_replays_the_exact_states_and_annotates_them(tmp_path: Path) -> None:
    from fcbv.data.collect import RelabelConfig, relabel

    config = small_collect_config(tmp_path / "self", target=6)
    collect(config, progress=False)
    source, _ = read_shards(config.out)
    relabel_config = RelabelConfig(source=config.out, out=str(tmp_path / "relabelled"), share=0.5,
                                   batch_size=3, sim=config.sim)
    first = relabel(replace(relabel_config, limit=1), progress=False)  # stops after the first chosen state
    assert first.count == 1
    writer = relabel(relabel_config, progress=False)  # the same folder goes on to the rest
    data, _ = read_shards(writer.root)
    assert writer.count == 3 and set(data["source"]) == {"annotated"}
    picked = data["episode"]  # the source transition each re-label belongs to
    assert picked[0] == min(picked) and sorted(picked) == list(picked)  # taken in source order
    # the replayed state is the recorded one: its coverage matches to float precision
    np.testing.assert_allclose(data["coverage_before"], source["coverage_before"][picked], atol=1e-5)
    assert relabel(relabel_config, progress=False).count == 3  # a rerun adds nothing


def test_a_dataset_refuses_actions_with_points() -> None:
    """Shards store pixels, and a recorded episode is replayed from them: an action that was
    executed at its own 3D points is refused rather than recorded as if its pixels were."""
    from fcbv.data.collect import transition_record
    from fcbv.vocabulary import Action

    action = Action("fling", (10, 10), (30, 10), points=[(0.0, 0.0, 0.01), (0.2, 0.0, 0.01)])
    with pytest.raises(ValueError, match="records an action's pixels only, and this fling carries 3D points"):
        transition_record(None, action, 0.5, 0.6, 0.1, "self_supervised", "fcbv", 0, 0, 0, 0)


def gate_fixture() -> dict[str, np.ndarray]:
    """Eight labels with known gate outcomes: (primitive, reward, source)."""
    rows = [
        ("fling", 0.5, "annotated"),  # passes
        ("fling", 0.3, "annotated"),  # r = r_c exactly: the gate is strict
        ("drag", 0.31, "self_supervised"),  # passes (the gate ignores the source)
        ("drag", 0.1, "annotated"),
        ("pick_place", 0.2, "annotated"),  # passes only with r_c < 0.2
        ("done", 0.0, "annotated"),  # annotated Done: kept
        ("done", 0.0, "self_supervised"),  # a self-supervised Done: dropped
        ("fling", 0.9, "self_supervised"),  # passes
    ]
    data = fake_transitions(len(rows))
    names = [p.value for p in Primitive]
    data["primitive"] = np.array([names.index(r[0]) for r in rows], dtype=np.int8)
    data["reward"] = np.array([r[1] for r in rows], dtype=np.float32)
    data["source"] = np.array([r[2] for r in rows])
    return data


def test_data_info_counts_the_labels_that_pass_the_class_gate(tmp_path: Path, capsys) -> None:
    from fcbv.data.info import dataset_summary

    ShardWriter(tmp_path / "ds").write(gate_fixture())
    summary = dataset_summary(tmp_path / "ds")
    assert summary["gated_primitives_all"] == {"fling": 2, "drag": 1, "pick_place": 0, "done": 1}  # the paper's gate
    assert summary["gated_primitives"] == {"fling": 3, "drag": 2, "pick_place": 1, "done": 1}  # annotations trusted
    assert dataset_summary(tmp_path / "ds", 0.15)["gated_primitives_all"] == {"fling": 3, "drag": 1, "pick_place": 1, "done": 1}
    assert main(["data", "info", str(tmp_path / "ds"), "--class_reward_threshold", "0.05"]) == 0
    text = capsys.readouterr().out
    assert "(r > 0.05 or annotated Done: the paper's gate on every label) fling 3, drag 2, pick_place 1, done 1" in text
    assert "(annotated, or r > 0.05: the default gate) fling 3, drag 2, pick_place 1, done 1" in text


def test_data_info_splits_transitions_by_the_coverage_before_them(tmp_path: Path, capsys) -> None:
    data = gate_fixture()
    data["coverage_before"] = np.array([0.3, 0.55, 0.6, 0.7, 0.9, 0.95, 0.85, 0.45], dtype=np.float32)
    data["coverage_after"] = data["coverage_before"] + np.array([0.2, 0.1, 0.0, 0.05, -0.1, 0.0, 0.0, 0.1], dtype=np.float32)
    ShardWriter(tmp_path / "ds").write(data)
    assert main(["data", "info", str(tmp_path / "ds")]) == 0
    text = capsys.readouterr().out
    assert "[0.00, 0.50) 2: fling 2 (+0.150)" in text
    assert "[0.50, 0.65) 2: fling 1 (+0.100), drag 1 (+0.000)" in text
    assert "[0.65, 0.80) 1: drag 1 (+0.050)" in text
    assert ">= 0.80 3: pick_place 1 (-0.100), done 2" in text


def test_class_loss_uses_the_same_gate_as_data_info() -> None:
    import inspect

    import torch

    from fcbv.data.labels import CLASS_REWARD_THRESHOLD, class_gate
    from fcbv.models.fcbv_net import BimanualValueTask, class_loss

    assert inspect.signature(BimanualValueTask).parameters["class_reward_threshold"].default == CLASS_REWARD_THRESHOLD
    data = gate_fixture()
    primitive = torch.as_tensor(data["primitive"].astype(np.int64))
    reward, annotated = torch.as_tensor(data["reward"]), torch.as_tensor(data["source"] == "annotated")
    use = class_gate(data["primitive"].astype(np.int64), data["reward"], data["source"] == "annotated")
    torch.testing.assert_close(class_gate(primitive, reward, annotated), torch.as_tensor(use))
    logits = torch.randn(len(primitive), 4, generator=torch.Generator().manual_seed(0))
    loss = class_loss(logits, primitive, reward, annotated, (1.0,) * 4, CLASS_REWARD_THRESHOLD, 1.0)
    expected = torch.nn.functional.cross_entropy(logits[torch.as_tensor(use)], primitive[torch.as_tensor(use)])
    torch.testing.assert_close(loss, expected)


def test_class_targets_make_the_annotated_labels_of_smooth_states_done() -> None:
    import torch

    from fcbv.data.labels import DONE_INDEX, class_targets

    primitive = np.array([0, 2, 1, 2, 3, 0])  # fling, pick_place, drag, pick_place, done, fling
    coverage = np.array([0.95, 0.86, 0.85, 0.60, 0.93, 0.90], dtype=np.float32)
    annotated = np.array([True, True, True, True, True, False])
    assert class_targets(primitive, coverage, annotated).tolist() == primitive.tolist()  # None: as executed
    # at or above 0.85 an annotation is Done; below it, or self-supervised, it stays
    expected = [DONE_INDEX, DONE_INDEX, DONE_INDEX, 2, DONE_INDEX, 0]
    assert class_targets(primitive, coverage, annotated, 0.85).tolist() == expected
    got = class_targets(torch.as_tensor(primitive), torch.as_tensor(coverage), torch.as_tensor(annotated), 0.85)
    assert got.dtype == torch.int64 and got.tolist() == expected
    assert class_targets(primitive, coverage, annotated, 1.0).tolist() == primitive.tolist()
    with pytest.raises(ValueError, match=r"done_coverage must be a coverage in \(0, 1\]"):
        class_targets(primitive, coverage, annotated, 1.5)


def test_gate_scope_trusts_annotations_or_gates_every_label() -> None:
    from fcbv.data.labels import class_gate, gated_counts

    primitive = np.array([1, 1, 2, 0, 3, 3])  # drag, drag, pick_place, fling, done, done
    reward = np.array([0.1, 0.1, 0.2, 0.5, 0.0, 0.0])
    annotated = np.array([True, False, True, False, True, False])
    assert class_gate(primitive, reward, annotated).tolist() == [True, False, True, True, True, False]
    assert class_gate(primitive, reward, annotated, scope="all").tolist() == [False, False, False, True, True, False]
    data = {"primitive": primitive, "reward": reward, "source": np.where(annotated, "annotated", "self_supervised")}
    assert gated_counts(data) == {"fling": 1, "drag": 1, "pick_place": 1, "done": 1}
    assert gated_counts(data, scope="all") == {"fling": 1, "drag": 0, "pick_place": 0, "done": 1}
    with pytest.raises(ValueError, match="scope must be one of"):
        class_gate(primitive, reward, annotated, scope="some")


def oracle_collect_config(out: Path, **kw) -> CollectConfig:
    return small_collect_config(out, policy="oracle", **kw)


def assert_same_transitions(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    for key in FIELDS:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_two_workers_collect_the_same_transitions_as_one(tmp_path: Path) -> None:
    one = collect(oracle_collect_config(tmp_path / "one", target=9), progress=False)
    two = collect(oracle_collect_config(tmp_path / "two", target=9, workers=2), progress=False)
    assert [s.episodes for s in one.shards] == [s.episodes for s in two.shards]
    assert_same_transitions(read_shards(one.root)[0], read_shards(two.root)[0])
    assert two.count == 9


class FailingOracle(OraclePolicy):
    """The oracle, except on one episode's first action: it raises, or exits its process."""

    def __init__(self, episode: int, exit_code: int | None = None) -> None:
        super().__init__()
        self.seed, self.exit_code = episode_seed(CollectConfig(), episode), exit_code

    def act(self, observations):
        if self.seed in self.env.seeds and self.env.steps.max() == 0:
            if self.exit_code is not None:
                os._exit(self.exit_code)
            raise ValueError("the oracle broke")
        return super().act(observations)


@pytest.mark.timeout(300)
def test_a_failing_worker_stops_the_run_with_its_error_and_a_rerun_completes_it(tmp_path: Path) -> None:
    config = oracle_collect_config(tmp_path / "ds", target=9, workers=2)
    # batch 1, worker 1's first: it fails on its first action, long before worker 0's batch 0 alone
    # could reach the target (a failing batch the run might not need would race the target)
    with pytest.raises(CollectWorkerError, match=r"worker 1 failed on episodes \[2, 3\](.|\n)*the oracle broke"):
        collect(config, policy=FailingOracle(episode=2), progress=False)
    assert {e for s in ShardWriter(config.out).shards for e in s.episodes} <= {0, 1}
    with pytest.raises(CollectWorkerError, match=r"worker 0 died \(exit code 3\)"):
        collect(config, policy=FailingOracle(episode=len(ShardWriter(config.out).episodes), exit_code=3), progress=False)
    collect(config, progress=False)
    reference = collect(oracle_collect_config(tmp_path / "reference", target=9), progress=False)
    data = read_shards(config.out)[0]
    order = np.lexsort((data["step"], data["episode"]))
    assert_same_transitions({k: v[order] for k, v in data.items()}, read_shards(reference.root)[0])


def test_the_model_policy_collects_with_the_configs_selection_and_its_fingerprint_holds_it(tmp_path: Path, monkeypatch) -> None:
    from types import SimpleNamespace

    import fcbv.policy.torch_backend as torch_backend
    from fcbv.data.collect import collection_settings, make_policy
    from fcbv.data.shards import FINGERPRINT
    from fcbv.policy.select import PolicyConfig

    seen = []
    monkeypatch.setattr(torch_backend, "torch_policy",
                        lambda checkpoint, config, device, ensemble=(): seen.append(config) or SimpleNamespace(name="fcbv"))
    checkpoint = tmp_path / "model.ckpt"
    checkpoint.write_bytes(b"weights")
    config = CollectConfig(policy="model", checkpoint=str(checkpoint), epsilon=0.0, seed=3,
                           selection=PolicyConfig(num_points=1024, min_grasp_width=0.2))
    policy = make_policy(config)
    assert seen == [PolicyConfig(num_points=1024, min_grasp_width=0.2, seed=3)]  # the collection's seed draws
    other = CollectConfig(**{**config.__dict__, "selection": PolicyConfig()})
    first, second = collection_settings(config, policy), collection_settings(other, policy)
    assert first["selection"]["num_points"] == 1024 and second["selection"]["num_points"] is None
    assert first[FINGERPRINT] != second[FINGERPRINT]  # a resume with another selection is refused


def test_ctrl_c_in_fcbv_data_relabel_says_what_is_stored_and_exits_130(tmp_path: Path, monkeypatch, capsys) -> None:
    import fcbv.data.collect as collection

    config = small_collect_config(tmp_path / "self", target=4)
    collect(config, progress=False)
    out = tmp_path / "relabelled"
    args = ["data", "relabel", "--relabel.source", config.out, "--relabel.out", str(out), "--relabel.share", "1.0",
            "--relabel.batch_size", "2", "--relabel.sim.garments.edge_length", str(config.sim.garments.edge_length),
            "--relabel.sim.camera.num_points", "300", "--relabel.sim.primitives.grasp_radius", str(config.sim.primitives.grasp_radius)]
    batches, relabel_batch = [], collection._relabel_batch

    def interrupted_in_the_second_batch(*a, **k):
        batches.append(1)
        if len(batches) == 2:
            raise KeyboardInterrupt
        return relabel_batch(*a, **k)

    monkeypatch.setattr(collection, "_relabel_batch", interrupted_in_the_second_batch)
    assert main(args) == 130
    captured = capsys.readouterr()
    assert captured.err.strip().splitlines() == [f"fcbv data relabel: interrupted; {out} holds 2 re-labels of states from "
                                                 f"{config.out}; run the same command again to resume"]
    assert "Traceback" not in captured.out + captured.err
    monkeypatch.undo()
    assert main(args) == 0
    assert read_manifest(out)["count"] == 4


def test_a_branching_collection_records_alternatives_simulated_from_the_same_state(tmp_path: Path) -> None:
    from fcbv.data.collect import RelabelConfig, main_line, relabel
    from fcbv.sim.env import GarmentEnv
    from fcbv.vocabulary import Action

    config = small_collect_config(tmp_path / "branching", target=12, max_steps=2, branches=2, policy="oracle")
    config = replace(config, selection=replace(config.selection, min_grasp_width=0.2))
    collect(config, progress=False)
    data, _ = read_shards(config.out)
    branch = ~main_line(data)
    assert branch.sum() == 2 * (~branch).sum()  # two alternatives per action (a Done would have none; the oracle says none here)
    assert set(data["source"][branch]) == {"self_supervised"} and set(data["source"][~branch]) == {"annotated"}
    from fcbv.data.info import dataset_summary
    assert dataset_summary(config.out)["policies"] == {"oracle": 4, "oracle+branch": 8}
    env = GarmentEnv(config.sim)
    for k in np.flatnonzero(branch):
        main_k = np.flatnonzero(~branch & (data["episode"] == data["episode"][k]) & (data["step"] == data["step"][k]))
        assert len(main_k) == 1
        m = int(main_k[0])
        assert data["primitive"][k] == data["primitive"][m] and data["coverage_before"][k] == data["coverage_before"][m]
        np.testing.assert_array_equal(data["points"][k], data["points"][m])  # the same observed state
        pts, px = data["points"][k], data["pixels"][k]
        grasp = [int(np.argmin(np.linalg.norm(px - data[p][k], axis=1))) for p in ("p1", "p2")]
        assert np.linalg.norm(pts[grasp[0]] - pts[grasp[1]]) >= 0.2  # Fling/Drag grippers apart in 3D
        # replaying the episode to that step and taking the alternative gives the recorded outcome
        env.reset(int(data["garment_id"][k]), seed=int(data["seed"][k]))
        for s in range(int(data["step"][k])):
            j = int(np.flatnonzero(~branch & (data["episode"] == data["episode"][k]) & (data["step"] == s))[0])
            env.step(Action(list(Primitive)[int(data["primitive"][j])], tuple(data["p1"][j]), tuple(data["p2"][j])))
        _, _, after, _ = env.step(Action(list(Primitive)[int(data["primitive"][k])], tuple(data["p1"][k]), tuple(data["p2"][k])))
        assert abs(float(np.asarray(after).ravel()[0]) - float(data["coverage_after"][k])) < 1e-5
    # a re-labelling replays a branching dataset along each episode's own actions
    relabelled = relabel(RelabelConfig(source=config.out, out=str(tmp_path / "relabelled"), share=1.0, batch_size=4,
                                       sim=config.sim), progress=False)
    rel, _ = read_shards(relabelled.root)
    np.testing.assert_allclose(rel["coverage_before"], data["coverage_before"], atol=1e-5)
    with pytest.raises(ValueError, match="branches"):
        collect(replace(config, branches=-1), progress=False)


def test_alternative_actions_keep_the_primitive_and_the_grasp_width() -> None:
    from types import SimpleNamespace

    from fcbv.policy.exploration import alternative_actions
    from fcbv.vocabulary import Action

    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(-0.3, 0.3, (200, 2)), rng.uniform(0.0, 0.05, 200)])
    obs = SimpleNamespace(points=points, pixels=points[:, :2] * 100 + 96, mask=np.ones((192, 192), bool))
    for primitive in ("fling", "drag"):
        alternatives = alternative_actions(obs, Action(primitive, (1, 1), (2, 2)), 20, rng, min_width=0.35)
        assert len(alternatives) == 20 and {a.primitive.value for a in alternatives} == {primitive}
        for a in alternatives:
            i, j = (int(np.argmin(np.linalg.norm(obs.pixels - np.asarray(p), axis=1))) for p in (a.p1, a.p2))
            assert i != j and np.linalg.norm(points[i] - points[j]) >= 0.35
    # wider than any pair: the two farthest-apart points
    wide = alternative_actions(obs, Action("fling", (1, 1), (2, 2)), 3, rng, min_width=5.0)
    ends = {tuple(np.round(p, 6)) for a in wide for p in (a.p1, a.p2)}
    assert len(ends) == 2
    places = alternative_actions(obs, Action("pick_place", (1, 1), (2, 2)), 5, rng)
    assert all(a.primitive.value == "pick_place" and 0 <= min(a.p2) and max(a.p2) < 192 for a in places)
    assert alternative_actions(obs, Action("done"), 5, rng) == []


class _SlopeBackend:
    """Always Fling; every head's Q rises along x; NN_Q = the two Q values summed."""

    name = "slope"

    def scores(self, points, colors, pixels):
        b, n = points.shape[:2]
        q = np.repeat(points[:, None, :, 0], 4, axis=1).astype(np.float32)
        d = np.zeros((b, 4, n, 11), np.float32)
        d[..., 0] = q
        return {"logits": np.tile(np.array([5, 0, 0, 0], np.float32), (b, 1)), "q": q, "descriptors": d}

    def pair_values(self, first, second):
        return first[:, 0] + second[:, 0]


def test_candidate_branches_are_pairs_the_learned_policy_ranks(tmp_path: Path) -> None:
    from types import SimpleNamespace

    from fcbv.data.collect import main_line
    from fcbv.policy.select import PolicyConfig, SelectingPolicy

    selection = PolicyConfig(candidates=8, spread=0.05, min_grasp_width=0.2)
    policy = SelectingPolicy(_SlopeBackend(), selection)
    config = small_collect_config(tmp_path / "candidates", target=6, max_steps=1, branches=2, branch_pairs="candidates",
                                  selection=selection)
    collect(config, policy=policy, progress=False)
    data, _ = read_shards(config.out)
    branch = ~main_line(data)
    assert branch.sum() == 4
    for k in np.flatnonzero(branch):
        obs = SimpleNamespace(points=data["points"][k], colors=data["colors"][k] / 255.0, pixels=data["pixels"][k])
        pair = (tuple(map(float, data["p1"][k])), tuple(map(float, data["p2"][k])))
        assert pair in policy.candidate_pairs(obs, "fling")
    with pytest.raises(ValueError, match="draws the pairs a learned policy ranks"):
        collect(replace(config, out=str(tmp_path / "random"), policy="random"), progress=False)
    with pytest.raises(ValueError, match="branch_pairs must be one of"):
        collect(replace(config, branch_pairs="best"), progress=False)


def test_data_info_splits_the_flings_by_garment_style(tmp_path: Path, capsys) -> None:
    """Per style of the flung garments: the flings, their mean coverage change and the share that
    gained nothing; styles read with the collection's recorded garment settings."""
    from fcbv.data.info import dataset_summary
    from fcbv.sim.garments import GarmentConfig, sample_params

    by_style = {}
    for g in range(450):
        by_style.setdefault(sample_params(g, GarmentConfig())[0], []).append(g)
    a, b = sorted(by_style)[:2]
    data = fake_transitions(4)
    names = [p.value for p in Primitive]
    data["primitive"] = np.array([names.index(n) for n in ("fling", "fling", "fling", "drag")], dtype=np.int8)
    data["garment_id"] = np.array([by_style[a][0], by_style[a][1], by_style[b][0], by_style[b][0]], dtype=np.int32)
    data["coverage_before"] = np.array([0.4, 0.5, 0.5, 0.7], dtype=np.float32)
    data["coverage_after"] = np.array([0.7, 0.51, 0.6, 0.9], dtype=np.float32)
    ShardWriter(tmp_path / "ds").write(data)
    styles = dataset_summary(tmp_path / "ds")["fling_styles"]
    assert set(styles) == {a, b}
    assert styles[a]["count"] == 2 and styles[a]["dcov_mean"] == pytest.approx(0.155, abs=1e-6) and styles[a]["no_gain"] == 0.5
    assert styles[b] == {"count": 1, "dcov_mean": pytest.approx(0.1, abs=1e-6), "no_gain": 0.0}  # the drag is not a fling
    assert main(["data", "info", str(tmp_path / "ds")]) == 0
    assert f"{a} 2 (+0.155, 50 %)" in capsys.readouterr().out


def test_data_info_names_recorded_garment_settings_it_cannot_read(tmp_path: Path) -> None:
    """A dataset whose recorded garment settings are not GarmentConfig's fields is an error that
    names the dataset and the field; ids beyond the registry (loaded meshes) just have no styles."""
    from fcbv.data.info import fling_styles

    data = fake_transitions(2)
    data["primitive"] = np.zeros(2, dtype=np.int8)  # two flings
    data["garment_id"] = np.array([3, 4], dtype=np.int32)
    ShardWriter(tmp_path / "odd", metadata={"sim": {"garments": {"edge_length": 0.025, "sleeve_colour": "red"}}}).write(data)
    with pytest.raises(ValueError, match=r"odd: the recorded garment settings .*sleeve_colour"):
        fling_styles(tmp_path / "odd", data)
    data["garment_id"] = np.array([100_000, 100_001], dtype=np.int32)
    ShardWriter(tmp_path / "meshes").write(data)
    assert fling_styles(tmp_path / "meshes", data) == {}
