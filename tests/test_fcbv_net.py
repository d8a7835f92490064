"""FCBV-Net: shapes, each loss term against its formula, gradients, the frozen F_feat, and
checkpoints."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch
import torch.nn.functional as F

from fcbv.data.datamodule import HEADS
from fcbv.models.features import FeatureExtractor, export_features
from fcbv.models.fcbv_net import (FCBVConfig, FCBVNet, PRIMITIVES, balanced_class_weights, class_gate, class_loss, descriptors,
                                  grasp_errors, heatmap_bce, nearest_covered_pixels)
from fcbv.models.ops import project_to_image
from fcbv.models.pointnet2 import PointNet2Config
from fcbv.vocabulary import Primitive
from fakes import camera_consistent_transitions, fake_batch, tiny_net, tiny_sim_sf_net, trained_checkpoint

SIZE = 32  # heatmap side in these tests



def test_shapes_through_the_network(features_file) -> None:
    model = FCBVNet(str(features_file), net=tiny_net())
    batch = fake_batch()
    out = model(batch["points"], batch["colors"], batch["pixels"])
    assert out["logits"].shape == (4, len(PRIMITIVES))
    assert out["q"].shape == (4, len(HEADS), 100)
    assert out["embedding"].shape == (4, len(HEADS), 100, 8)
    assert out["descriptors"].shape == (4, len(HEADS), 100, 11)
    assert model.pair_values(out["descriptors"][:, 0, :5], out["descriptors"][:, 1, :5]).shape == (4, 5)
    with pytest.raises(ValueError, match=r"expected points and colors \(B, N, 3\)"):
        model(batch["points"], batch["colors"][:, :10], batch["pixels"])
    with pytest.raises(ValueError, match="in_channels must be 3 \\+ D = 19"):
        FCBVNet(str(features_file), net=tiny_net(feature_dim=8))


def test_input_xyz_appends_the_centred_coordinates_to_x_in(features_file) -> None:
    net = tiny_net(feature_dim=16 + 3)
    net.input_xyz = True
    model = FCBVNet(str(features_file), net=net)
    seen = {}
    decode = model.decoder.forward
    model.decoder.forward = lambda points, x_in, samples=None: seen.setdefault("x_in", x_in) is not None and decode(points, x_in, samples)
    batch = fake_batch()
    out = model(batch["points"], batch["colors"], batch["pixels"])
    assert out["q"].shape == (4, len(HEADS), 100) and seen["x_in"].shape == (4, 100, 3 + 16 + 3)
    centred = batch["points"] - batch["points"].mean(dim=1, keepdim=True)
    assert torch.equal(seen["x_in"][..., -3:], centred)
    with pytest.raises(ValueError, match=r"in_channels must be 3 \+ D \+ 3 \(input_xyz\) = 22 for this F_feat, got 19"):
        FCBVNet(str(features_file), net=FCBVConfig(**{**vars(tiny_net()), "input_xyz": True}))


@pytest.mark.parametrize("global_level", [False, True])
def test_a_global_level_lets_a_point_see_the_whole_garment(features_file, global_level: bool) -> None:
    """Two clusters 2 m apart, beyond the decoder's radii (0.1 and 0.2 m): reshaping the far
    cluster changes the near cluster's Q only when the trunk has a global level (float rounding
    otherwise); the primitive head reads the last set abstraction either way."""
    decoder = PointNet2Config(
        in_channels=3 + 16,
        set_abstractions=[dict(samples=32, radius=0.1, neighbours=8, mlp=[16]), dict(samples=8, radius=0.2, neighbours=8, mlp=[32])],
        global_mlp=[32] if global_level else None,
        propagations=([dict(k=1, mlp=[32])] if global_level else []) + [dict(k=3, mlp=[32]), dict(k=3, mlp=[16])], head=[16],
    )
    torch.manual_seed(0)
    model = FCBVNet(str(features_file), net=FCBVConfig(decoder=decoder, head_mlp=[16], primitive_mlp=[16], pair_mlp=[16],
                                                       image_size=SIZE)).eval()
    g = torch.Generator().manual_seed(1)
    near, far = torch.rand(1, 50, 3, generator=g) * 0.1, torch.rand(1, 50, 3, generator=g) * 0.1
    x_in = torch.randn(1, 100, 3 + 16, generator=g)
    away = torch.tensor([2.0, 0.0, 0.0])
    cloud, reshaped = torch.cat([near, far + away], 1), torch.cat([near, far * torch.tensor([4.0, 4.0, 1.0]) + away], 1)
    samples = model.decoder.trunk.sample_indices(cloud)  # the same centres for both clouds
    with torch.no_grad():
        q, _, (x_last, _) = model.decoder(cloud, x_in, samples)
        q_reshaped, _, _ = model.decoder(reshaped, x_in, samples)
    assert x_last.shape == (1, 8, 32)  # the last set abstraction's centres, not the pooled vector
    change = (q - q_reshaped)[..., :50].abs().max()
    assert (change > 1e-3) if global_level else (change < 2e-5)

def test_descriptor_is_q_then_normalised_pixel_then_embedding() -> None:
    q = torch.tensor([[[0.7]]])
    e = torch.arange(8.0).reshape(1, 1, 1, 8)
    pixels = torch.tensor([[[0.0, 16.0]]])
    d = descriptors(q, e, pixels, SIZE)
    assert d.shape == (1, 1, 1, 11)
    assert d[0, 0, 0, :3].tolist() == pytest.approx([0.7, -1.0, 0.0])
    assert d[0, 0, 0, 3:].tolist() == list(range(8))


def test_grasp_errors_measure_each_used_heads_best_location_against_its_executed_pixel() -> None:
    # 3 locations on a line; item 0 flung (fling head), item 1 picked-and-placed (pick, place)
    pixels = torch.tensor([[0.0, 0.0], [10.0, 0.0], [30.0, 0.0]]).expand(2, -1, -1)
    q = torch.zeros(2, 4, 3)
    q[0, HEADS.index("fling"), 2] = 5.0          # best fling location: x = 30, then x = 10
    q[0, HEADS.index("fling"), 1] = 1.0
    q[1, HEADS.index("pick"), 1] = 5.0           # best pick: x = 10
    q[1, HEADS.index("place"), 0] = 5.0          # best place: x = 0
    batch = {"p1": torch.tensor([[0.0, 0.0], [13.0, 4.0]]), "p2": torch.tensor([[26.0, 3.0], [0.0, 8.0]]),
             "heatmap_valid": torch.zeros(2, 4, dtype=torch.bool)}
    batch["heatmap_valid"][0, HEADS.index("fling")] = True
    batch["heatmap_valid"][1, HEADS.index("pick")] = batch["heatmap_valid"][1, HEADS.index("place")] = True
    errors = grasp_errors(q, pixels, None, batch)
    assert set(errors) == {"fling", "pick", "place"}           # drag: no item used it
    assert errors["fling"].tolist() == [5.0]                   # the nearer grasp (26, 3), not p1
    assert errors["pick"].tolist() == [5.0]                    # pick to p1 (13, 4)
    assert errors["place"].tolist() == [8.0]                   # place to p2 (0, 8)
    # a location outside ``allowed`` is never the best one: x = 10, nearer p1 (0, 0) than p2
    allowed = torch.tensor([[True, True, False], [True, True, True]])
    assert grasp_errors(q, pixels, allowed, batch)["fling"].tolist() == [10.0]


def test_projection_takes_the_max_and_leaves_out_points_outside() -> None:
    values = torch.tensor([[1.0, 3.0, 2.0, 9.0]])
    pixels = torch.tensor([[[0.2, 0.5], [0.9, 0.1], [2.5, 1.5], [-1.0, 0.0]]])  # last one outside
    image, covered = project_to_image(values, pixels, 4)
    assert image[0, 0, 0] == 3.0 and image[0, 1, 2] == 2.0
    assert covered.sum() == 2 and not covered[0, 0, 3]


def _bce(x: float, y: float) -> float:
    """BCE of logit ``x`` against target ``y``, by hand."""
    p = 1 / (1 + math.exp(-x))
    return -(y * math.log(p) + (1 - y) * math.log(1 - p))


def _sigmoid(x: float) -> float:
    return 1 / (1 + math.exp(-x))


@pytest.mark.parametrize("dynamic_weight", ["prediction", "target"])
def test_heatmap_loss_is_the_dynamically_weighted_bce(features_file, dynamic_weight: str) -> None:
    """W_dyn = w_min + M (w_max - w_min) with M the predicted map sigma(Q) (paper) or the target
    (our earlier choice), by hand on two covered pixels (averaged over those: the image plane's
    mean is the next test's); the prediction's weight is detached."""
    model = FCBVNet(str(features_file), net=tiny_net(), dynamic_weight=dynamic_weight, heatmap_average="covered")
    # one point per covered pixel: two pixels, hand-made logits and targets
    logits, ys = [0.0, 2.0], [0.5, 1.0]
    pixels = torch.tensor([[[0.5, 0.5], [1.5, 0.5]]])
    targets = torch.zeros(1, len(HEADS), 2, 2)
    targets[0, :, 0, 0], targets[0, :, 0, 1] = ys
    valid = torch.tensor([[True, False, True, False]])
    maps = [_sigmoid(x) for x in logits] if dynamic_weight == "prediction" else ys
    for annotated, (w_min, w_max) in ((True, (0.5, 1.0)), (False, (0.04, 1.0))):
        q = torch.tensor([[logits] * len(HEADS)], requires_grad=True)
        loss = model.heatmap_loss(q, pixels, targets, valid, torch.tensor([annotated]))
        w = [w_min + m * (w_max - w_min) for m in maps]
        expected = (w[0] * _bce(logits[0], ys[0]) + w[1] * _bce(logits[1], ys[1])) / 2  # mean over the covered pixels
        assert loss[0].tolist() == pytest.approx([expected, 0.0, expected, 0.0], rel=1e-5)
        # the weight carries no gradient: d/dx of W BCE(x, y) is W (sigma(x) - y)
        loss[0, 0].backward()
        grad = [w[k] * (_sigmoid(logits[k]) - ys[k]) / 2 for k in range(2)]
        assert q.grad[0, 0].tolist() == pytest.approx(grad, rel=1e-5)
    with pytest.raises(ValueError, match="dynamic_weight must be 'prediction' or 'target'"):
        FCBVNet(str(features_file), net=tiny_net(), dynamic_weight="predicted")


#: A 3x3 plane with two covered pixels, A at (row 0, col 0) and B at (1, 2), and the cell of
#: each pixel (its nearest covered pixel; no ties).
_CELLS = [["A", "A", "B"], ["A", "B", "B"], ["A", "B", "B"]]


def test_nearest_covered_pixels_fill_each_pixel_from_its_cell() -> None:
    covered = torch.zeros(2, 3, 3, dtype=torch.bool)
    covered[0, 0, 0] = covered[0, 1, 2] = True
    index = nearest_covered_pixels(covered)
    flat = {"A": 0 * 3 + 0, "B": 1 * 3 + 2}
    assert index[0].tolist() == [[flat[c] for c in row] for row in _CELLS]
    assert index[1].flatten().tolist() == list(range(9))  # nothing covered: each pixel itself


@pytest.mark.parametrize("dynamic_weight", ["prediction", "target"])
def test_heatmap_average_modes_by_hand(features_file, dynamic_weight: str) -> None:
    """"cell_max": the mean over the 2 covered pixels, each against the largest target of its
    cell; "covered": the same, each against its own target; "image": the mean over all 9 pixels,
    each uncovered one with the logit of its cell's covered pixel. A target peak on an uncovered
    pixel (a place on bare table) pulls B's logit up in "cell_max" and "image" only."""
    x = {"A": -1.0, "B": 0.5}
    # one point in each covered pixel (the others stay uncovered, -inf in the projection)
    q = torch.tensor([[[x["A"], x["B"]]] * len(HEADS)], requires_grad=True)
    pixels = torch.tensor([[[0.5, 0.5], [2.5, 1.5]]])  # (u, v) = (col, row) + 0.5
    y = torch.tensor([[0.3, 0.0, 0.0], [0.0, 0.0, 0.2], [0.0, 0.0, 0.9]])  # peak at (2, 2), a pixel of B's cell
    targets = y.expand(1, len(HEADS), 3, 3).contiguous()
    valid = torch.tensor([[True, True, True, True]])
    w_min, w_max = 0.5, 1.0  # annotated

    def weighted(c: str, target: float) -> float:
        m = _sigmoid(x[c]) if dynamic_weight == "prediction" else target
        return (w_min + m * (w_max - w_min)) * _bce(x[c], target)

    image = sum(weighted(_CELLS[r][col], float(y[r, col])) for r in range(3) for col in range(3)) / 9
    covered = (weighted("A", float(y[0, 0])) + weighted("B", float(y[1, 2]))) / 2
    cell_max = (weighted("A", 0.3) + weighted("B", 0.9)) / 2  # A's cell holds 0.3 at most, B's the 0.9 peak
    for average, expected in (("cell_max", cell_max), ("image", image), ("covered", covered)):
        model = FCBVNet(str(features_file), net=tiny_net(), dynamic_weight=dynamic_weight, heatmap_average=average)
        q.grad = None
        loss = model.heatmap_loss(q, pixels, targets, valid, torch.tensor([True]))
        assert loss[0].tolist() == pytest.approx([expected] * len(HEADS), rel=1e-5), average
        loss[0, 0].backward()
        assert torch.isfinite(q.grad).all()
        # the table peak at (2, 2): without it B's gradient changes only in the image mean
        no_peak = targets.clone()
        no_peak[..., 2, 2] = 0.0
        q_again = q.detach().clone().requires_grad_(True)
        model.heatmap_loss(q_again, pixels, no_peak, valid, torch.tensor([True]))[0, 0].backward()
        moved = float(q.grad[0, 0, 1] - q_again.grad[0, 0, 1])
        assert (moved < -1e-3) if average != "covered" else moved == 0.0, (average, moved)
        # an item whose points all fall off the plane has no loss (and no NaN)
        off = model.heatmap_loss(q, pixels - 10.0, targets, valid, torch.tensor([True]))
        assert off.tolist() == [[0.0] * len(HEADS)], average
    assert len({round(v, 6) for v in (image, covered, cell_max)}) == 3
    with pytest.raises(ValueError, match="heatmap_average must be 'cell_max', 'covered' or 'image'"):
        FCBVNet(str(features_file), net=tiny_net(), heatmap_average="omega")


def test_prediction_and_target_weights_give_different_losses() -> None:
    """The two W_dyn readings differ wherever the prediction is not the target."""
    torch.manual_seed(0)
    image, targets = torch.randn(2, len(HEADS), 8, 8), torch.rand(2, len(HEADS), 8, 8)
    covered, valid, annotated = torch.rand(2, len(HEADS), 8, 8) > 0.3, torch.ones(2, len(HEADS), dtype=torch.bool), torch.tensor([True, False])
    for average in ("cell_max", "covered", "image"):
        losses = {mode: heatmap_bce(image, covered, targets, valid, annotated, (0.5, 1.0), (0.04, 1.0), mode, average)
                  for mode in ("prediction", "target")}
        assert (losses["prediction"] - losses["target"]).abs().min() > 1e-3
    # ... and agree where the target is the prediction
    same = heatmap_bce(image, covered, torch.sigmoid(image), valid, annotated, (0.5, 1.0), (0.04, 1.0), "target", "covered")
    torch.testing.assert_close(same, heatmap_bce(image, covered, torch.sigmoid(image), valid, annotated, (0.5, 1.0), (0.04, 1.0),
                                                 "prediction", "covered"))


def test_value_and_class_terms_match_their_formulas(features_file) -> None:
    torch.manual_seed(0)
    model = FCBVNet(str(features_file), net=tiny_net(), negative_pairs=2, mixed_pairs=1)
    batch = fake_batch()
    terms, out = model.losses(batch)
    # value: BCE-with-logits, target r for the executed pair and 0 for the others; Done masked
    torch.manual_seed(1)
    pairs, targets, mask = model._pair_batch(batch, out["descriptors"])
    assert pairs.shape == (4, 1 + 2 + 1, 22)
    assert targets[:, 0].tolist() == pytest.approx(batch["reward"].tolist()) and (targets[:, 1:] == 0).all()
    assert mask[[0, 1, 3]].all() and not mask[2].any()  # item 2 is Done
    executed = pairs[0, 0]
    fling = HEADS.index("fling")
    nearest = int(((batch["pixels"][0] - batch["p1"][0]) ** 2).sum(-1).argmin())
    torch.testing.assert_close(executed[:11], out["descriptors"][0, fling, nearest])  # p1 from the Fling head
    pick = HEADS.index("place")  # PickPlace: p2 from the Place head
    nearest2 = int(((batch["pixels"][1] - batch["p2"][1]) ** 2).sum(-1).argmin())
    torch.testing.assert_close(pairs[1, 0, 11:], out["descriptors"][1, pick, nearest2])
    # the value term is the masked BCE-with-logits over these pairs (same random draw)
    torch.manual_seed(1)
    expected_value = (F.binary_cross_entropy_with_logits(model.pair_head(pairs), targets, reduction="none") * mask).sum() / mask.sum()
    torch.manual_seed(1)
    terms_again, _ = model.losses(batch)
    torch.testing.assert_close(terms_again["value"], expected_value)
    # class: CE where r > 0.3 (items 0, 1, 3) and the annotated Done (item 2); self-supervised x 0.01
    ce = F.cross_entropy(out["logits"], batch["primitive"], reduction="none")
    expected_class = (ce[0] * 1.0 + ce[1] * 0.01 + ce[2] * 1.0 + ce[3] * 0.01) / 4
    torch.testing.assert_close(terms["class"], expected_class)
    total = 2500 * sum(terms[f"heatmap_{h}"] for h in HEADS) + 2500 * terms["value"] + 80 * terms["class"]
    torch.testing.assert_close(terms["loss"], total)


def test_balanced_class_weights_of_a_known_label_mix() -> None:
    """Inverse frequency over the labels the class gate lets through, mean weight 1 over them."""
    fling, drag, pick_place, done = range(4)
    primitive = torch.tensor([fling] * 6 + [drag] * 2 + [pick_place] * 3 + [done] * 2)
    reward = torch.tensor([0.5] * 5 + [0.1] + [0.6, 0.6] + [0.9, 0.2, 0.3] + [0.0, 0.0])
    annotated = torch.tensor([True] * 11 + [True, False])
    # gated: 5 Fling (one has r <= 0.3), 2 Drag, 1 PickPlace (r 0.2 and 0.3 are not > 0.3), 1
    # Done (the annotated one): n = 9 over K = 4 classes
    weights = balanced_class_weights(primitive, reward, annotated, 0.3, "all")
    assert weights.tolist() == pytest.approx([9 / (4 * 5), 9 / (4 * 2), 9 / (4 * 1), 9 / (4 * 1)])
    use = class_gate(primitive, reward, annotated, 0.3, "all")
    assert weights[primitive[use]].mean().item() == pytest.approx(1.0)
    # a class with no gated label weighs 1; the others share n = 7 over K = 2
    weights = balanced_class_weights(primitive[:8], reward[:8], annotated[:8], 0.3, "all")
    assert weights.tolist() == pytest.approx([7 / (2 * 5), 7 / (2 * 2), 1.0, 1.0])
    # the default scope trusts every annotation: 6 Fling, 2 Drag, 3 PickPlace, 1 Done (n = 12)
    weights = balanced_class_weights(primitive, reward, annotated, 0.3)
    assert weights.tolist() == pytest.approx([12 / (4 * 6), 12 / (4 * 2), 12 / (4 * 3), 12 / (4 * 1)])


def test_class_weights_weigh_the_cross_entropy(features_file) -> None:
    """W_class multiplies each gated item's CE by its class's weight; explicit weights are kept
    as given, "balanced" starts at ones until a fit computes them, anything else is an error."""
    torch.manual_seed(0)
    batch = fake_batch()
    logits = torch.randn(4, len(PRIMITIVES))
    args = (logits, batch["primitive"], batch["reward"], batch["annotated"])
    weights = torch.tensor([2.0, 0.5, 3.0, 0.25])
    ce = F.cross_entropy(logits, batch["primitive"], reduction="none")
    # items: Fling (annotated), PickPlace (x 0.01), Done (annotated), Drag (x 0.01)
    expected = (2.0 * ce[0] + 0.01 * 3.0 * ce[1] + 0.25 * ce[2] + 0.01 * 0.5 * ce[3]) / 4
    torch.testing.assert_close(class_loss(*args, weights, 0.3, 0.01), expected)
    assert abs(float(class_loss(*args, weights, 0.3, 0.01) - class_loss(*args, (1.0,) * 4, 0.3, 0.01))) > 1e-3
    model = FCBVNet(str(features_file), net=tiny_net(), class_weights=(2.0, 0.5, 3.0, 0.25))
    assert model.w_class.tolist() == [2.0, 0.5, 3.0, 0.25] and "w_class" in model.state_dict()
    assert FCBVNet(str(features_file), net=tiny_net()).w_class.tolist() == [1.0] * 4  # "balanced", before a fit
    with pytest.raises(ValueError, match="class_weights must be 'balanced' or 4 numbers"):
        FCBVNet(str(features_file), net=tiny_net(), class_weights="inverse")


def test_done_coverage_relabels_the_class_target_only(features_file) -> None:
    """With ``done_coverage`` the class loss and its accuracy read annotated labels of states at
    or above it as Done (the fake batch's annotated Fling at 0.92), and nothing else changes."""
    batch = fake_batch()
    torch.manual_seed(0)
    plain = FCBVNet(str(features_file), net=tiny_net())
    torch.manual_seed(0)
    relabelled = FCBVNet(str(features_file), net=tiny_net(), done_coverage=0.9)
    relabelled.load_state_dict(plain.state_dict())
    for model in (plain, relabelled):
        model.eval()
    torch.manual_seed(1)
    terms, out = plain.losses(batch)
    torch.manual_seed(1)
    terms_done, out_done = relabelled.losses(batch)
    assert relabelled.class_targets(batch).tolist() == [3, 2, 3, 1]
    ce = F.cross_entropy(out_done["logits"], torch.tensor([3, 2, 3, 1]), reduction="none")
    torch.testing.assert_close(terms_done["class"], (ce[0] + 0.01 * ce[1] + ce[2] + 0.01 * ce[3]) / 4)
    assert abs(float(terms_done["class"].detach() - terms["class"].detach())) > 1e-4
    for key in [f"heatmap_{h}" for h in HEADS] + ["value"]:
        torch.testing.assert_close(terms_done[key], terms[key])
    weights = balanced_class_weights(relabelled.class_targets(batch), batch["reward"], batch["annotated"], 0.3)
    # Fling's label is Done now: 2 Done, 1 Drag, 1 PickPlace over K = 3 classes; Fling has none
    assert weights.tolist() == pytest.approx([1.0, 4 / 3, 4 / 3, 2 / 3])
    with pytest.raises(ValueError, match="done_coverage must be a coverage"):
        FCBVNet(str(features_file), net=tiny_net(), done_coverage=0.0)


def test_gradients_reach_every_trainable_part_and_never_f_feat(features_file) -> None:
    model = FCBVNet(str(features_file), net=tiny_net())
    model.train()
    terms, _ = model.losses(fake_batch())
    terms["loss"].backward()
    for name, p in model.named_parameters():
        if name.startswith("features."):
            assert not p.requires_grad and p.grad is None, name
        else:
            assert p.grad is not None and torch.isfinite(p.grad).all(), name
            assert p.grad.abs().sum() > 0, name
    assert not model.features.extractor.training  # still eval inside a training module
    optimizer = model.configure_optimizers()["optimizer"]
    ids = {id(p) for group in optimizer.param_groups for p in group["params"]}
    assert not ids & {id(p) for p in model.features.parameters()}



@pytest.mark.parametrize("features_fixture", ["features_file", "framed_features_file"])
def test_checkpoint_round_trip_gives_identical_outputs(features_fixture: str, request, tmp_path: Path) -> None:
    features_file = request.getfixturevalue(features_fixture)
    model, _ = trained_checkpoint(features_file, tmp_path / "m.ckpt")
    features_file.rename(features_file.with_suffix(".moved"))  # the checkpoint alone suffices
    try:
        loaded = FCBVNet.load_checkpoint(tmp_path / "m.ckpt")
    finally:
        features_file.with_suffix(".moved").rename(features_file)
    assert loaded.features.extractor.principal_frame == model.features.extractor.principal_frame
    model.eval()
    batch = fake_batch()
    a = model(batch["points"], batch["colors"], batch["pixels"])
    b = loaded(batch["points"], batch["colors"], batch["pixels"])
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0)
    (tmp_path / "bad.ckpt").write_bytes(b"junk")
    with pytest.raises(ValueError, match="bad.ckpt: not a readable Lightning checkpoint"):
        FCBVNet.load_checkpoint(tmp_path / "bad.ckpt")


def test_features_export_recovers_the_f_feat_inside_a_checkpoint(features_file: Path, tmp_path: Path) -> None:
    """``fcbv features export --ckpt`` of an FCBVNet checkpoint writes the frozen F_feat it was
    trained with: same weights, same features; an xyz-input model holds none and is refused."""
    from fcbv.cli import main
    from fcbv.models.features import load_frozen_features

    trained_checkpoint(features_file, tmp_path / "m.ckpt")
    assert main(["features", "export", "--ckpt", str(tmp_path / "m.ckpt"), "--out", str(tmp_path / "f.pt")]) == 0
    original, recovered = load_frozen_features(features_file), load_frozen_features(tmp_path / "f.pt")
    assert original.extractor.settings() == recovered.extractor.settings()
    for (name, a), (_, b) in zip(original.state_dict().items(), recovered.state_dict().items()):
        torch.testing.assert_close(a, b, rtol=0, atol=0, msg=name)
    points = torch.rand(1, 64, 3)
    torch.testing.assert_close(original(points), recovered(points), rtol=0, atol=0)
    trained_checkpoint(None, tmp_path / "xyz.ckpt", net=tiny_net(feature_dim=3), input_features="xyz")
    assert main(["features", "export", "--ckpt", str(tmp_path / "xyz.ckpt"), "--out", str(tmp_path / "g.pt")]) == 2
    assert not (tmp_path / "g.pt").exists()


def test_one_training_step_runs_from_the_cpu_yaml_config(tmp_path: Path, monkeypatch) -> None:
    """configs/fcbv-cpu.yaml as shipped, pointed at a small dataset and an F_feat of its size
    (run from tmp_path: the config's relative checkpoint folder lands there)."""
    import yaml

    from fcbv.cli import main
    from fcbv.data.shards import ShardWriter

    root = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(tmp_path)
    pretrain = yaml.safe_load((root / "configs/pretrain-cpu.yaml").read_text())
    network = PointNet2Config(**pretrain["model"]["init_args"]["network"])
    features = export_features(FeatureExtractor(network), tmp_path / "f.pt")
    ShardWriter(tmp_path / "data").write(camera_consistent_transitions(10))
    args = ["fit", "--config", str(root / "configs/fcbv-cpu.yaml"), "--model.init_args.features", str(features),
            "--data.init_args.roots", f"[{tmp_path / 'data'}]", "--trainer.max_steps", "1", "--trainer.limit_val_batches", "1",
            "--trainer.logger", "lightning.pytorch.loggers.CSVLogger", "--trainer.logger.save_dir", str(tmp_path / "logs"), "--trainer.default_root_dir", str(tmp_path / "run"), "--trainer.enable_progress_bar", "false"]
    assert main(args) == 0
    checkpoints = list(tmp_path.rglob("last.ckpt"))
    loaded = FCBVNet.load_checkpoint(checkpoints[0]) if checkpoints else None
    assert loaded is not None and loaded.hparams["lambda_value"] == 2500.0
    # class_weights: balanced, computed at fit start from the training split and carried by the checkpoint
    from fcbv.data.datamodule import GarmentDataModule

    labels = {k: torch.as_tensor(v) for k, v in GarmentDataModule([str(tmp_path / "data")]).train_labels().items()}
    assert loaded.hparams["class_weights"] == "balanced"
    torch.testing.assert_close(loaded.w_class, balanced_class_weights(labels["primitive"], labels["reward"], labels["annotated"], 0.3))
    assert loaded.w_class.tolist() != [1.0] * 4


def _fling_batch(count: int = 4, n: int = 100) -> dict[str, torch.Tensor]:
    """Fling transitions (annotated, r = 1) whose targets are Gaussians at two cloud points,
    the only red points of otherwise grey clouds (so the target is learnable from the input)."""
    from fcbv.data.datamodule import gaussian_heatmap

    batch = fake_batch(count, n, seed=1)
    batch["colors"] = torch.full((count, n, 3), 0.5)
    batch["colors"][:, [3, 40]] = torch.tensor([1.0, 0.0, 0.0])
    batch["primitive"] = torch.zeros(count, dtype=torch.long)
    batch["reward"] = torch.ones(count)
    batch["annotated"] = torch.ones(count, dtype=torch.bool)
    batch["heatmap_valid"] = torch.zeros(count, len(HEADS), dtype=torch.bool)
    batch["heatmap_valid"][:, 0] = True
    batch["heatmaps"] = torch.zeros(count, len(HEADS), SIZE, SIZE)
    for i in range(count):
        centres = [batch["p1"][i].numpy(), batch["p2"][i].numpy()]
        batch["heatmaps"][i, 0] = torch.from_numpy(gaussian_heatmap(centres, SIZE, 1.5))
    return batch


def _top_q_distance(model: FCBVNet, batch: dict[str, torch.Tensor], top: int = 3) -> float:
    """Mean pixel distance from the ``top`` highest-Q Fling points to the nearer target."""
    with torch.no_grad():
        q = model(batch["points"], batch["colors"], batch["pixels"])["q"][:, 0]
    targets = torch.stack([batch["p1"], batch["p2"]], dim=1)  # (B, 2, 2)
    distance = torch.cdist(batch["pixels"], targets).min(-1).values  # (B, N)
    return distance.gather(1, q.topk(top, dim=-1).indices).mean().item()


def train_steps(model: FCBVNet, batch: dict[str, torch.Tensor], steps: int) -> None:
    """``steps`` optimiser steps of the model's whole loss on one batch."""
    optimizer = model.configure_optimizers()["optimizer"]
    model.train()
    for _ in range(steps):
        terms, _ = model.losses(batch)
        optimizer.zero_grad()
        terms["loss"].backward()
        optimizer.step()


def test_training_moves_the_highest_q_points_onto_the_grasp_points(features_file) -> None:
    """The whole loss with its default weights trains the Q maps through their image-plane
    projection: a few steps on four Fling transitions move the highest-Q points onto the
    annotated grasp points."""
    torch.manual_seed(0)
    model = FCBVNet(str(features_file), net=tiny_net())
    batch = _fling_batch()
    before = _top_q_distance(model.eval(), batch)
    train_steps(model, batch, 60)
    after = _top_q_distance(model.eval(), batch)
    assert after < 0.35 * before and after < 3.0, (before, after)


def _place_batch(count: int = 8, n: int = 120, sigma: float = 1.5) -> tuple[dict[str, torch.Tensor], list[int]]:
    """PickPlace transitions (annotated, r = 1) on a square garment, each placing on bare table
    2-6 sigma beyond the garment's outermost point on one side (as the oracle places), that point
    marked red and the pick point green (so the targets are learnable from the input); and the
    index of each item's point nearest to its place pixel."""
    from fcbv.data.datamodule import gaussian_heatmap

    g = torch.Generator().manual_seed(0)
    pixels = 8.0 + torch.rand(count, n, 2, generator=g) * 14.0  # the garment: [8, 22]^2 of the 32^2 plane
    colors = torch.full((count, n, 3), 0.5)
    batch = {"points": torch.cat([pixels / SIZE * 0.5, 0.02 * torch.rand(count, n, 1, generator=g)], -1), "colors": colors,
             "pixels": pixels, "primitive": torch.full((count,), PRIMITIVES.index(Primitive.PICK_PLACE)),
             "p1": torch.zeros(count, 2), "p2": torch.zeros(count, 2), "reward": torch.ones(count),
             "annotated": torch.ones(count, dtype=torch.bool), "heatmaps": torch.zeros(count, len(HEADS), SIZE, SIZE),
             "heatmap_valid": torch.zeros(count, len(HEADS), dtype=torch.bool)}
    nearest = []
    for i in range(count):
        axis, sign = (i % 4) // 2, 1 if i % 2 == 0 else -1
        edge = int((pixels[i, :, axis] * sign).argmax())
        place = pixels[i, edge].clone()
        place[axis] += sign * (2, 3, 4, 6)[i % 4] * sigma
        pick = int((pixels[i] - pixels[i].mean(0)).norm(dim=-1).argmin())
        batch["p1"][i], batch["p2"][i] = pixels[i, pick], place
        nearest.append(int((pixels[i] - place).norm(dim=-1).argmin()))
        colors[i, pick], colors[i, nearest[-1]] = torch.tensor([0.0, 1.0, 0.0]), torch.tensor([1.0, 0.0, 0.0])
        for head, centre in (("pick", batch["p1"][i]), ("place", place)):
            batch["heatmaps"][i, HEADS.index(head)] = torch.from_numpy(gaussian_heatmap([centre.numpy()], SIZE, sigma))
            batch["heatmap_valid"][i, HEADS.index(head)] = True
    return batch, nearest


def test_training_teaches_the_place_head_a_place_on_bare_table(features_file) -> None:
    """With the default heatmap loss a place target off the garment, where no point is, lands on
    the garment point next to it: a few steps move the highest place-Q point of every item onto
    it (the earlier "covered" loss sees only the target's tail there and needs about twice the
    steps; "image" had not moved it after 120)."""
    torch.manual_seed(0)
    model = FCBVNet(str(features_file), net=tiny_net(), class_weights=(1.0, 1.0, 1.0, 1.0))
    batch, nearest = _place_batch()
    train_steps(model, batch, 40)
    with torch.no_grad():
        q = model.eval()(batch["points"], batch["colors"], batch["pixels"])["q"][:, HEADS.index("place")]
    assert q.argmax(-1).tolist() == nearest


def test_loss_settings_are_declared_once_and_reach_both_networks(features_file) -> None:
    """FCBV-Net and Sim-SF take the loss settings of their base class: the same names and
    defaults land in both networks' hyper-parameters, a value passed to one is used, and a
    misspelt one is an error rather than a silent default."""
    import inspect

    from fcbv.models.fcbv_net import BimanualValueTask
    from fcbv.models.sim_sf import SimSF

    base = {name: p.default for name, p in inspect.signature(BimanualValueTask.__init__).parameters.items() if name != "self"}
    assert {"lambda_heatmap", "lambda_value", "lr"} <= set(base)
    for model, changed in ((SimSF(net=tiny_sim_sf_net(), lambda_value=3.0), {"lambda_value": 3.0}),
                           (FCBVNet(str(features_file), net=tiny_net(), lr=1e-3), {"lr": 1e-3})):
        assert {k: model.hparams[k] for k in base} == {**base, **changed}
    with pytest.raises(TypeError, match="lambda_valu"):
        SimSF(net=tiny_sim_sf_net(), lambda_valu=3.0)


SHIPPED = sorted((Path(__file__).parents[1] / "checkpoints" / "fcbv-cpu").glob("*/fcbv-cpu.ckpt"))


def test_the_zoo_ships_fcbv_cpu() -> None:
    assert SHIPPED


@pytest.mark.parametrize("checkpoint", SHIPPED, ids=lambda p: f"v{p.parent.name}")
def test_the_shipped_zoo_checkpoint_loads_with_every_hyper_parameter(checkpoint: Path) -> None:
    """Every shipped version of checkpoints/fcbv-cpu (some written before the loss settings
    moved to the base class) loads and keeps each stored hyper-parameter."""
    stored = torch.load(checkpoint, weights_only=True)["hyper_parameters"]
    model = FCBVNet.load_checkpoint(checkpoint)
    for key, value in stored.items():
        if not key.startswith("_") and key != "features":
            loaded = model.hparams[key]
            if key == "net":  # fields added since take their defaults
                defaults = vars(FCBVConfig())
                assert {k: v for k, v in loaded.items() if k not in value} == {k: defaults[k] for k in loaded if k not in value}
                loaded = {k: loaded[k] for k in value}
            assert (list(loaded) if isinstance(loaded, (list, tuple)) else loaded) == (
                list(value) if isinstance(value, (list, tuple)) else value), key


def _coverage_net() -> FCBVConfig:
    net = tiny_net()
    net.coverage_mlp = [16]
    return net


def test_the_coverage_head_regresses_each_states_coverage(features_file) -> None:
    """``coverage (B,)`` beside the other outputs; its loss term is the MSE against the batch's
    ``coverage_before``, weighted by ``lambda_coverage``; trained alone, the head fits four states."""
    torch.manual_seed(0)
    model = FCBVNet(str(features_file), net=_coverage_net(), lambda_coverage=100.0)
    batch = fake_batch()
    out = model(batch["points"], batch["colors"], batch["pixels"])
    assert out["coverage"].shape == (4,)
    torch.manual_seed(1)  # the value term draws random pairs
    terms, out = model.losses(batch)
    torch.testing.assert_close(terms["coverage"], F.mse_loss(out["coverage"], batch["coverage_before"]))
    without = FCBVNet(str(features_file), net=tiny_net())
    without.load_state_dict({k: v for k, v in model.state_dict().items() if not k.startswith("coverage_head.")})
    torch.manual_seed(1)
    plain, _ = without.losses(batch)
    torch.testing.assert_close(terms["loss"], plain["loss"] + 100.0 * terms["coverage"])
    model.hparams.trainable, model.hparams.lr = ["coverage_head"], 1e-2
    model.start_fine_tuning()
    before = terms["coverage"].item()
    train_steps(model, batch, 100)
    with torch.no_grad():
        assert model.eval().losses(batch)[0]["coverage"].item() < 0.05 * before


def test_a_coverage_head_and_its_loss_weight_come_together(features_file) -> None:
    with pytest.raises(ValueError, match="coverage head .* lambda_coverage is 0"):
        FCBVNet(str(features_file), net=_coverage_net())
    with pytest.raises(ValueError, match="lambda_coverage is 1.0 but the network has no coverage head"):
        FCBVNet(str(features_file), net=tiny_net(), lambda_coverage=1.0)


def test_fine_tuning_fits_only_the_trainable_head_onto_a_trained_network(features_file, tmp_path: Path) -> None:
    """``init_weights`` + ``trainable: [coverage_head]``: a fit starts from the trained network,
    moves the new head only and leaves every other weight and batch-norm statistic as it was,
    so the network's outputs but the coverage are those of the checkpoint it started from."""
    import lightning as L

    base, path = trained_checkpoint(features_file, tmp_path / "base.ckpt", steps=2)
    model = FCBVNet(str(features_file), net=_coverage_net(), lambda_coverage=100.0, init_weights=str(path),
                    trainable=["coverage_head"])
    fresh_head = {k: v.clone() for k, v in model.coverage_head.state_dict().items()}
    items = [{k: v[i] for k, v in fake_batch(seed=3).items()} for i in range(4)]
    L.Trainer(max_steps=5, accelerator="cpu", logger=False, enable_checkpointing=False, enable_progress_bar=False,
              enable_model_summary=False, limit_val_batches=0).fit(model, torch.utils.data.DataLoader(items, batch_size=2))
    start = FCBVNet.load_checkpoint(path).state_dict()
    after = model.state_dict()
    for key, value in start.items():
        if key != "w_class":  # recomputed from each fit's labels; it weighs the class loss only
            torch.testing.assert_close(after[key], value, rtol=0, atol=0, msg=key)
    assert any(not torch.equal(after[f"coverage_head.{k}"], v) for k, v in fresh_head.items())
    assert all(p.requires_grad == n.startswith("coverage_head.") for n, p in model.named_parameters())
    model.train()
    assert not model.decoder.training and model.coverage_head.training
    batch = fake_batch()
    a = FCBVNet.load_checkpoint(path)(batch["points"], batch["colors"], batch["pixels"])
    b = model.eval()(batch["points"], batch["colors"], batch["pixels"])
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0, msg=key)


def test_fine_tuning_settings_that_cannot_work_are_clear_errors(features_file, tmp_path: Path) -> None:
    _, path = trained_checkpoint(features_file, tmp_path / "base.ckpt")
    model = FCBVNet(str(features_file), net=_coverage_net(), lambda_coverage=1.0, init_weights=str(path), trainable=["decoder"])
    with pytest.raises(ValueError, match=r"base.ckpt: does not fit this network \(modules without weights that do not train: \['coverage_head'\]"):
        model.start_fine_tuning()
    model = FCBVNet(str(features_file), net=tiny_net(), trainable=["coverage_head"])
    with pytest.raises(ValueError, match=r"trainable names modules this network lacks: \['coverage_head'\]"):
        model.start_fine_tuning()
    with pytest.raises(ValueError, match="trainable must be None or a non-empty list"):
        FCBVNet(str(features_file), net=tiny_net(), trainable="decoder")


@pytest.mark.parametrize("trainable, kept", [(["pair_head"], {"value"}), (["coverage_head"], {"coverage"}),
                                             (["primitive_head", "pair_head"], {"value", "class"})])
def test_a_training_step_leaves_out_the_loss_terms_no_trainable_module_reaches(features_file, trainable, kept) -> None:
    """With ``trainable``, a training step computes only the loss groups that reach a module
    that trains: the others have no gradient, so the trained modules get the very gradients of
    the whole loss, and the validation step still reports every term."""
    torch.manual_seed(0)
    model = FCBVNet(str(features_file), net=_coverage_net(), lambda_coverage=100.0, trainable=trainable)
    model.start_fine_tuning()
    assert model.trained_terms() == kept
    batch = fake_batch()
    grads = []
    for terms_wanted in (None, model.trained_terms()):
        model.zero_grad()
        torch.manual_seed(1)  # the value term draws random pairs
        terms, _ = model.losses(batch, terms_wanted)
        terms["loss"].backward()
        grads.append({n: p.grad.clone() for n, p in model.named_parameters() if p.requires_grad})
    assert grads[0].keys() == grads[1].keys() and grads[0]
    for name in grads[0]:
        torch.testing.assert_close(grads[1][name], grads[0][name], msg=name)
    torch.manual_seed(1)
    partial, _ = model.losses(batch, model.trained_terms())
    names = {"value": {"value"}, "class": {"class"}, "coverage": {"coverage"}}
    assert set(partial) == {"loss"} | set().union(*(names[t] for t in kept))
    full, _ = model.losses(batch)
    assert {"heatmap_fling", "value", "class", "coverage", "loss"} <= set(full)
    assert FCBVNet(str(features_file), net=tiny_net()).trained_terms() is None  # everything trains
