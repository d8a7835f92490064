"""Physics of the batched XPBD cloth simulator on coarse procedural tops (CPU)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from conftest import corner_vertex
from fcbv.sim.batch import GarmentBatch
from fcbv.sim.cloth import ClothSim, SimulationError, max_edge_strain, stretch_and_bend_pairs
from fcbv.sim.crumple import CrumpleConfig, crumple
from fcbv.sim.primitives import PrimitiveConfig

FPS = 60


def one_ring_pairs(sim: ClothSim) -> set[tuple[int, int]]:
    ns = sim.topology.num_stretch
    return {tuple(p) for p in np.sort(sim.topology.pairs[:ns], axis=1).tolist()}


def close_pair_share(sim: ClothSim, q: np.ndarray, ratio: float = 0.5) -> float:
    """Share of particles with a non-adjacent particle of the same garment closer than
    ``ratio`` x the contact distance (interpenetration of layers or folds)."""
    adjacent = one_ring_pairs(sim)
    bad = np.zeros(len(q), dtype=bool)
    for env in range(sim.num_envs):
        sl = sim.batch.env_slice(env)
        r = ratio * float(sim.topology.contact_distance[env])
        for i, j in cKDTree(q[sl]).query_pairs(r):
            i, j = i + sl.start, j + sl.start
            if (min(i, j), max(i, j)) not in adjacent:
                bad[i] = bad[j] = True
    return float(bad.mean())


@pytest.fixture(scope="module")
def tee(coarse_registry):
    return coarse_registry[0]


def test_flat_garment_dropped_comes_to_rest(tee) -> None:
    sim = ClothSim(GarmentBatch.from_garments([tee]))
    start = sim.rest_state()
    start[:, 2] += 0.10
    sim.reset(start)
    energy = []
    for _ in range(int(1.5 * FPS)):
        sim.step()
        energy.append(float(sim.kinetic_energy()[0]))
    sim.check()
    q = sim.positions()
    assert np.all(np.isfinite(q))
    thickness = sim.config.table_thickness
    gap = tee.layer_gap
    assert q[:, 2].min() >= thickness - 1e-3, "particles sank into the table"
    # two layers at rest: nothing higher than the front layer plus 1 cm of slack
    assert q[:, 2].max() <= thickness + gap + 0.01
    energy = np.array(energy)
    peak = energy.max()
    assert peak > 1e-3  # it did fall (m g h ~ 0.02 J for ~0.1 kg from 10 cm)
    assert energy[-1] < 1e-4 * peak
    # a flat drop lands where it fell: no sideways drift beyond 1 cm
    drift = np.linalg.norm(q[:, :2] - sim.rest_state()[:, :2], axis=1)
    assert drift.max() < 0.01
    # front layer still above the back layer (rest order kept)
    side = tee.side
    front, back = q[side == 1], q[side == -1]
    _, nearest = cKDTree(tee.vertices[side == 1, :2]).query(tee.vertices[side == -1, :2])
    assert np.all(front[nearest, 2] > back[:, 2])


def test_rest_state_has_no_close_pairs_and_metric_detects_squashing(tee) -> None:
    sim = ClothSim(GarmentBatch.from_garments([tee]))
    q = sim.rest_state()
    assert close_pair_share(sim, q) == 0.0
    squashed = q.copy()
    squashed[:, 2] = sim.config.table_thickness  # both layers in one plane
    assert close_pair_share(sim, squashed) > 0.3


def test_crumpled_layers_do_not_interpenetrate(coarse_registry) -> None:
    garments = [coarse_registry[i] for i in (0, 2, 5)]
    sim = ClothSim(GarmentBatch.from_garments(garments))
    rngs = [np.random.default_rng([s, 0]) for s in range(len(garments))]
    crumple(sim, rngs, CrumpleConfig(), PrimitiveConfig(grasp_radius=0.04))
    sim.check()
    q = sim.positions()
    assert np.all(np.isfinite(q))
    # tolerance: at most 1 % of particles have a non-adjacent neighbour closer than half the
    # contact distance (a pass-through of one layer would put whole patches there)
    assert close_pair_share(sim, q) <= 0.01
    assert q[:, 2].min() >= sim.config.table_thickness - 2e-3


def test_lifting_a_hem_corner_lifts_the_garment_and_release_drops_it(tee) -> None:
    sim = ClothSim(GarmentBatch.from_garments([tee]))
    q = sim.positions()
    corner = q[corner_vertex(tee, "left_hem")].copy()
    points = np.stack([corner, corner])[None]
    held = sim.grasp(points, np.array([[True, False]]), 0.03)
    assert held[0, 0] >= 1
    start = sim.gripper_positions
    peak_strain = 0.0
    for k in range(1, FPS + 1):  # 0.8 m in one second
        target = start.copy()
        target[0, 0, 2] = corner[2] + (0.8 - corner[2]) * k / FPS
        sim.step(target)
        peak_strain = max(peak_strain, float(max_edge_strain(sim)[0]))
    sim.simulate(0.5)
    q = sim.positions()
    assert (q[:, 2] > 0.05).mean() > 0.7
    assert np.median(q[:, 2]) > 0.3
    # hanging from one corner: edges stretch at most 1.5x (inextensible-ish cotton, tethers)
    assert peak_strain < 1.5
    assert float(max_edge_strain(sim)[0]) < 1.5
    sim.release()
    sim.simulate(1.5)
    q = sim.positions()
    # a pile of coarse cloth is thick (each fold adds >= one 4 cm contact distance)
    assert np.median(q[:, 2]) < 0.1
    # a pile of coarse cloth: every layer is >= one contact distance (4 cm here) thick, so the
    # pile tops out at a few layers; 0.25 m would mean part of it still floats
    assert q[:, 2].max() < 0.25
    assert sim.kinetic_energy()[0] < 1e-3


def test_batched_environments_evolve_independently(coarse_registry) -> None:
    a, b = coarse_registry[0], coarse_registry[2]

    def run(garments):
        sim = ClothSim(GarmentBatch.from_garments(garments))
        q = sim.rest_state()
        q[:, 2] += 0.05 + 0.3 * np.clip(q[:, 0], 0.0, None)  # tilted drop: folds and contacts
        sim.reset(q)
        for _ in range(20):
            sim.step()
        return sim.batch.split(sim.positions())

    together = run([a, b])
    alone_a, alone_b = run([a])[0], run([b])[0]
    assert np.abs(together[0] - alone_a).max() < 1e-5
    assert np.abs(together[1] - alone_b).max() < 1e-5
    assert np.abs(together[1] - ClothSim(GarmentBatch.from_garments([b])).rest_state()).max() > 0.02  # it did move


def test_max_speed_is_each_environments_fastest_particle(coarse_registry) -> None:
    sim = ClothSim(GarmentBatch.from_garments([coarse_registry[0], coarse_registry[2]]))
    q = sim.rest_state()
    q[sim.batch.env_slice(1), 2] += 0.2  # only the second garment falls
    sim.reset(q)
    for _ in range(5):
        sim.step()
    speed = np.linalg.norm(sim.velocities(), axis=1)
    expected = [speed[sim.batch.env_slice(b)].max() for b in range(sim.num_envs)]
    np.testing.assert_allclose(sim.max_speed(), expected, rtol=1e-6, atol=1e-9)
    assert sim.max_speed()[1] > 0.5 > sim.max_speed()[0]  # falling for 5 frames against lying still


def test_nan_makes_check_raise_naming_the_garment(coarse_registry) -> None:
    garments = [coarse_registry[0], coarse_registry[2]]
    sim = ClothSim(GarmentBatch.from_garments(garments))
    sim.check()  # a fresh state is fine
    q = sim.positions()
    q[sim.batch.env_slice(1).start + 3] = np.nan
    sim.reset(q)
    with pytest.raises(SimulationError) as info:
        sim.check()
    assert garments[1].name in str(info.value)
    assert garments[0].name not in str(info.value)


def test_stretch_and_bend_pairs_of_two_triangles() -> None:
    # 0 --- 1
    # |  /  |
    # 2 --- 3     triangles (0, 2, 1) and (1, 2, 3) share edge 1-2
    faces = np.array([[0, 2, 1], [1, 2, 3]])
    edges, bend = stretch_and_bend_pairs(faces)
    assert edges.tolist() == [[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]]
    assert bend.tolist() == [[0, 3]]
    edges, bend = stretch_and_bend_pairs(faces[:1])
    assert edges.tolist() == [[0, 1], [0, 2], [1, 2]] and bend.shape == (0, 2)
