"""Deformation pools: stored states, rendering on load, and point-to-point correspondence."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
import pytest

from conftest import coarse_sim_config
from fcbv.data.pools import DeformationPool, PoolConfig, build_pools, front_share_by_state, match_by_canonical
from fcbv.sim.camera import CameraConfig
from fcbv.sim.env import GarmentEnv
from fakes import tiny_network


@pytest.fixture(scope="module")
def pool(tmp_path_factory) -> DeformationPool:
    root = tmp_path_factory.mktemp("pool")
    config = PoolConfig(out=str(root), garments=2, states=3, random_actions=0, batch_size=2,
                        sim=coarse_sim_config(camera=CameraConfig(num_points=800)))
    build_pools(config, progress=False)
    return DeformationPool(root, GarmentEnv(config.sim))


def test_pool_holds_the_flat_state_and_distinct_deformations(pool: DeformationPool) -> None:
    assert pool.garment_ids == [0, 1]
    q = pool.positions(0)
    garment = pool.env.registry[0]
    assert q.shape == (3, garment.num_vertices, 3)
    np.testing.assert_allclose(q[0][:, :2], garment.vertices[:, :2], atol=1e-5)  # state 0 is flat
    assert np.abs(q[1] - q[0]).max() > 0.05 and np.abs(q[2] - q[1]).max() > 0.05


def test_points_carry_the_canonical_coordinates_of_where_they_lie(pool: DeformationPool) -> None:
    """On the flat state, canonical (u, v) is the normalised position in the pattern, so it can
    be checked against the point's own x, y; seen from above, the front layer shows."""
    garment = pool.env.registry[0]
    obs = pool.observe([(0, 0)], np.random.default_rng(0))[0]
    lo, hi = garment.vertices[:, :2].min(axis=0), garment.vertices[:, :2].max(axis=0)
    expected_uv = (obs.points[:, :2] - lo) / (hi - lo)
    np.testing.assert_allclose(obs.canonical[:, :2], expected_uv, atol=0.01)
    assert np.mean(obs.canonical[:, 2] > 0) > 0.9


def test_canonical_coordinates_follow_the_cloth_through_a_deformation(pool: DeformationPool) -> None:
    """On a crumpled state each point's canonical coordinates are those of the cloth it lies
    on: the nearest simulated vertex has nearly the same (u, v)."""
    from scipy.spatial import cKDTree

    garment = pool.env.registry[0]
    deformed = pool.observe([(0, 2)], np.random.default_rng(1))[0]
    _, nearest = cKDTree(pool.positions(0)[2]).query(deformed.points)
    gap = np.linalg.norm(deformed.canonical[:, :2] - garment.canonical[nearest, :2], axis=1)
    assert np.median(gap) < 0.03


def test_matching_two_clouds_by_canonical_coordinates() -> None:
    a = np.array([[0.1, 0.2, 1.0], [0.9, 0.5, -1.0]])
    b = np.array([[0.9, 0.52, -1.0], [0.12, 0.2, 1.0], [0.1, 0.2, -1.0]])
    index, distance = match_by_canonical(a, b)
    assert index.tolist() == [1, 0]  # the front point is not matched to the back one below it
    np.testing.assert_allclose(distance, [0.02, 0.02], atol=1e-9)


def test_rerun_skips_garments_already_in_the_pool(pool: DeformationPool) -> None:
    config = PoolConfig(out=str(pool.root), garments=2, states=3, random_actions=0, batch_size=2,
                        sim=pool.env.config)
    before = (pool.root / "garment-000.npz").stat().st_mtime_ns
    build_pools(config, progress=False)
    assert (pool.root / "garment-000.npz").stat().st_mtime_ns == before


def test_front_share_is_near_one_flat_and_near_zero_turned_over(pool: DeformationPool, tmp_path: Path) -> None:
    """The pool records, state by state, the share of visible points on the front layer; a flat
    top shows its front, the same top turned over (180 degrees about its long axis) its back."""
    from fcbv.data.shards import sha256_of

    recorded = json.loads((pool.root / "pool.json").read_text())["front_share"]
    assert recorded["garments"] == 2 and len(recorded["by_state"]) == 3
    assert recorded["by_state"][0] > 0.9 and all(0.0 <= s <= 1.0 for s in recorded["by_state"])
    flat = pool.positions(0)[0]
    turned = flat * np.array([-1.0, 1.0, -1.0], np.float32) + np.array([0.0, 0.0, flat[:, 2].max()], np.float32)
    np.savez(tmp_path / "garment-000.npz", positions=np.stack([flat, turned]))
    (tmp_path / "pool.json").write_text(json.dumps(
        {"settings": {}, "garments": {"0": {"file": "garment-000.npz", "states": 2, "sha256": sha256_of(tmp_path / "garment-000.npz")}}}))
    shares = front_share_by_state(DeformationPool(tmp_path, pool.env))
    assert shares.shape == (2,) and shares[0] > 0.9 and shares[1] < 0.1, shares


def test_data_pools_command(tmp_path: Path, capsys) -> None:
    from fcbv.cli import main

    config = tmp_path / "pools.yaml"
    config.write_text(
        f"out: {tmp_path / 'pool'}\nsplit: unseen\ngarments: 1\nstates: 2\nrandom_actions: 0\n"
        "sim:\n  garments:\n    edge_length: 0.05\n  camera:\n    num_points: 300\n"
    )
    assert main(["data", "pools", "--config", str(config)]) == 0
    out = capsys.readouterr().out
    assert "1 garments, 2 states each; visible front share by state: " in out
    shares = [float(s) for s in out.split("by state: ")[1].split()]
    assert len(shares) == 2 and shares[0] > 0.9
    assert (tmp_path / "pool" / "garment-450.npz").exists()


def test_deformations_mode_yields_matched_pairs(pool: DeformationPool) -> None:
    from fcbv.data.datamodule import GarmentDataModule

    dm = GarmentDataModule(str(pool.root), mode="deformations", batch_size=2, pairs_per_epoch=12,
                           cross_garment_probability=0.5, sim=pool.env.config)
    dm.setup()
    batch = next(iter(dm.train_dataloader()))
    n = pool.env.config.camera.num_points
    assert batch["points_a"].shape == (2, n, 3) and batch["canonical_b"].shape == (2, n, 3)
    kinds = {bool(dm.train_set[i]["same_garment"]) for i in range(len(dm.train_set))}
    assert kinds == {True, False}  # both L_CD and L_CO pairs occur
    same = next(dm.train_set[i] for i in range(len(dm.train_set)) if dm.train_set[i]["same_garment"])
    assert same["garment_ids"][0] == same["garment_ids"][1]
    assert not torch.equal(same["points_a"], same["points_b"])  # two different states


def test_features_eval_scores_matchers_and_writes_its_outputs(pool: DeformationPool, tmp_path: Path) -> None:
    from fcbv.cli import main
    from fcbv.eval.correspondence import CorrespondenceConfig, canonical_distances, evaluate_pairs
    from fcbv.models.features import FeatureExtractor, export_features
    from fcbv.models.ops import gather_points
    from fcbv.data.datamodule import DeformationPairDataset

    config = CorrespondenceConfig(pairs=2, queries=64, sim=pool.env.config)
    batch = next(iter(torch.utils.data.DataLoader(DeformationPairDataset(pool, 2, 0.5, 0), batch_size=2)))

    def truth(b, query):  # the canonical correspondence itself: every visible query is right
        return canonical_distances(gather_points(b["canonical_a"], query), b["canonical_b"], 1.0).argmin(-1)

    def farthest(b, query):  # the point of B farthest from the truth: always wrong
        t = gather_points(b["points_b"], truth(b, query))
        return torch.cdist(t, b["points_b"]).argmax(-1)

    sizes = torch.tensor([pool.env.registry[int(g)].size for g in batch["garment_ids"][:, 1]])
    acc = evaluate_pairs(batch, {"truth": truth, "farthest": farthest}, config, sizes, torch.Generator().manual_seed(0))
    assert torch.all(acc["truth"] == 1.0) and torch.all(acc["farthest"] == 0.0)

    features = export_features(FeatureExtractor(tiny_network()), tmp_path / "f.pt")
    out = tmp_path / "eval"
    args = ["features", "eval", "--features.features", str(features), "--features.pool", str(pool.root),
            "--features.out", str(out), "--features.pairs", "2", "--features.queries", "32",
            "--features.figure_states", "2", "--features.sim.garments.edge_length", str(pool.env.config.garments.edge_length),
            "--features.sim.camera.num_points", "800", "--features.sim.primitives.grasp_radius", "0.04",
            "--features.state_gaps", "[0, 1]"]
    assert main(args) == 0
    import json

    results = json.loads((out / "results.json").read_text())
    assert len(results["rows"]) == 3 * 4 and [r["gap"] for r in results["gap_rows"]] == [0, 0, 0, 1, 1, 1]
    # one state rendered twice: xyz is nearly right, a state later it is not
    xyz = {r["gap"]: r["acc_size"] for r in results["gap_rows"] if r["method"] == "nearest normalised xyz"}
    assert xyz[0] > 0.9 and xyz[1] < xyz[0]
    assert all(0.0 <= r["acc_distance"] <= r["acc_size"] <= 1.0 for r in results["gap_rows"])
    assert "states apart" in (out / "table.md").read_text()
    assert all(0.0 <= r["acc_distance"] <= r["acc_size"] <= 1.0 for r in results["rows"])
    assert (out / "features-pca.png").stat().st_size > 1000 and "| pretrained F_feat |" in (out / "table.md").read_text()
    assert main(["features", "eval", "--features.features", str(tmp_path / "none.pt")]) == 2


def test_fit_pretrains_from_a_yaml_config_with_the_default_logger(pool: DeformationPool, tmp_path: Path, monkeypatch) -> None:
    """``fcbv fit --config`` runs a training step of the pre-trainer on pool pairs, logs to an
    offline W&B run under the trainer's root and writes a checkpoint."""
    import yaml

    from fcbv.cli import main

    monkeypatch.setenv("WANDB_MODE", "offline")
    sim = pool.env.config
    network = dict(
        in_channels=3,
        set_abstractions=[dict(samples=64, radius=0.1, neighbours=8, mlp=[16]), dict(samples=16, radius=0.3, neighbours=8, mlp=[32])],
        global_mlp=None, propagations=[dict(k=3, mlp=[32]), dict(k=3, mlp=[16])], head=[16],
    )
    config = {
        "seed_everything": 0,
        "trainer": {"max_steps": 2, "limit_val_batches": 1, "accelerator": "cpu", "default_root_dir": str(tmp_path / "run"),
                    "enable_progress_bar": False, "reload_dataloaders_every_n_epochs": 1},
        "model": {"class_path": "fcbv.models.features.FeaturePretrainer",
                  "init_args": {"network": network, "anchors": 16, "negatives": 8}},
        "data": {"class_path": "fcbv.data.datamodule.GarmentDataModule",
                 "init_args": {"mode": "deformations", "roots": [str(pool.root)], "pairs_per_epoch": 4, "batch_size": 2,
                               "augment": {"flip_probability": 0.0},
                               "sim": {"garments": {"edge_length": sim.garments.edge_length}, "camera": {"num_points": 800}}}},
    }
    path = tmp_path / "pretrain.yaml"
    path.write_text(yaml.safe_dump(config))
    assert main(["fit", "--config", str(path)]) == 0
    import wandb

    wandb.finish()  # what the end of a `fcbv fit` process does: the offline run's records are flushed
    assert list((tmp_path / "run").rglob("*.ckpt"))
    runs = list((tmp_path / "run" / "wandb").glob("offline-run-*/run-*.wandb"))
    assert len(runs) == 1
    record = runs[0].read_bytes()  # the offline run's protobuf records: its name, group and config
    assert b"FeaturePretrainer" in record and b"fcbv_config" in record and b"anchors" in record
    metrics = (tmp_path / "run" / "csv" / "metrics.csv").read_text()
    assert "val/loss" in metrics.splitlines()[0]  # the logged columns


def test_default_loggers_name_runs_after_their_folder_and_honour_wandb_disabled(tmp_path: Path, monkeypatch) -> None:
    from lightning.pytorch.loggers import CSVLogger, WandbLogger

    from fcbv.trainer import default_loggers, run_name

    assert run_name("runs/fcbv-cpu") == run_name("runs/fcbv-cpu/") == "fcbv-cpu"
    monkeypatch.setenv("WANDB_MODE", "disabled")
    (csv,) = default_loggers(str(tmp_path), name="x", group="FCBVNet")
    assert isinstance(csv, CSVLogger) and Path(csv.log_dir) == tmp_path / "csv"
    assert not (tmp_path / "wandb").exists()
    monkeypatch.setenv("WANDB_MODE", "offline")
    wandb_logger, csv = default_loggers(str(tmp_path), name="fcbv-cpu", group="FCBVNet")
    assert isinstance(wandb_logger, WandbLogger) and isinstance(csv, CSVLogger)
    assert wandb_logger._wandb_init["name"] == "fcbv-cpu" and wandb_logger._wandb_init["group"] == "FCBVNet"


def test_mild_pools_start_from_the_flat_garment(tmp_path: Path) -> None:
    """``crumpled: false`` with no random actions leaves every state the flat one; the setting is
    part of the pool's identity."""
    from fcbv.data.shards import ShardError

    sim = coarse_sim_config(camera=CameraConfig(num_points=300))
    config = PoolConfig(out=str(tmp_path), garments=1, states=2, random_actions=0, crumpled=False, batch_size=1, sim=sim)
    build_pools(config, progress=False)
    q = DeformationPool(tmp_path, GarmentEnv(sim)).positions(0)
    np.testing.assert_allclose(q[1], q[0], atol=1e-6)
    with pytest.raises(ShardError, match="other settings"):
        build_pools(PoolConfig(out=str(tmp_path), garments=1, states=2, random_actions=0, batch_size=1, sim=sim), progress=False)


def test_chain_pools_continue_each_state_from_the_previous_one(tmp_path: Path) -> None:
    """``chain: true``: state 0 is flat and every later state is one random action on from the
    one before, so the trajectory drifts away from flat; crumpling and chaining exclude each other."""
    sim = coarse_sim_config(camera=CameraConfig(num_points=300))
    config = PoolConfig(out=str(tmp_path), garments=1, states=4, random_actions=1, crumpled=False, chain=True, batch_size=1, sim=sim)
    manifest = build_pools(config, progress=False)
    assert manifest["settings"]["chain"] is True
    q = DeformationPool(tmp_path, GarmentEnv(sim)).positions(0)
    assert np.isfinite(q).all()
    steps = [np.abs(q[k + 1] - q[k]).max() for k in range(3)]
    assert min(steps) > 1e-3, steps  # every state is one action on
    with pytest.raises(ValueError, match="crumpled: false"):
        PoolConfig(chain=True)


def test_pool_actions_set_the_random_primitives(tmp_path: Path) -> None:
    """``actions.primitive_weights`` reaches the random policy (Done only: the chain never
    moves) and is part of the pool's identity."""
    from fcbv.policy.exploration import RandomPolicyConfig

    sim = coarse_sim_config(camera=CameraConfig(num_points=300))
    config = PoolConfig(out=str(tmp_path), garments=1, states=3, random_actions=1, crumpled=False, chain=True, batch_size=1,
                        actions=RandomPolicyConfig(primitive_weights=(0.0, 0.0, 0.0, 1.0)), sim=sim)
    manifest = build_pools(config, progress=False)
    assert manifest["settings"]["primitive_weights"] == [0.0, 0.0, 0.0, 1.0]
    q = DeformationPool(tmp_path, GarmentEnv(sim)).positions(0)
    np.testing.assert_allclose(q[2], q[0], atol=1e-6)


class _FakePool:
    garment_ids = [0, 1, 2]

    def num_states(self, garment_id: int) -> int:
        return 10


def test_state_gap_curriculum_bounds_and_grows_the_distance_between_paired_states() -> None:
    from fcbv.data.datamodule import DeformationPairDataset

    dataset = DeformationPairDataset(_FakePool(), pairs=1, cross_garment_probability=0.5, state_gap=(1, 5), state_gap_epochs=4)
    rng = np.random.default_rng(0)
    gaps = {}
    for epoch in (0, 2, 4, 9):
        dataset.epoch = epoch
        pairs = [dataset._states(rng, 10, 10, cross=bool(i % 2)) for i in range(400)]
        same = [abs(a - b) for i, (a, b) in enumerate(pairs) if i % 2 == 0]
        assert min(same) >= 1  # one garment never pairs a state with itself
        gaps[epoch] = max(abs(a - b) for a, b in pairs)
        assert all(0 <= s < 10 for pair in pairs for s in pair)
    assert gaps == {0: 1, 2: 3, 4: 5, 9: 5}
    with pytest.raises(ValueError, match="state_gap"):
        DeformationPairDataset(_FakePool(), pairs=1, state_gap=(0, 3))


def test_exact_gap_pairs_states_a_fixed_distance_apart() -> None:
    from fcbv.data.datamodule import DeformationPairDataset

    dataset = DeformationPairDataset(_FakePool(), pairs=1, cross_garment_probability=0.0, exact_gap=3)
    rng = np.random.default_rng(0)
    pairs = [dataset._states(rng, 10, 10, cross=False) for _ in range(200)]
    assert all(b - a == 3 and 0 <= a for a, b in pairs) and max(b for _, b in pairs) == 9
    with pytest.raises(ValueError, match="garment 0 of the pool has 10"):
        DeformationPairDataset(_FakePool(), pairs=1, cross_garment_probability=0.0, exact_gap=10)
    with pytest.raises(ValueError, match="cross_garment_probability"):
        DeformationPairDataset(_FakePool(), pairs=1, cross_garment_probability=0.5, exact_gap=1)


def test_ctrl_c_in_fcbv_data_pools_says_what_is_stored_and_exits_130(tmp_path: Path, monkeypatch, capsys) -> None:
    import fcbv.data.pools as pools
    from fcbv.cli import main

    class InterruptedInTheSecondGarment(pools.RandomPolicy):
        calls = 0

        def act(self, observations):
            type(self).calls += 1
            if type(self).calls == 2:
                raise KeyboardInterrupt
            return super().act(observations)

    out = tmp_path / "pool"
    config = tmp_path / "pools.yaml"
    config.write_text(f"out: {out}\nsplit: unseen\ngarments: 2\nstates: 2\nrandom_actions: 1\nbatch_size: 1\n"
                      "sim:\n  garments:\n    edge_length: 0.05\n  camera:\n    num_points: 300\n")
    monkeypatch.setattr(pools, "RandomPolicy", InterruptedInTheSecondGarment)
    assert main(["data", "pools", "--config", str(config)]) == 130
    captured = capsys.readouterr()
    assert captured.err.strip().splitlines() == [f"fcbv data pools: interrupted; {out} holds 1 finished garments; "
                                                 "run the same command again to resume"]
    assert "Traceback" not in captured.out + captured.err
    monkeypatch.undo()
    assert main(["data", "pools", "--config", str(config)]) == 0
    assert len(json.loads((out / "pool.json").read_text())["garments"]) == 2


def test_linear_schedule_rises_from_first_to_last_and_stays() -> None:
    from fcbv.data.datamodule import linear_schedule

    assert [linear_schedule(2, 30, 4, e) for e in range(7)] == [2, 9, 16, 23, 30, 30, 30]
    assert [linear_schedule(1, 7, 8, e) for e in (0, 1, 4, 8, 20)] == [1, 2, 4, 7, 7]  # rounded to the nearest
    assert [linear_schedule(5, 5, 1, e) for e in (0, 3)] == [5, 5]


class _RecordingPool(_FakePool):
    """Renders nothing: records the ``(garment, state)`` pairs asked for."""

    def __init__(self) -> None:
        self.asked: list[tuple[int, int]] = []

    def observe(self, pairs, rng):
        from types import SimpleNamespace

        self.asked += pairs
        cloud = np.zeros((4, 3), np.float32)
        return [SimpleNamespace(points=cloud, colors=cloud, canonical=cloud) for _ in pairs]


def test_deformation_level_curriculum_draws_states_up_to_the_epochs_level() -> None:
    from fcbv.data.datamodule import DeformationPairDataset

    pool = _RecordingPool()
    dataset = DeformationPairDataset(pool, pairs=300, cross_garment_probability=0.5, deformation_level=(2, 9),
                                     deformation_level_epochs=7)
    highest = {}
    for epoch, level in ((0, 2), (1, 3), (4, 6), (7, 9), (12, 9)):
        dataset.epoch, pool.asked = epoch, []
        assert dataset.max_level == level
        items = [dataset[i] for i in range(len(dataset))]
        highest[epoch] = max(state for _, state in pool.asked)
        same = [items[i]["same_garment"].item() for i in range(len(items))]
        states = list(zip(pool.asked[::2], pool.asked[1::2]))
        assert all(a[1] != b[1] for (a, b), s in zip(states, same) if s)  # one garment: two different states
    assert highest == {0: 2, 1: 3, 4: 6, 7: 9, 12: 9}
    # with a state gap both bounds hold
    both = DeformationPairDataset(_FakePool(), pairs=1, cross_garment_probability=0.5, state_gap=(1, 1),
                                  deformation_level=(4, 4))
    rng = np.random.default_rng(0)
    pairs = [both._states(rng, 10, 10, cross=bool(i % 2)) for i in range(300)]
    assert max(max(p) for p in pairs) == 4 and max(abs(a - b) for a, b in pairs) == 1
    assert DeformationPairDataset(_FakePool(), pairs=1).max_level is None
    with pytest.raises(ValueError, match="deformation_level"):
        DeformationPairDataset(_FakePool(), pairs=1, deformation_level=(0, 3))
    with pytest.raises(ValueError, match="deformation_level_epochs"):
        DeformationPairDataset(_FakePool(), pairs=1, deformation_level=(1, 3), deformation_level_epochs=0)


def test_deformation_level_rises_with_the_epoch_in_a_lightning_run(pool: DeformationPool, monkeypatch) -> None:
    """With ``reload_dataloaders_every_n_epochs: 1`` the level reaches the training pairs each
    epoch (states 0..1 first, then 0..2), and the tolerant pre-trainer trains on them."""
    import lightning as L

    from fcbv.data.datamodule import DeformationPairDataset, GarmentDataModule
    from fcbv.models.features import FeaturePretrainer

    drawn: list[tuple[int, int, int]] = []
    original = DeformationPairDataset._states

    def recording(self, rng, count_a, count_b, cross):
        a, b = original(self, rng, count_a, count_b, cross)
        if self.deformation_level is not None:  # training pairs only
            drawn.append((self.epoch, a, b))
        return a, b

    monkeypatch.setattr(DeformationPairDataset, "_states", recording)
    data = GarmentDataModule([str(pool.root)], mode="deformations", pairs_per_epoch=24, batch_size=8, augment=None,
                             sim=pool.env.config, deformation_level=(1, 2), deformation_level_epochs=1)
    model = FeaturePretrainer(network=tiny_network(), anchors=16, negatives=8, match_tolerance=0.06)
    trainer = L.Trainer(max_epochs=2, accelerator="cpu", logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, limit_val_batches=1, reload_dataloaders_every_n_epochs=1)
    trainer.fit(model, datamodule=data)
    highest = {epoch: max(max(a, b) for e, a, b in drawn if e == epoch) for epoch in (0, 1)}
    assert highest == {0: 1, 1: 2}
