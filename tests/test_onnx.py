"""ONNX export and the torch-free ONNX Runtime policy against the torch model."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from fcbv.models.fcbv_net import FCBVNet
from fcbv.models.ops import farthest_point_sample
from fcbv.policy.sampling import farthest_point_sample as numpy_fps
from fcbv.policy.select import PolicyConfig
from fakes import FAST, fake_batch, tiny_net, trained_checkpoint

N = 100  # points of the fake clouds


@pytest.fixture(scope="module")
def exported(features_file, tmp_path_factory):  # noqa: F811
    from fcbv.policy.export import export_onnx

    tmp = tmp_path_factory.mktemp("onnx")
    trained_checkpoint(features_file, tmp / "m.ckpt", steps=2, batch_size=2)
    out = export_onnx(tmp / "m.ckpt", tmp / "export", num_points=N)
    return tmp / "m.ckpt", out


def test_numpy_fps_equals_torch_fps() -> None:
    pos = torch.rand(3, 500, 3, generator=torch.Generator().manual_seed(3))
    assert np.array_equal(numpy_fps(pos.numpy(), 64), farthest_point_sample(pos, 64).numpy())


def test_onnx_outputs_match_torch_and_pick_the_same_action(exported) -> None:
    from fcbv.policy.onnx import OnnxBackend, onnx_policy
    from fcbv.policy.torch_backend import TorchBackend, torch_policy

    checkpoint, folder = exported
    batch = fake_batch(seed=7)
    args = [batch[k].numpy() for k in ("points", "colors", "pixels")]
    onnx_scores = OnnxBackend(folder).scores(*args)  # batch of 4: the batch axis is dynamic
    torch_scores = TorchBackend(FCBVNet.load_checkpoint(checkpoint)).scores(*args)
    for key in ("logits", "q", "descriptors"):
        assert np.abs(onnx_scores[key] - torch_scores[key]).max() <= 1e-4, key
    first, second = torch_scores["descriptors"][:, 0, :7].reshape(-1, 11), torch_scores["descriptors"][:, 1, :7].reshape(-1, 11)
    a = OnnxBackend(folder).pair_values(first, second)
    b = TorchBackend(FCBVNet.load_checkpoint(checkpoint)).pair_values(first, second)
    assert a.shape == (28,) and np.abs(a - b).max() <= 1e-4
    config = PolicyConfig(candidates=8)
    for i in range(4):
        obs = SimpleNamespace(points=args[0][i], colors=args[1][i], pixels=args[2][i])
        x, y = onnx_policy(folder, config).decide([obs])[0], torch_policy(checkpoint, config).decide([obs])[0]
        assert x["primitive"] == y["primitive"] and x["index"] == y["index"]


def test_torch_decisions_with_the_plan_score_as_the_model_sampling_itself(exported) -> None:
    """The torch back end draws FPS on the CPU by the model's plan (the default): the scores equal
    those of the model sampling inside its forward, bit for bit on a CPU."""
    from fcbv.policy.torch_backend import TorchBackend

    checkpoint, _ = exported
    batch = fake_batch(seed=11)
    args = [batch[k].numpy() for k in ("points", "colors", "pixels")]
    planned = TorchBackend(FCBVNet.load_checkpoint(checkpoint))
    itself = TorchBackend(FCBVNet.load_checkpoint(checkpoint), sampling_plans=False)
    assert planned.plan is not None and itself.plan is None
    a, b = planned.scores(*args), itself.scores(*args)
    for key in ("logits", "q", "descriptors"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


class ForcedPrimitive:
    """A back end's Q maps, descriptors and NN_Q with the primitive logits replaced."""

    def __init__(self, backend, primitive: int) -> None:
        self.backend, self.primitive = backend, primitive

    def scores(self, points, colors, pixels):
        out = dict(self.backend.scores(points, colors, pixels))
        out["logits"] = np.tile(np.eye(4, dtype=np.float32)[self.primitive] * 9.0, (len(points), 1))
        return out

    def pair_values(self, first, second):
        return self.backend.pair_values(first, second)


@pytest.mark.parametrize("sampling", ["spread", "topk"])
def test_onnx_and_torch_policies_share_the_selection_and_its_grasp_width(exported, sampling: str) -> None:
    from fcbv.policy.onnx import OnnxBackend
    from fcbv.policy.select import PRIMITIVE_NAMES, TWO_GRIPPER_PRIMITIVES, SelectingPolicy
    from fcbv.policy.torch_backend import TorchBackend

    checkpoint, folder = exported
    batch = fake_batch(seed=3)
    config = PolicyConfig(sampling=sampling, num_points=N)
    backends = {"onnx": OnnxBackend(folder), "torch": TorchBackend(FCBVNet.load_checkpoint(checkpoint))}
    for primitive in range(3):  # Fling, Drag, PickPlace
        for b in range(len(batch["points"])):
            obs = SimpleNamespace(**{k: batch[k][b].numpy() for k in ("points", "colors", "pixels")})
            x, y = (SelectingPolicy(ForcedPrimitive(backend, primitive), config).decide([obs])[0] for backend in backends.values())
            assert x["primitive"] == y["primitive"] == PRIMITIVE_NAMES[primitive] and x["index"] == y["index"]
            if x["primitive"] in TWO_GRIPPER_PRIMITIVES:
                assert x["index"][0] != x["index"][1]
                assert np.linalg.norm(np.subtract(x["p1_xyz"], x["p2_xyz"])) >= config.min_grasp_width


@pytest.mark.parametrize("variant", ["principal-frame F_feat", "global decoder level", "xyz in X_in", "coverage head"])
def test_model_variants_export_with_the_policy(features_file, framed_features_file, tmp_path: Path, variant: str) -> None:  # noqa: F811
    from fcbv.policy.export import export_onnx
    from fcbv.policy.onnx import OnnxBackend
    from fcbv.policy.torch_backend import TorchBackend

    if variant == "global decoder level":
        trained_checkpoint(features_file, tmp_path / "m.ckpt", steps=1, batch_size=2, net=tiny_net(global_level=True))
    elif variant == "xyz in X_in":
        net = tiny_net(feature_dim=16 + 3)
        net.input_xyz = True
        trained_checkpoint(features_file, tmp_path / "m.ckpt", steps=1, batch_size=2, net=net)
    elif variant == "coverage head":
        net = tiny_net()
        net.coverage_mlp = [16]
        trained_checkpoint(features_file, tmp_path / "m.ckpt", steps=1, batch_size=2, net=net, lambda_coverage=1.0)
    else:
        trained_checkpoint(framed_features_file, tmp_path / "m.ckpt", steps=1, batch_size=2)
    folder = export_onnx(tmp_path / "m.ckpt", tmp_path / "export", num_points=N)
    batch = fake_batch(seed=7)
    args = [batch[k].numpy() for k in ("points", "colors", "pixels")]
    onnx_scores = OnnxBackend(folder).scores(*args)
    torch_scores = TorchBackend(FCBVNet.load_checkpoint(tmp_path / "m.ckpt")).scores(*args)
    assert onnx_scores.keys() == torch_scores.keys() == ({"logits", "q", "descriptors"} | ({"coverage"} if variant == "coverage head" else set()))
    for key in torch_scores:
        assert np.abs(onnx_scores[key] - torch_scores[key]).max() <= 1e-4, key


def test_the_onnx_policy_acts_without_torch_or_the_simulator(exported) -> None:
    """A robot computer runs the export with numpy and ONNX Runtime only: no torch, no Warp, no
    mesh libraries, none of the simulator's modules, from loading to the returned action."""
    _, folder = exported
    code = (
        "import sys, numpy as np\n"
        "from types import SimpleNamespace\n"
        "from fcbv.policy.onnx import onnx_policy\n"
        "rng = np.random.default_rng(0)\n"
        f"p = rng.random(({N}, 3), dtype=np.float32) * 0.5\n"
        "obs = SimpleNamespace(points=p, colors=p, pixels=(p[:, :2] * 64).astype(np.float32))\n"
        f"action = onnx_policy({str(folder)!r}).act(obs)\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
        "heavy = sorted(m for m in ('warp', 'trimesh', 'shapely', 'fcbv.sim', 'fcbv.data.collect') if m in sys.modules)\n"
        "assert not heavy, f'imported {heavy}'\n"
        "print(action.primitive.value, *action.p1, *action.p2)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]
    # the same action as this process's policy (which has torch loaded) on the same cloud
    from fcbv.policy.onnx import onnx_policy

    p = np.random.default_rng(0).random((N, 3), dtype=np.float32) * 0.5
    here = onnx_policy(folder).act(SimpleNamespace(points=p, colors=p, pixels=(p[:, :2] * 64).astype(np.float32)))
    name, *pixels = result.stdout.split()
    assert name == here.primitive.value and np.allclose([float(v) for v in pixels], [*here.p1, *here.p2])


def test_bad_export_folders_are_clear_errors(exported, tmp_path: Path) -> None:
    from fcbv.policy.onnx import OnnxBackend

    with pytest.raises(FileNotFoundError, match="not an fcbv ONNX export"):
        OnnxBackend(tmp_path)
    _, folder = exported
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "policy.json").write_text((folder / "policy.json").read_text())
    (bad / "scores.onnx").write_bytes(b"not a graph")
    (bad / "pair_value.onnx").write_bytes((folder / "pair_value.onnx").read_bytes())
    with pytest.raises(ValueError, match="scores.onnx: not a valid ONNX graph"):
        OnnxBackend(bad)
    import json

    spec = json.loads((folder / "policy.json").read_text())
    del spec["decoder_samples"]
    (bad / "policy.json").write_text(json.dumps(spec))
    with pytest.raises(ValueError, match="policy.json: lacks decoder_samples"):
        OnnxBackend(bad)
    (bad / "policy.json").write_text("{not json")
    with pytest.raises(ValueError, match="policy.json: not valid JSON"):
        OnnxBackend(bad)


def test_infer_prints_the_action_and_rejects_bad_clouds(exported, tmp_path: Path, capsys) -> None:
    import json

    from fcbv.cli import main

    _, folder = exported
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(-0.25, 0.25, (150, 2)), rng.uniform(0, 0.05, 150)]).astype(np.float32)
    np.savez(tmp_path / "cloud.npz", points=points)
    with pytest.warns(UserWarning, match="resampled from 150 to 100 points"):
        assert main(["infer", str(tmp_path / "cloud.npz"), "--model", str(folder)]) == 0
    decision = json.loads(capsys.readouterr().out)
    assert decision["primitive"] in ("fling", "drag", "pick_place", "done") and len(decision["probabilities"]) == 4
    if decision["primitive"] != "done":
        assert any(np.allclose(decision["p1_xyz"], p) for p in points)
    with pytest.warns(UserWarning, match="resampled"):  # --plot: the same decision, and its figure
        assert main(["infer", str(tmp_path / "cloud.npz"), "--model", str(folder), "--plot", str(tmp_path / "d.png")]) == 0
    assert json.loads(capsys.readouterr().out) == decision
    from PIL import Image

    with Image.open(tmp_path / "d.png") as figure:
        panels = 1 if decision["primitive"] == "done" else 2
        assert figure.size == (panels * 192, 192)
    bad = {"nan.npz": np.where(np.arange(150)[:, None] == 3, np.nan, points), "empty.npz": np.zeros((0, 3)), "flat.npz": points[:, :2],
           "far.npz": points + np.array([100.0, 0.0, 0.0], np.float32), "same.npz": np.tile(points[:1], (150, 1)),
           "millimetres.npz": points * 1000.0, "edge.npz": points + np.array([0.9, 0.0, 0.0], np.float32)}
    messages = {"nan.npz": "NaN or infinite", "empty.npz": "at least 64 are needed", "flat.npz": r"must be \(N, 3\)",
                "far.npz": r"far.npz: \d+ % of the points project outside the camera's 192x192 image; fcbv infer takes points in metres",
                "same.npz": r"the points span 0 m across the table; a garment spans 0.1-3 m",
                "millimetres.npz": r"points lie at or above the camera \(z >= 2 m\).*millimetres",
                "edge.npz": r"edge.npz: \d+ % of the points project outside"}
    import re

    for name, array in bad.items():
        np.savez(tmp_path / name, points=array)
        assert main(["infer", str(tmp_path / name), "--model", str(folder)]) == 2
        assert re.search(messages[name], capsys.readouterr().err), name
    (tmp_path / "garbage.npz").write_bytes(b"not a zip archive")
    np.savez(tmp_path / "strings.npz", points=np.array([["a", "b", "c"]] * 80))
    for name, message in (("garbage.npz", "garbage.npz: not a readable .npz archive of arrays"),
                          ("strings.npz", "'points' and 'colors' must be numeric arrays")):
        assert main(["infer", str(tmp_path / name), "--model", str(folder)]) == 2
        assert message in capsys.readouterr().err, name
    with open(tmp_path / "CLOUD.NPZ", "wb") as f:  # suffixes in any case (np.savez would append .npz to a path)
        np.savez(f, points=points)
    with pytest.warns(UserWarning, match="resampled"):
        assert main(["infer", str(tmp_path / "CLOUD.NPZ"), "--model", str(folder)]) == 0
    capsys.readouterr()
    assert main(["infer", str(tmp_path / "cloud.npz"), "--model", "no-such-model"]) == 2


def test_demo_runs_the_onnx_policy_without_torch(exported, tmp_path: Path) -> None:
    """``fcbv demo`` on an export folder at tiny scale (coarse garment, 300 observed points
    resampled to the graphs' 100, 2 actions): coverage per step, the strip and the GIF, in a
    process where torch, Lightning, PyG and the other training extras cannot be imported."""
    import json

    from PIL import Image

    _, folder = exported
    out = tmp_path / "demo"
    code = (
        "import sys\n"
        "from fcbv.cli import TRAIN_MODULES, main\n"
        "sys.modules.update(dict.fromkeys(TRAIN_MODULES))  # as an install without the train extra\n"
        f"rc = main(['demo', '--model', {str(folder)!r}, '--max_actions', '2', '--out', {str(out)!r}, *{FAST!r}])\n"
        "assert rc == 0, rc\n"
        "assert all(sys.modules[m] is None for m in TRAIN_MODULES), 'a training module was loaded'\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]
    assert "step 0  crumpled" in result.stdout and "ONNX Runtime" in result.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["policy"] == str(folder) and 2 <= len(summary["steps"]) <= 3
    assert all(0.0 <= s["coverage"] <= 1.0 for s in summary["steps"])
    with Image.open(out / "strip.png") as strip, Image.open(out / "demo.gif") as gif:
        # the observations over each decision's Q map; the rollout moving between the decisions
        assert strip.size[1] == 2 * 64 and gif.n_frames > len(summary["steps"])
        top, bottom = np.asarray(strip.convert("RGB"))[:64, :64], np.asarray(strip.convert("RGB"))[64:, :64]
        assert np.abs(top.astype(int) - bottom).mean() > 10


def test_an_export_selects_as_its_model_was_evaluated(exported, tmp_path: Path) -> None:
    """Selection settings given to the export are kept in policy.json and used unless a config
    is passed; bad ones are refused before anything is written."""
    from fcbv.policy.export import export_onnx
    from fcbv.policy.onnx import onnx_policy

    checkpoint, plain = exported
    assert onnx_policy(plain).config.min_grasp_width == PolicyConfig().min_grasp_width
    folder = export_onnx(checkpoint, tmp_path / "wide", num_points=N, selection={"min_grasp_width": 0.4, "candidates": 8, "num_points": 5})
    recorded = onnx_policy(folder).config
    assert (recorded.min_grasp_width, recorded.candidates, recorded.num_points) == (0.4, 8, N)
    assert onnx_policy(folder, PolicyConfig(min_grasp_width=0.2)).config.min_grasp_width == 0.2
    for bad, message in (({"min_grasp_width": -1.0}, "min_grasp_width must be >= 0"), ({"widest": True}, "selection: .*widest")):
        with pytest.raises(ValueError, match=message):
            export_onnx(checkpoint, tmp_path / "bad", num_points=N, selection=bad)
        assert not (tmp_path / "bad").exists()


def test_an_export_is_written_whole_with_ordinary_permissions(exported) -> None:
    """No temporary files are left in the folder and the graphs get a plain open()'s mode (not
    mkstemp's 0600), so a shared install can read them."""
    from fcbv.io import ordinary_file_mode

    _, folder = exported
    assert sorted(p.name for p in folder.iterdir()) == ["pair_value.onnx", "policy.json", "scores.onnx"]
    for name in ("scores.onnx", "pair_value.onnx", "policy.json"):
        assert (folder / name).stat().st_mode & 0o777 == ordinary_file_mode(), name


def test_infer_on_a_depth_view_acts_on_its_overhead_observation_and_answers_in_the_cameras_frame(exported, coarse_config, tmp_path, capsys) -> None:
    """``fcbv infer view.npz`` (a depth image from a camera beside the table, its K and pose):
    the action is the one for the observation the policy's overhead camera would make of the
    garment the view shows (``view_observation``, as many points as that camera draws, so no
    resampling warning), and its points come back in the camera's frame and as pixels of its
    image, where the depth image sees the garment."""
    import json

    from fcbv.cli import main
    from fcbv.policy.depth import make_depth_view, view_observation
    from fcbv.policy.onnx import onnx_policy
    from fcbv.sim.camera import Camera, CameraConfig
    from fcbv.sim.env import GarmentEnv

    _, folder = exported
    env = GarmentEnv(coarse_config)
    env.reset([2], seed=[5])
    camera = Camera(CameraConfig(image_size=160, fov_deg=50.0, position=(0.9, -0.7, 1.2)))
    images = camera.render(env.batch, env.sim.particle_q)
    K = camera.K.copy()
    K[:2, 2] -= 0.5  # OpenCV: a pixel's centre at its integer coordinates
    np.savez(tmp_path / "view.npz", depth=images.depth[0], K=K, table_from_camera=camera.world_from_camera_pose, rgb=images.rgb[0])
    assert main(["infer", str(tmp_path / "view.npz"), "--model", str(folder)]) == 0
    from_view = json.loads(capsys.readouterr().out)
    policy = onnx_policy(folder)
    overhead = Camera(CameraConfig(**policy.backend.spec.get("camera", {})))
    view = make_depth_view(images.depth[0], K, camera.world_from_camera_pose, images.rgb[0])
    expected = policy.decide([view_observation(view, overhead, np.random.default_rng(0))])[0]
    assert from_view["schema"] == 1 and from_view["primitive"] == expected["primitive"]
    assert all(np.allclose(from_view[k], expected[k]) for k in ("p1", "p2", "p1_xyz", "p2_xyz") if expected[k] is not None)
    if from_view["primitive"] == "done":
        assert from_view["camera"] == {}
        return
    for key in ("p1", "p2"):
        if from_view["primitive"] == "pick_place" and key == "p2":
            continue  # a place is a table point, not a depth pixel
        u, v = from_view["camera"][f"{key}_pixel"]
        xyz = np.array(from_view["camera"][f"{key}_xyz"])
        assert abs(images.depth[0][round(v), round(u)] - xyz[2]) < 0.01  # on the garment the depth image sees there


def test_model_version_picks_one_of_a_zoo_names_versions(exported, tmp_path: Path, monkeypatch, capsys) -> None:
    """``fcbv infer`` (and ``fcbv demo``, through the same lookup) ``--model_version`` picks one of
    a zoo name's versions side by side; it is refused for an export folder, and an unknown
    version is named."""
    import json

    from fcbv.cli import main, parse_subcommand

    assert parse_subcommand("demo", ["--model", "fcbv-cpu", "--model_version", "5"]).model_version == "5"

    monkeypatch.setenv("FCBV_HOME", str(tmp_path / "cache"))
    _, folder = exported
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(-0.25, 0.25, (150, 2)), rng.uniform(0, 0.05, 150)]).astype(np.float32)
    np.savez(tmp_path / "cloud.npz", points=points)
    with pytest.warns(UserWarning, match="resampled"):
        assert main(["infer", str(tmp_path / "cloud.npz"), "--model", "fcbv-cpu", "--model_version", "5"]) == 0
    assert json.loads(capsys.readouterr().out)["schema"] == 1
    assert (tmp_path / "cache" / "models" / "fcbv-cpu" / "5" / "scores.onnx").is_file()
    assert main(["infer", str(tmp_path / "cloud.npz"), "--model", str(folder), "--model_version", "5"]) == 2
    assert "is an export folder, not a zoo name" in capsys.readouterr().err
    assert main(["infer", str(tmp_path / "cloud.npz"), "--model", "fcbv-cpu", "--model_version", "99"]) == 2
    assert "99" in capsys.readouterr().err
