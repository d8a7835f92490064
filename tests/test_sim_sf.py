"""Sim-SF: shapes, gradients, every loss term against FCBV-Net's functions, the YAML config, the
checkpoint, the image policy and a one-trial evaluation."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import lightning as L
import numpy as np
import pytest
import torch
import torch.nn.functional as F

from fcbv.data.datamodule import HEADS
from fcbv.models.fcbv_net import PRIMITIVES, FCBVNet, class_loss, heatmap_bce, pair_batch, value_loss
from fcbv.models.sim_sf import SimSF, SimSFConfig, pixel_centres
from fcbv.policy.select import ImageSelectingPolicy, PolicyConfig
from fakes import camera_consistent_transitions, tiny_sim_sf_net

SIZE = 64  # image side in these tests (a multiple of the encoder's stride 32)



def fake_batch(count: int = 4, size: int = SIZE, seed: int = 0) -> dict[str, torch.Tensor]:
    """Fling (annotated, r 0.5), PickPlace (self-supervised, r 0.8), Done (annotated), Drag
    (self-supervised, r 0.4); the garment is a centred square, the action pixels lie on it."""
    g = torch.Generator().manual_seed(seed)
    mask = torch.zeros(count, 1, size, size)
    lo, hi = size // 4, 3 * size // 4
    mask[..., lo:hi, lo:hi] = 1.0
    depth = torch.full((count, 1, size, size), 2.0) - 0.05 * torch.rand(count, 1, size, size, generator=g) * mask
    valid = torch.zeros(count, len(HEADS), dtype=torch.bool)
    valid[0, 0], valid[1, 1:3], valid[3, 3] = True, True, True
    p1 = torch.tensor([[lo + 2.3, lo + 3.6]]).repeat(count, 1)
    p2 = torch.tensor([[hi - 4.5, hi - 2.5]]).repeat(count, 1)
    return {
        "rgb": torch.rand(count, 3, size, size, generator=g), "depth": depth, "mask": mask,
        "primitive": torch.tensor([0, 2, 3, 1][:count]), "p1": p1, "p2": p2,
        "reward": torch.tensor([0.5, 0.8, 0.0, 0.4][:count]), "annotated": torch.tensor([True, False, True, False][:count]),
        "heatmaps": torch.rand(count, len(HEADS), size, size, generator=g) * 0.5, "heatmap_valid": valid,
    }


def save_checkpoint(model: SimSF, path: Path, steps: int = 1) -> Path:
    """``model`` trained ``steps`` steps on the fake batch and saved as a Lightning checkpoint."""
    trainer = L.Trainer(max_steps=steps, accelerator="cpu", logger=False, enable_checkpointing=False,
                        enable_progress_bar=False, enable_model_summary=False, limit_val_batches=0)
    items = [{k: v[i] for k, v in fake_batch().items()} for i in range(4)]
    trainer.fit(model, torch.utils.data.DataLoader(items, batch_size=4))
    trainer.save_checkpoint(path)
    return path


@pytest.fixture(scope="module")
def model() -> SimSF:
    torch.manual_seed(0)
    return SimSF(net=tiny_sim_sf_net(), negative_pairs=2, mixed_pairs=1)


def test_shapes_of_every_output(model: SimSF) -> None:
    batch = fake_batch()
    levels = model.encoder(model.image_input(batch["rgb"], batch["depth"], batch["mask"]))
    assert [tuple(x.shape[1:]) for x in levels] == [(4, 64, 64), (64, 32, 32), (256, 16, 16), (512, 8, 8), (1024, 4, 4), (2048, 2, 2)]
    assert tuple(model.decoders[0](levels).shape) == (4, 8, SIZE, SIZE)
    n = SIZE * SIZE
    shared = SimSF(net=tiny_sim_sf_net(separate=False))
    for net in (model, shared):
        out = net(batch["rgb"][:2], batch["depth"][:2], batch["mask"][:2])
        assert out["logits"].shape == (2, len(PRIMITIVES))
        assert out["q"].shape == (2, len(HEADS), n)
        assert out["embedding"].shape == (2, len(HEADS), n, 8)
        assert out["descriptors"].shape == (2, len(HEADS), n, 11)
    assert len(model.decoders) == 4 and len(shared.decoders) == 1
    assert model.pair_values(out["descriptors"][:, 0, :5], out["descriptors"][:, 1, :5]).shape == (2, 5)
    # descriptor pixels are the pixel centres, row-major: flat index v * S + u
    assert pixel_centres(SIZE)[SIZE + 2].tolist() == [2.5, 1.5]
    assert out["descriptors"][0, 0, SIZE + 2, 1:3].tolist() == pytest.approx([2 * 2.5 / SIZE - 1, 2 * 1.5 / SIZE - 1])
    # the depth channel is the height above the table on the garment, 0 elsewhere
    x = model.image_input(batch["rgb"], batch["depth"], batch["mask"])
    torch.testing.assert_close(x[:, 3:], (2.0 - batch["depth"]) / 0.1 * batch["mask"])
    with pytest.raises(ValueError, match=r"SimSF takes rgb \(B, 3, 64, 64\).*got rgb \(4, 3, 32, 32\)"):
        model(batch["rgb"][..., :32, :32], batch["depth"], batch["mask"])
    with pytest.raises(ValueError, match="got mask"):
        model(batch["rgb"], batch["depth"], batch["mask"][:, 0])
    with pytest.raises(ValueError, match="multiple of the encoder's stride 32"):
        tiny_sim_sf_net(size=100)
    with pytest.raises(ValueError, match="one width per up-block"):
        SimSFConfig(decoder_widths=[8, 8])
    assert model.encoder.stages[0][0].conv2.groups == 32  # ResNeXt's 32 groups
    assert [len(stage) for stage in model.encoder.stages] == [3, 4, 6, 3]  # ResNeXt-50
    assert model.encoder.channels == [4, 64, 256, 512, 1024, 2048]


def test_gradients_reach_every_trainable_part(model: SimSF) -> None:
    model.train()
    model.zero_grad()
    terms, _ = model.losses(fake_batch())
    terms["loss"].backward()
    for name, p in model.named_parameters():
        assert p.requires_grad, name
        assert p.grad is not None and torch.isfinite(p.grad).all(), name
        assert p.grad.abs().sum() > 0, name
    optimizer = model.configure_optimizers()["optimizer"]
    assert sum(len(g["params"]) for g in optimizer.param_groups) == len(list(model.parameters()))
    assert optimizer.defaults["lr"] == 4e-4 and optimizer.defaults["weight_decay"] == 1e-6


def test_loss_terms_match_fcbv_nets_functions(model: SimSF) -> None:
    """A hand-made batch: every term is FCBV-Net's function of Sim-SF's outputs, the heatmap term
    is the one FCBV-Net gets from points at the garment pixels' centres, and the formulas hold."""
    batch = fake_batch()
    torch.manual_seed(1)
    terms, out = model.losses(batch)
    annotated = batch["annotated"]
    mask = batch["mask"][:, 0] > 0.5
    # heatmap: FCBV-Net's projection of one point per garment pixel gives Sim-SF's image plane
    on = mask[0].flatten().nonzero()[:, 0]
    pixels = pixel_centres(SIZE)[on][None].expand(4, -1, -1)
    projected, covered = FCBVNet._project(out["q"][:, :, on], pixels, SIZE)
    image, covered_sim = model.heatmap_images(batch, out)
    assert torch.equal(covered, covered_sim)
    torch.testing.assert_close(projected[covered], image[covered])
    per_head = heatmap_bce(projected, covered, batch["heatmaps"], batch["heatmap_valid"], annotated, (0.5, 1.0), (0.04, 1.0))
    expected = per_head.sum(0) / batch["heatmap_valid"].sum(0)
    # ... and it is the W_dyn-weighted BCE, by hand for item 0 (annotated Fling): over the garment's
    # pixels, each against the largest target of its cell; the garment is the square [lo, hi)^2, so
    # a pixel's nearest garment pixel is its coordinates clamped into the square
    lo, hi = SIZE // 4, 3 * SIZE // 4
    rows, cols = torch.meshgrid(torch.arange(SIZE), torch.arange(SIZE), indexing="ij")
    cell = (rows.clamp(lo, hi - 1) * SIZE + cols.clamp(lo, hi - 1)).flatten()
    cell_max = torch.zeros(SIZE * SIZE).scatter_reduce(0, cell, batch["heatmaps"][0, 0].flatten(), reduce="amax")
    q0, y0 = image[0, 0][mask[0]], cell_max.reshape(SIZE, SIZE)[mask[0]]
    w0 = 0.5 + torch.sigmoid(q0) * 0.5  # W_dyn from the predicted map (paper)
    by_hand = (w0 * -(y0 * F.logsigmoid(q0) + (1 - y0) * F.logsigmoid(-q0))).mean()
    torch.testing.assert_close(expected[0], by_hand)
    for i, name in enumerate(HEADS):
        torch.testing.assert_close(terms[f"heatmap_{name}"], expected[i])
    # value: the same draw of pairs over the garment's pixels
    torch.manual_seed(1)
    model(batch["rgb"], batch["depth"], batch["mask"])  # the forward pass draws nothing
    pairs, targets, pair_mask = pair_batch(out["descriptors"], pixel_centres(SIZE).expand(4, -1, -1), batch, model.pair_heads, SIZE,
                                           2, 1, 12.0, mask.flatten(1))
    assert pairs.shape == (4, 1 + 2 + 1, 22)
    assert targets[:, 0].tolist() == pytest.approx(batch["reward"].tolist()) and (targets[:, 1:] == 0).all()
    assert pair_mask[[0, 1, 3]].all() and not pair_mask[2].any()  # item 2 is Done
    flat = int(batch["p1"][0, 1]) * SIZE + int(batch["p1"][0, 0])  # the pixel p1 lies in
    executed = out["descriptors"][0, HEADS.index("fling"), flat].clone()
    executed[1:3] = 2 * batch["p1"][0] / SIZE - 1
    torch.testing.assert_close(pairs[0, 0, :11], executed)
    # random locations lie on the garment: their normalised pixels fall inside the square
    uv = (pairs[:, 1:, [1, 2, 12, 13]] + 1) * SIZE / 2
    assert ((uv > SIZE // 4) & (uv < 3 * SIZE // 4)).all()
    torch.testing.assert_close(terms["value"], value_loss(model.pair_head(pairs), targets, pair_mask))
    # class: CE where r > 0.3 (items 0, 1, 3) and the annotated Done (item 2); self-supervised x 0.01
    ce = F.cross_entropy(out["logits"], batch["primitive"], reduction="none")
    torch.testing.assert_close(terms["class"], (ce[0] + 0.01 * ce[1] + ce[2] + 0.01 * ce[3]) / 4)
    torch.testing.assert_close(terms["class"], class_loss(out["logits"], batch["primitive"], batch["reward"], annotated,
                                                          (1.0,) * 4, 0.3, 0.01))
    total = 2500 * sum(terms[f"heatmap_{h}"] for h in HEADS) + 2500 * terms["value"] + 80 * terms["class"]
    torch.testing.assert_close(terms["loss"], total)
    assert all(math.isfinite(float(v)) for v in terms.values())


def test_checkpoint_round_trip_gives_identical_outputs(tmp_path: Path) -> None:
    torch.manual_seed(0)
    model = SimSF(net=tiny_sim_sf_net(separate=False))
    path = save_checkpoint(model, tmp_path / "m.ckpt")
    loaded = SimSF.load_checkpoint(path)  # weights_only
    model.eval()
    batch = fake_batch()
    with torch.no_grad():
        a, b = model(batch["rgb"], batch["depth"], batch["mask"]), loaded(batch["rgb"], batch["depth"], batch["mask"])
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0)
    assert not loaded.training and loaded.net_config == tiny_sim_sf_net(separate=False)
    # W_class is a buffer the checkpoint carries; one written before it was (no w_class) still loads
    checkpoint = torch.load(path, weights_only=True)
    assert "w_class" in checkpoint["state_dict"]
    del checkpoint["state_dict"]["w_class"]
    checkpoint["hyper_parameters"]["class_weights"] = [1.0, 1.0, 1.0, 1.0]
    torch.save(checkpoint, tmp_path / "old.ckpt")
    assert SimSF.load_checkpoint(tmp_path / "old.ckpt").w_class.tolist() == [1.0] * 4
    (tmp_path / "bad.ckpt").write_bytes(b"junk")
    with pytest.raises(ValueError, match="bad.ckpt: not a readable Lightning checkpoint of SimSF"):
        SimSF.load_checkpoint(tmp_path / "bad.ckpt")
    torch.save({"hyper_parameters": {"features": None, "net": {"decoder": {}}}, "state_dict": {}}, tmp_path / "fcbv.ckpt")
    with pytest.raises(ValueError, match="fcbv.ckpt: not a SimSF checkpoint"):
        SimSF.load_checkpoint(tmp_path / "fcbv.ckpt")


def test_one_training_step_runs_from_the_cpu_yaml_config(tmp_path: Path, monkeypatch) -> None:
    """configs/sim-sf-cpu.yaml as shipped (192x192, ResNeXt-50), pointed at a small dataset, a
    batch of 2 for speed (run from tmp_path: the config's relative checkpoint folder lands there)."""
    from fcbv.cli import main
    from fcbv.data.shards import ShardWriter

    root = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(tmp_path)
    ShardWriter(tmp_path / "data").write(camera_consistent_transitions(5))
    args = ["fit", "--config", str(root / "configs/sim-sf-cpu.yaml"), "--data.init_args.roots", f"[{tmp_path / 'data'}]",
            "--data.init_args.batch_size", "2", "--trainer.max_steps", "1", "--trainer.limit_val_batches", "1",
            "--trainer.logger", "lightning.pytorch.loggers.CSVLogger", "--trainer.logger.save_dir", str(tmp_path / "logs"),
            "--trainer.default_root_dir", str(tmp_path / "run"), "--trainer.enable_progress_bar", "false"]
    assert main(args) == 0
    checkpoints = list(tmp_path.rglob("last.ckpt"))
    assert checkpoints
    loaded = SimSF.load_checkpoint(checkpoints[0])
    assert loaded.hparams["lambda_value"] == 2500.0 and loaded.net_config.image_size == 192
    assert loaded.hparams["class_weights"] == "balanced" and loaded.w_class.tolist() != [1.0] * 4  # computed at fit start
    assert [len(stage) for stage in loaded.encoder.stages] == [3, 4, 6, 3]  # ResNeXt-50


class FixedImageBackend:
    """Hand-made per-pixel scores: NN_Q value = sum of the two descriptors' first entries (Q)."""

    def __init__(self, logits, q) -> None:
        self.logits, self.q = np.asarray(logits, np.float32), np.asarray(q, np.float32)

    def scores_images(self, rgb, depth, mask):
        d = np.zeros((len(rgb), 4, self.q.shape[-1], 11), np.float32)
        d[..., 0] = self.q
        return {"logits": np.tile(self.logits, (len(rgb), 1)), "q": np.tile(self.q, (len(rgb), 1, 1)), "descriptors": d}

    def pair_values(self, first, second):
        return first[:, 0] + second[:, 0]


def test_image_policy_picks_the_best_garment_pixels_and_their_points() -> None:
    size = 8
    mask = np.zeros((size, size), bool)
    mask[2:6, 2:6] = True
    q = np.zeros((4, size * size), np.float32)
    q[0, 0] = 100.0  # off the garment: never a candidate
    q[0, 3 * size + 2], q[0, 4 * size + 5] = 5.0, 4.0  # (u, v) = (2, 3) and (5, 4) on it
    pixels = np.array([[2.4, 3.6], [5.5, 4.5], [0.5, 0.5]], np.float32)
    obs = SimpleNamespace(rgb=np.zeros((size, size, 3), np.uint8), depth=np.full((size, size), 2.0, np.float32), mask=mask,
                          pixels=pixels, points=np.arange(9, dtype=np.float32).reshape(3, 3), colors=np.zeros((3, 3)))
    policy = ImageSelectingPolicy(FixedImageBackend([9, 0, 0, 0], q), PolicyConfig(candidates=4))
    decision = policy.decide([obs])[0]
    assert decision["primitive"] == "fling"
    assert {decision["p1"], decision["p2"]} == {(2.5, 3.5), (5.5, 4.5)}
    xyz = {decision["p1"]: decision["p1_xyz"], decision["p2"]: decision["p2_xyz"]}
    assert xyz[(2.5, 3.5)] == (0.0, 1.0, 2.0) and xyz[(5.5, 4.5)] == (3.0, 4.0, 5.0)  # nearest observed points
    assert policy.act(obs).primitive.value == "fling"
    assert ImageSelectingPolicy(FixedImageBackend([0, 0, 0, 9], q)).act(obs).primitive.value == "done"


def test_image_policy_holds_the_grasp_width_between_the_pixels_nearest_cloud_points() -> None:
    size = 32
    mask = np.zeros((size, size), bool)
    mask[2:30, 2:30] = True
    # A and B lie 20 px apart on the image but 5 cm apart in 3D (a fold); C is 0.5 m from A
    pixels = np.array([[5.5, 5.5], [25.5, 5.5], [15.5, 25.5]], np.float32)
    points = np.array([[0.0, 0.0, 0.02], [0.05, 0.0, 0.06], [0.5, 0.0, 0.02]], np.float32)
    q = np.zeros((4, size * size), np.float32)
    flat = [5 * size + 5, 5 * size + 25, 25 * size + 15]  # the pixels of A, B and C
    q[0, flat] = [10.0, 9.0, 1.0]
    obs = SimpleNamespace(rgb=np.zeros((size, size, 3), np.uint8), depth=np.full((size, size), 2.0, np.float32), mask=mask,
                          pixels=pixels, points=points, colors=np.zeros((3, 3)))
    config = PolicyConfig(candidates=8, sampling="topk")
    decision = ImageSelectingPolicy(FixedImageBackend([9, 0, 0, 0], q), config).decide([obs])[0]
    assert {decision["p1"], decision["p2"]} == {(5.5, 5.5), (15.5, 25.5)}  # A and C: A and B are too close in 3D
    assert {decision["p1_xyz"], decision["p2_xyz"]} == {tuple(map(float, points[0])), tuple(map(float, points[2]))}
    width = np.linalg.norm(np.subtract(decision["p1_xyz"], decision["p2_xyz"]))
    assert width >= config.min_grasp_width


def test_image_policy_on_a_garment_narrower_than_the_width_grasps_two_points() -> None:
    size = 8
    mask = np.zeros((size, size), bool)
    mask[3:5, 2:6] = True  # 8 garment pixels; the cloud sees two points 4 cm apart
    q = np.zeros((4, size * size), np.float32)
    q[0, 3 * size + 2] = 5.0
    obs = SimpleNamespace(rgb=np.zeros((size, size, 3), np.uint8), depth=np.full((size, size), 2.0, np.float32), mask=mask,
                          pixels=np.array([[2.5, 3.5], [5.5, 4.5]], np.float32), points=np.array([[0, 0, 0.01], [0.04, 0, 0.01]], np.float32),
                          colors=np.zeros((2, 3)))
    decision = ImageSelectingPolicy(FixedImageBackend([9, 0, 0, 0], q)).decide([obs])[0]
    assert decision["index"][0] != decision["index"][1]
    assert sorted([decision["p1_xyz"][0], decision["p2_xyz"][0]]) == pytest.approx([0.0, 0.04])  # both cloud points


def test_one_trial_evaluation_of_sim_sf(tmp_path: Path) -> None:
    """An (untrained, 192x192) SimSF checkpoint through fcbv evaluate: one unseen trial, one action."""
    from conftest import coarse_sim_config
    from fcbv.cli import main

    torch.manual_seed(0)
    model = SimSF(net=tiny_sim_sf_net(size=192, separate=False))
    checkpoint = tmp_path / "sim-sf.ckpt"  # the two entries SimSF.load_checkpoint reads (round trip: above)
    torch.save({"state_dict": model.state_dict(), "hyper_parameters": dict(model.hparams)}, checkpoint)
    sim = coarse_sim_config()
    out = tmp_path / "eval"
    args = ["evaluate", "--evaluate.methods", f"[{{name: Sim-SF, policy: sim_sf, checkpoint: {checkpoint}}}]",
            "--evaluate.conditions", "[unseen]", "--evaluate.trials", "1", "--evaluate.max_actions", "1", "--evaluate.final_actions", "1", "--evaluate.out", str(out),
            "--evaluate.sim.garments.edge_length", str(sim.garments.edge_length), "--evaluate.sim.camera.num_points", "300",
            "--evaluate.sim.primitives.grasp_radius", "0.04"]
    assert main(args) == 0
    results = json.loads((out / "results.json").read_text())
    trajectory = results["methods"]["Sim-SF"]["unseen"]["trajectories"][0]
    assert 1 <= len(trajectory) <= 2  # the start, then one action unless the model says Done
    assert "| Sim-SF |" in (out / "table.md").read_text()
    from fcbv.eval.evaluate import EvalConfig, make_method

    config = EvalConfig(methods=[{"name": "S", "policy": "sim_sf"}])
    with pytest.raises(ValueError, match="policy sim_sf needs checkpoint"):
        make_method(config.methods[0], config)

