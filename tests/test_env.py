"""GarmentEnv: coverage of flat and crumpled starts, reproducibility, primitives, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import corner_vertex
from fcbv.sim.camera import CameraConfig
from fcbv.sim.env import Action, GarmentEnv, SimConfig

TRAIN_IDS = [0, 1, 2, 5, 7, 14, 21, 28, 35, 42, 49, 56, 63, 70, 77, 84, 91, 98, 105, 112]


@pytest.fixture(scope="module")
def env(coarse_config) -> GarmentEnv:
    return GarmentEnv(coarse_config)


@pytest.fixture(scope="module")
def fine_env() -> GarmentEnv:
    """Default 2 cm mesh: the coarse 5 cm mesh is too stiff against folding to keep a fold or
    a crumple (its folds spring back flat), so tests that need folds pay for this one."""
    return GarmentEnv(SimConfig(camera=CameraConfig(num_points=2000)))


def pixel_of(env: GarmentEnv, point: np.ndarray) -> tuple[float, float]:
    return tuple(env.camera.project(point[None])[0].tolist())


def vertex_pixel(env: GarmentEnv, env_index: int, vertex: int) -> tuple[float, float]:
    q = env.sim.positions()[env.batch.env_slice(env_index)]
    return pixel_of(env, q[vertex])


def test_flat_garment_has_full_coverage(env) -> None:
    env.reset([0, 2, 450], seed=0, crumpled=False)
    assert np.all(env.coverage >= 0.95)


@pytest.mark.slow
def test_crumpled_coverage_is_well_below_80_percent(fine_env) -> None:
    # default resolution (fine_env): the same crumple leaves the coarse mesh at ~0.9 coverage
    env = fine_env
    env.reset(TRAIN_IDS, seed=list(range(20)))
    c = env.coverage
    assert 0.3 <= c.mean() <= 0.65, c
    assert c.std() > 0.02  # seeds give different starts


def test_reset_is_reproducible(env) -> None:
    obs = env.reset([0, 0, 0], seed=[3, 3, 4])
    q = env.batch.split(env.sim.positions())
    assert np.array_equal(q[0], q[1])
    # the camera casts each environment at its own offset: float32 round-off only
    np.testing.assert_allclose(obs[0].points, obs[1].points, atol=1e-5)
    assert np.abs(q[0] - q[2]).max() > 0.01
    obs_again = env.reset([0, 0, 0], seed=[3, 3, 4])
    assert np.array_equal(env.batch.split(env.sim.positions())[0], q[0])
    assert np.array_equal(obs_again[0].points, obs[0].points)
    assert np.array_equal(obs_again[0].rgb, obs[0].rgb)


def test_pick_place_corner_onto_centre_folds(fine_env) -> None:
    env = fine_env
    env.reset(0, crumpled=False)
    garment = env.batch.garments[0]
    corner = vertex_pixel(env, 0, corner_vertex(garment, "left_hem"))
    centre = pixel_of(env, env.sim.positions().mean(axis=0))
    before = float(env.coverage[0])
    _, reward, after, info = env.step(Action("pick_place", corner, centre))
    assert info["grasped"][0] >= 1
    assert after < before - 0.05
    assert reward == 0.0


def test_drag_moves_garment_along_drag_direction(env) -> None:
    env.reset(0, crumpled=False)
    garment = env.batch.garments[0]
    q0 = env.sim.positions()
    left, right = corner_vertex(garment, "left_hem"), corner_vertex(garment, "right_hem")
    direction = 0.5 * (q0[left] + q0[right]) - q0.mean(axis=0)
    direction[2] = 0.0
    direction /= np.linalg.norm(direction)
    _, _, after, info = env.step(Action("drag", vertex_pixel(env, 0, left), vertex_pixel(env, 0, right)))
    assert min(info["grasped"]) >= 1
    shift = env.sim.positions().mean(axis=0) - q0.mean(axis=0)
    drag = env.config.primitives.drag.distance
    assert shift @ direction > 0.5 * drag  # the garment follows the drag (0.2 m)
    assert abs(shift @ np.cross([0.0, 0.0, 1.0], direction)) < 0.3 * drag
    assert after > 0.85  # dragging a flat garment by its hem keeps it spread


@pytest.mark.slow
def test_fling_raises_coverage_from_crumpled_states(fine_env) -> None:
    env = fine_env
    ids, seeds = [0, 2, 5, 7], [0, 1, 2, 3]
    env.reset(ids, seed=seeds)
    before = env.coverage.copy()
    q = env.sim.positions()
    actions = []
    for b in range(len(ids)):
        sl, garment = env.batch.env_slice(b), env.batch.garments[b]
        # the highest vertex of each shoulder label: the one a camera would see on top
        picks = [garment.labels[n][np.argmax(q[sl][garment.labels[n], 2])] for n in ("left_shoulder", "right_shoulder")]
        actions.append(Action("fling", vertex_pixel(env, b, picks[0]), vertex_pixel(env, b, picks[1])))
    _, rewards, after, _ = env.step(actions)
    assert after.mean() > before.mean() + 0.1, (before, after)
    assert np.all(np.isfinite(env.sim.positions()))


def test_done_does_nothing(env) -> None:
    env.reset([0, 2], seed=[1, 2])
    q = env.sim.positions()
    obs, rewards, cov, infos = env.step([Action("done"), Action("done")])
    assert np.array_equal(env.sim.positions(), q)
    assert np.all(rewards == 0.0)
    assert all(i["done"] for i in infos) and env.done.all()
    # a done environment ignores later actions
    env.step([Action("drag", (96, 96), (100, 96)), Action("done")])
    assert np.array_equal(env.sim.positions(), q)


def test_bad_input_is_rejected_clearly(env, coarse_config) -> None:
    with pytest.raises(RuntimeError, match="reset"):
        GarmentEnv(coarse_config).step(Action("fling", (10, 10), (20, 20)))
    with pytest.raises(ValueError) as info:
        Action("jump", (10, 10), (20, 20))
    assert "jump" in str(info.value) and "fling" in str(info.value) and "pick_place" in str(info.value)
    env.reset([0, 2], seed=0, crumpled=False)
    with pytest.raises(ValueError, match=r"500"):
        env.step([Action("fling", (500, 10), (20, 20)), Action("done")])
    with pytest.raises(ValueError, match="one action per environment"):
        env.step([Action("done")])


def test_an_environment_does_not_depend_on_its_batch(env) -> None:
    # each environment settles and is frozen on its own clock, so garment 0 with seed 3 ends in
    # the same state alone and beside another garment whose actions take longer
    env.reset([0], seed=[3])
    alone_start = env.sim.positions()
    drag = Action("drag", vertex_pixel(env, 0, corner_vertex(env.batch.garments[0], "left_hem")),
                  vertex_pixel(env, 0, corner_vertex(env.batch.garments[0], "right_hem")))
    env.step(drag)
    alone_end = env.sim.positions()
    env.reset([0, 5], seed=[3, 4])
    np.testing.assert_array_equal(env.sim.positions()[env.batch.env_slice(0)], alone_start)
    g5 = env.batch.garments[1]
    fling = Action("fling", vertex_pixel(env, 1, corner_vertex(g5, "left_shoulder")),
                   vertex_pixel(env, 1, corner_vertex(g5, "right_shoulder")))
    env.step([drag, fling])
    np.testing.assert_allclose(env.sim.positions()[env.batch.env_slice(0)], alone_end, atol=1e-6)


def test_a_loaded_mesh_works_like_a_generated_garment(env, coarse_config, tmp_path) -> None:
    """A user's mesh (here a generated top written as a CLOTH3D-like .obj: x lateral, y up, z
    front-back, in centimetres) goes through
    the loader, the simulator, the camera and coverage with its own flat reference area."""
    from fcbv.sim.garments import load_garment
    from fcbv.sim.scripted import ScriptedPolicy

    source = env.registry[3]
    mesh = source.to_trimesh()
    mesh.vertices = mesh.vertices * 100.0  # our frame is CLOTH3D's (y hem -> collar); metres -> cm
    path = tmp_path / "my_top.obj"
    mesh.export(path)
    garment = load_garment(path, coarse_config.garments, up_axis="y")
    obs = env.reset(garment, seed=0, crumpled=False)
    assert env.coverage[0] == pytest.approx(1.0, abs=0.05)
    obs = env.reset(garment, seed=0)
    before = float(env.coverage[0])
    assert before < 0.9
    assert obs.points.shape == (coarse_config.camera.num_points, 3)
    _, reward, coverage, info = env.step(ScriptedPolicy().act(obs))
    assert np.isfinite(coverage) and coverage != pytest.approx(before, abs=1e-3)  # the action moved the loaded mesh
    assert reward == pytest.approx(max(np.tanh(coarse_config.coverage.reward_alpha * (coverage - before)), 0.0))
    assert info["garment"] == garment.name


def test_a_grasp_off_the_garment_does_nothing(env) -> None:
    env.reset([0], seed=[2])
    q = env.sim.positions()
    obs = env.observe()[0]
    assert not obs.mask[:5, :5].any()  # the image corner shows the table
    _, reward, coverage, info = env.step(Action("fling", (2.5, 2.5), (4.5, 2.5)))
    assert info["grasped"] == [0, 0] and info["grasp_hit"] == [False, False]
    points = np.asarray(info["grasp_points"])  # missed rays: the table points, 1 cm per pixel
    assert points.shape == (2, 3) and np.allclose(points[:, 2], 0.0, atol=1e-5)
    assert np.linalg.norm(points[0] - points[1]) == pytest.approx(0.02, abs=1e-3)
    assert np.allclose(info["place_point"], points[1], atol=1e-5)  # p2's table point
    assert reward == 0.0
    np.testing.assert_array_equal(env.sim.positions(), q)  # nothing was held: nothing moved


def test_a_reset_from_read_positions_is_the_crumpled_start(coarse_config) -> None:
    """Positions read right after a crumpled reset are its whole state: a fresh environment
    reset from them observes the same cloud and coverage, without crumpling."""
    env = GarmentEnv(coarse_config)
    crumpled = env.reset([0, 1], seed=[3, 4])
    positions = env.garment_positions()
    assert [p.shape for p in positions] == [(len(g.vertices), 3) for g in env.batch.garments]
    again = GarmentEnv(coarse_config)
    restored = again.reset([0, 1], seed=[3, 4], positions=positions)
    for a, b in zip(crumpled, restored):
        np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(env.coverage, again.coverage)
    flat = GarmentEnv(coarse_config)
    flat.reset([0, 1], crumpled=False)
    assert (flat.coverage > again.coverage + 0.05).all()  # the restored starts are crumpled, not flat
    with pytest.raises(ValueError, match=r"positions\[1\] must have shape"):
        again.reset([0, 1], seed=[3, 4], positions=[positions[0], positions[1][:-1]])
    with pytest.raises(ValueError, match="got 2 garments but 1 position arrays"):
        again.reset([0, 1], seed=[3, 4], positions=positions[:1])


def test_a_frame_hook_sees_every_frame_and_leaves_the_episode_as_it_was(coarse_config) -> None:
    """``step(on_frame=...)`` runs after each simulated frame with the environment, whose
    :meth:`GarmentEnv.render` then shows the cloth moving; rendering draws nothing from the
    episode's generators, so the outcome is that of a step without the hook."""
    plain, hooked = GarmentEnv(coarse_config), GarmentEnv(coarse_config)
    for env in (plain, hooked):
        env.reset([1], seed=[2])
    q = plain.sim.positions()
    a, b = (pixel_of(plain, q[corner_vertex(plain.batch.garments[0], name)]) for name in ("left_shoulder", "right_shoulder"))
    action = Action("fling", a, b)
    frames = []
    obs, reward, coverage, info = plain.step(action)
    obs_h, reward_h, coverage_h, info_h = hooked.step(action, on_frame=lambda env: frames.append(env.render().rgb[0]))
    assert coverage_h == coverage and reward_h == reward
    np.testing.assert_array_equal(obs_h.points, obs.points)
    assert len(frames) > 20 and frames[0].shape == obs.rgb.shape
    assert np.abs(frames[len(frames) // 2].astype(int) - frames[-1]).mean() > 1  # mid-fling differs from the settled end


def spy_grasps(env: GarmentEnv, monkeypatch) -> list:
    """Record, at every grasp of the simulator, the positions of the particles each gripper of
    environment 0 holds then: one ``[arm 0, arm 1]`` pair of ``(n, 3)`` arrays per grasp."""
    held, real = [], env.sim.grasp

    def grasp(*args, **kwargs):
        counts = real(*args, **kwargs)
        q = env.sim.positions()[env.batch.env_slice(0)]
        held.append([q[env.sim.held_indices(0, arm)] for arm in (0, 1)])
        return counts

    monkeypatch.setattr(env.sim, "grasp", grasp)
    return held


def test_an_action_with_points_grasps_at_them_not_where_its_pixels_point(env, monkeypatch) -> None:
    env.reset([0], seed=[0], crumpled=False)
    garment, q = env.batch.garments[0], env.sim.positions()
    hems = [corner_vertex(garment, name) for name in ("left_hem", "right_hem")]
    shoulders = [corner_vertex(garment, name) for name in ("left_shoulder", "right_shoulder")]
    pixels = [pixel_of(env, q[v]) for v in hems]  # the pixels show the hem corners
    points = q[shoulders]  # the points are the shoulders
    held = spy_grasps(env, monkeypatch)
    _, _, _, info = env.step(Action("drag", *pixels, points=points))
    radius = env.config.primitives.grasp_radius
    assert len(held) == 1 and all(len(h) for h in held[0])
    for arm in (0, 1):
        assert np.linalg.norm(held[0][arm] - points[arm], axis=1).max() <= radius + 1e-6  # at the given point
        assert np.linalg.norm(held[0][arm] - q[hems[arm]], axis=1).min() > 0.2  # far from its pixel's hem corner
    np.testing.assert_array_equal(info["grasp_points"], points)
    assert info["grasp_hit"] == [True, True] and info["action"]["points"] == points.tolist()
    assert Action(**info["action"]) == Action("drag", *pixels, points=points)
    # the same pixels without points grasp at the hems
    env.reset([0], seed=[0], crumpled=False)
    held.clear()
    _, _, _, info = env.step(Action("drag", *pixels))
    for arm in (0, 1):
        assert np.linalg.norm(held[0][arm] - q[hems[arm]], axis=1).max() <= radius + 1e-6
    assert "points" not in info["action"]


def test_a_pick_place_with_points_picks_there_and_places_at_its_table_target(env, monkeypatch) -> None:
    env.reset([0], seed=[0], crumpled=False)
    garment, q = env.batch.garments[0], env.sim.positions()
    corner = corner_vertex(garment, "left_hem")
    target = q[corner] + np.array([-0.15, -0.1, 0.3], np.float32)  # its z is not used: placed on the table
    held = spy_grasps(env, monkeypatch)
    # both pixels show bare table (the image corner): without points this grasps nothing
    _, _, _, info = env.step(Action("pick_place", (2.5, 2.5), (4.5, 2.5), points=(q[corner], target)))
    assert info["grasped"][0] > 0 and info["grasp_hit"] == [True, False]
    assert np.linalg.norm(held[0][0] - q[corner], axis=1).max() <= env.config.primitives.grasp_radius + 1e-6
    np.testing.assert_allclose(info["place_point"], [target[0], target[1], 0.0], atol=1e-7)
    moved = env.sim.positions()[corner]
    assert np.linalg.norm(moved[:2] - target[:2]) < 0.05 and moved[2] < 0.05  # laid down at the target
    # a pick point alone places at the table point under p2, as the pixels do
    env.reset([0], seed=[0], crumpled=False)
    place = pixel_of(env, target * np.array([1, 1, 0], np.float32))
    _, _, _, info = env.step(Action("pick_place", (2.5, 2.5), place, points=(q[corner], None)))
    np.testing.assert_allclose(info["place_point"], env.table_points(np.array([place]))[0])
    np.testing.assert_allclose(info["place_point"][:2], target[:2], atol=1e-5)


def test_an_observed_cloud_point_is_where_its_pixel_casts(env) -> None:
    """The points a policy reads off the cloud are the environment's ray casts of their pixels:
    exactly, alone; in a batch up to the float32 round-off of the shared mesh's offsets (which
    is why actions leave points out unless asked). Executed either way, alone, the step is the
    same to the bit."""
    obs = env.reset([1], seed=[2])[0]
    i = int(np.argmin(obs.points[:, 0]))
    j = int(np.argmax(obs.points[:, 0]))
    pixels = obs.pixels[[i, j]].astype(np.float64)
    cast, hit = env.raycast_each(pixels[None])
    assert hit.all()
    np.testing.assert_array_equal(cast[0], obs.points[[i, j]])
    ends = []
    for points in (None, obs.points[[i, j]]):
        env.reset([1], seed=[2])
        env.step(Action("drag", *obs.pixels[[i, j]], points=points))
        ends.append(env.sim.positions())
    np.testing.assert_array_equal(ends[0], ends[1])
    batch = env.reset([1, 1], seed=[2, 2])
    for b in (0, 1):
        pixels = np.stack([o.pixels[[i, j]] for o in batch]).astype(np.float64)
        cast, _ = env.raycast_each(pixels)
        np.testing.assert_allclose(cast[b], batch[b].points[[i, j]], atol=1e-5)


def test_the_ray_casting_scenes_are_built_once_per_state(coarse_config, monkeypatch) -> None:
    """One scene of the whole batch per state (the observation's, reused by the oracle's
    renders and casts) and one of each environment alone for the actions without points."""
    from fcbv.policy.oracle import Oracle
    from fcbv.sim.camera import renderer

    builds, real = [], renderer.build_env_scene

    def counting(batch, *args, **kwargs):
        builds.append(batch.num_envs)
        return real(batch, *args, **kwargs)

    monkeypatch.setattr(renderer, "build_env_scene", counting)
    env = GarmentEnv(coarse_config)
    env.reset([0, 2], seed=[1, 2], crumpled=False)
    assert builds == [2]  # the observation's
    Oracle(env).act()
    env.render()
    env.raycast(np.full((2, 3, 2), 96.0))
    assert builds == [2]  # the same state: the same scene
    q = env.sim.positions()
    g0, g1 = env.batch.garments
    hems0 = [pixel_of(env, q[env.batch.env_slice(0)][corner_vertex(g0, n)]) for n in ("left_hem", "right_hem")]
    hems1 = q[env.batch.env_slice(1)][[corner_vertex(g1, n) for n in ("left_hem", "right_hem")]]
    env.step([Action("drag", *hems0), Action("drag", (10, 10), (20, 10), points=hems1)])
    assert builds == [2, 1, 2]  # environment 0's rays alone, then the new state's observation
    pixels = np.full((2, 2, 2), 96.0)
    env.raycast_each(pixels)
    env.raycast_each(pixels)
    assert builds == [2, 1, 2, 1, 1]  # each environment alone, once in this state
    env.step([Action("done"), Action("done")])  # casts its pixels (no points) but nothing moves
    assert builds == [2, 1, 2, 1, 1]


def test_load_sim_config_reads_a_configs_sim_block_over_the_defaults(tmp_path) -> None:
    """The CPU table's evaluation config gives the settings the grasp and label-noise examples
    ran with (2.5 cm edges, 2,048 points, every other field the default); a whole-file config
    reads with ``block=None``; a missing file, a block that is no mapping and an unknown key are
    errors naming the file."""
    from dataclasses import replace
    from pathlib import Path

    from fcbv.sim.env import load_sim_config

    root = Path(__file__).parents[1] / "configs"
    default = SimConfig()
    expected = replace(default, garments=replace(default.garments, edge_length=0.025),
                       camera=replace(default.camera, num_points=2048))
    assert load_sim_config(root / "eval" / "cpu.yaml") == expected
    assert load_sim_config(root / "sim" / "demo.yaml", block=None).camera.num_points == 5000
    (tmp_path / "none.yaml").write_text("trials: 3\n")
    assert load_sim_config(tmp_path / "none.yaml") == default
    with pytest.raises(FileNotFoundError, match="missing.yaml"):
        load_sim_config(tmp_path / "missing.yaml")
    (tmp_path / "list.yaml").write_text("sim: [1, 2]\n")
    with pytest.raises(ValueError, match="list.yaml: 'sim' is not a mapping"):
        load_sim_config(tmp_path / "list.yaml")
    (tmp_path / "typo.yaml").write_text("sim:\n  camera: {num_pointz: 10}\n")
    with pytest.raises(ValueError, match="typo.yaml"):
        load_sim_config(tmp_path / "typo.yaml")
