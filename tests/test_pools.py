"""Deformation pools: stored states, rendering on load, and point-to-point correspondence."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
import pytest

from conftest import coarse_sim_config
from fcbv.data.pools import DeformationPool, PoolConfig, build_pools, match_by_canonical
from fcbv.sim.camera import CameraConfig
from fcbv.sim.env import GarmentEnv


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


def test_data_pools_command(tmp_path: Path, capsys) -> None:
    from fcbv.cli import main

    config = tmp_path / "pools.yaml"
    config.write_text(
        f"out: {tmp_path / 'pool'}\nsplit: unseen\ngarments: 1\nstates: 2\nrandom_actions: 0\n"
        "sim:\n  garments:\n    edge_length: 0.05\n  camera:\n    num_points: 300\n"
    )
    assert main(["data", "pools", "--config", str(config)]) == 0
    assert "1 garments, 2 states each" in capsys.readouterr().out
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
