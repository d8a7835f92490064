"""F_feat, the contrastive losses, the pre-trainer and freezing."""

from __future__ import annotations

import math
from pathlib import Path

import lightning as L
import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from fcbv.models.pointnet2 import PointNet2Config
from fcbv.models.features import (
    FeatureExtractor, FeaturePretrainer, canonical_regression_loss, export_features, info_nce, info_nce_dense, load_frozen_features, match_accuracy,
    sample_correspondences,
)
from fakes import SheetPairs, tiny_network, turn_about_z


def test_info_nce_equals_its_closed_form() -> None:
    a = torch.tensor([[1.0, 0.0]])
    p = torch.tensor([[0.6, 0.8]])
    n = torch.tensor([[[0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]]])
    valid = torch.tensor([[True, True, False]])  # the third (identical to the anchor) is filtered
    t = 0.5
    expected = -math.log(math.exp(0.6 / t) / (math.exp(0.6 / t) + math.exp(0.0 / t) + math.exp(-1.0 / t)))
    assert info_nce(a, p, n, valid, t).item() == pytest.approx(expected, rel=1e-6)
    # with every negative valid the identical one counts too
    expected_all = -math.log(math.exp(1.2) / (math.exp(1.2) + 1.0 + math.exp(-2.0) + math.exp(2.0)))
    assert info_nce(a, p, n, torch.ones(1, 3, dtype=torch.bool), t).item() == pytest.approx(expected_all, rel=1e-6)


def test_dense_info_nce_equals_its_closed_form_over_every_point_of_b() -> None:
    anchor = torch.tensor([[[1.0, 0.0]]])
    features_b = torch.tensor([[[0.6, 0.8], [0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]]])
    positive = torch.tensor([[0]])
    valid = torch.tensor([[[True, True, True, False]]])  # the fourth is too near the anchor canonically
    t = 0.5
    expected = -math.log(math.exp(0.6 / t) / (math.exp(0.6 / t) + math.exp(0.0 / t) + math.exp(-1.0 / t)))
    assert info_nce_dense(anchor, features_b, positive, valid, t).item() == pytest.approx(expected, rel=1e-6)
    # the positive is the numerator once, even where the mask would also count it as a negative
    assert info_nce_dense(anchor, features_b, positive, valid, t).item() == pytest.approx(
        info_nce(anchor[0], features_b[0, :1], features_b[0, 1:3][None], torch.ones(1, 2, dtype=torch.bool), t).item(), rel=1e-6)


def test_correspondences_follow_canonical_coordinates() -> None:
    canonical_a = torch.tensor([[[0.1, 0.1, 0.0], [0.9, 0.9, 0.0], [0.5, 0.5, 1.0]]])
    canonical_b = torch.tensor([[[0.5, 0.5, 0.0], [0.9, 0.88, 0.0], [0.11, 0.1, 0.0]]])  # no back side visible
    c = sample_correspondences(canonical_a, canonical_b, anchors=64, negatives=4, match_max_distance=0.03,
                               negative_min_distance=0.1, side_weight=1.0, generator=torch.Generator().manual_seed(0))
    expected = {0: 2, 1: 1}
    for anchor, positive, valid in zip(c["anchor"][0].tolist(), c["positive"][0].tolist(), c["anchor_valid"][0].tolist()):
        if anchor == 2:
            assert not valid  # a back point has no counterpart when only the front is seen
        else:
            assert valid and positive == expected[anchor]
    # negatives of a visible anchor never include its correspondence
    clash = c["negative_valid"] & (c["negative"] == c["positive"][..., None]) & c["anchor_valid"][..., None]
    assert not clash.any()


def test_match_accuracy_counts_matches_within_the_threshold() -> None:
    points_b = torch.tensor([[[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.5, 0.0, 0.0]]])
    features_b = torch.eye(3)[None]
    features_a = torch.tensor([[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]])  # match b1 and b2
    anchor, positive = torch.tensor([[0, 1]]), torch.tensor([[0, 0]])  # both truly b0
    acc = match_accuracy(features_a, features_b, points_b, anchor, positive, torch.ones(1, 2, dtype=torch.bool),
                         torch.tensor([[0.03, 0.01]]))
    assert acc.tolist() == [[0.5, 0.0]]


def test_feature_extractor_is_unit_norm_translation_invariant_and_checks_input() -> None:
    torch.manual_seed(0)
    f = FeatureExtractor(tiny_network(), use_rgb=False).eval()
    pts = torch.rand(2, 100, 3)
    out = f(pts)
    assert out.shape == (2, 100, 16)
    torch.testing.assert_close(out.norm(dim=-1), torch.ones(2, 100))
    torch.testing.assert_close(f(pts + torch.tensor([0.3, -0.2, 0.0])), out, atol=1e-5, rtol=0)
    with pytest.raises(ValueError, match=r"points must be \(B, N, 3\)"):
        f(torch.rand(100, 2))
    with pytest.raises(ValueError, match="use_rgb=True gives 6 input channels"):
        FeatureExtractor(tiny_network(in_channels=3), use_rgb=True)
    with pytest.raises(ValueError, match="pass colors"):
        FeatureExtractor(tiny_network(in_channels=6), use_rgb=True)(pts)


def test_principal_frame_features_ignore_the_garment_s_turn(tmp_path: Path) -> None:

    torch.manual_seed(0)
    pts = torch.rand(2, 100, 3) * torch.tensor([0.6, 0.3, 0.02])
    pts[..., 0] = pts[..., 0].square()  # skewed: a well-defined frame
    framed = FeatureExtractor(tiny_network(), principal_frame=True).eval()
    plain = FeatureExtractor(tiny_network()).eval()
    plain.load_state_dict(framed.state_dict())
    torch.testing.assert_close(framed(turn_about_z(pts, 1.9)), framed(pts), atol=1e-4, rtol=0)
    assert (plain(turn_about_z(pts, 1.9)) - plain(pts)).abs().max() > 1e-2
    loaded = load_frozen_features(export_features(framed, tmp_path / "framed.pt"))
    assert loaded.extractor.principal_frame
    torch.testing.assert_close(loaded(pts), framed(pts))
    payload = torch.load(tmp_path / "framed.pt", weights_only=True)
    del payload["principal_frame"]  # an export from before the option
    torch.save(payload, tmp_path / "old.pt")
    assert not load_frozen_features(tmp_path / "old.pt").extractor.principal_frame


@pytest.mark.parametrize("negatives", [32, None], ids=["sampled", "every-point"])
def test_pretraining_overfits_a_tiny_pool(negatives: int | None) -> None:
    """Correspondence accuracy goes from chance to near 1 on two deformations of a sheet:
    within 10 % of its size (5 cm) and within 3 cm (about one point spacing), with sampled
    negatives and with every point of the other cloud as a negative."""
    L.seed_everything(0)
    network = PointNet2Config(
        in_channels=3,
        set_abstractions=[dict(samples=32, radius=0.3, neighbours=8, mlp=[32, 32]), dict(samples=8, radius=0.6, neighbours=8, mlp=[32, 64])],
        global_mlp=[64, 64], propagations=[dict(k=1, mlp=[64]), dict(k=3, mlp=[64]), dict(k=3, mlp=[32])], head=[32, 16],
    )
    model = FeaturePretrainer(network=network, anchors=64, negatives=negatives, lr=3e-3, match_max_distance=0.05,
                              negative_min_distance=0.03)
    data = SheetPairs()
    batch = next(iter(DataLoader(data, batch_size=len(data))))
    c = sample_correspondences(batch["canonical_a"], batch["canonical_b"], 128, 1, 0.05, 0.1, 1.0, torch.Generator().manual_seed(1))
    thresholds = torch.tensor([[0.05, 0.03]]).expand(len(data), 2)

    def accuracy() -> list[float]:
        model.eval()
        with torch.no_grad():
            fa, fb = model._pair_features(batch)
        return match_accuracy(fa, fb, batch["points_b"], c["anchor"], c["positive"], c["anchor_valid"], thresholds).mean(0).tolist()

    before = accuracy()
    trainer = L.Trainer(max_epochs=150, accelerator="cpu", logger=False, enable_checkpointing=False,
                        enable_progress_bar=False, enable_model_summary=False)
    trainer.fit(model, DataLoader(data, batch_size=4, shuffle=True))
    after = accuracy()
    assert before[0] < 0.4 and before[1] < 0.2, before
    assert after[0] > 0.9 and after[1] > 0.7, (before, after)


def test_pretraining_can_start_from_an_export(tmp_path: Path) -> None:
    """``init_features`` starts from an exported F_feat's weights (a curriculum stage) and
    refuses one of another network."""
    torch.manual_seed(0)
    first = FeaturePretrainer(network=tiny_network())
    path = export_features(first, tmp_path / "stage1.pt")
    torch.manual_seed(1)
    second = FeaturePretrainer(network=tiny_network(), init_features=str(path))
    pts = torch.rand(2, 64, 3)
    first.eval(), second.eval()
    torch.testing.assert_close(second(pts), first(pts))
    assert all(p.requires_grad for p in second.parameters())  # it trains on, unlike a frozen F_feat
    with pytest.raises(ValueError, match="differs from this pre-trainer"):
        FeaturePretrainer(network=tiny_network(out=8), init_features=str(path))


def test_exported_features_load_frozen(tmp_path: Path) -> None:
    torch.manual_seed(0)
    model = FeaturePretrainer(network=tiny_network())
    path = export_features(model, tmp_path / "f_feat.pt")
    frozen = load_frozen_features(path)
    pts = torch.rand(2, 64, 3)
    model.eval()
    torch.testing.assert_close(frozen(pts), model(pts))
    assert not any(p.requires_grad for p in frozen.parameters())
    # a parent module in training mode does not put F_feat's batch norms back into training
    wrapper = torch.nn.Sequential(frozen).train()
    assert not frozen.extractor.training
    out = frozen(pts)
    assert not out.requires_grad
    # an optimizer over the trainable parameters of a model holding it gets none of F_feat's
    head = torch.nn.Linear(16, 1)
    holder = torch.nn.ModuleDict({"features": frozen, "head": head})
    optimizer = torch.optim.Adam([p for p in holder.parameters() if p.requires_grad])
    head(out).sum().backward()
    optimizer.step()
    assert all(p.grad is None for p in frozen.parameters())
    assert sum(len(optimizer.state[p]) for p in frozen.parameters()) == 0
    del wrapper


def test_loading_a_bad_features_file_names_it(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no such F_feat export"):
        load_frozen_features(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="junk.pt: not a readable F_feat export"):
        load_frozen_features(tmp_path / "junk.pt")
    torch.save({"format": "other"}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="other.pt: not an F_feat export"):
        load_frozen_features(tmp_path / "other.pt")


def test_pretrainer_checkpoint_exports_through_the_cli(tmp_path: Path) -> None:
    """fit writes a checkpoint that loads with weights_only; ``fcbv features export`` turns it
    into an F_feat that gives the same features, frozen."""
    from fcbv.cli import main

    torch.manual_seed(0)
    model = FeaturePretrainer(network=tiny_network())
    trainer = L.Trainer(max_steps=1, accelerator="cpu", logger=False, enable_checkpointing=False,
                        enable_progress_bar=False, enable_model_summary=False)
    trainer.fit(model, DataLoader(SheetPairs(count=64, items=2), batch_size=2))
    trainer.save_checkpoint(tmp_path / "pre.ckpt")
    assert main(["features", "export", "--ckpt", str(tmp_path / "pre.ckpt"), "--out", str(tmp_path / "f.pt")]) == 0
    frozen = load_frozen_features(tmp_path / "f.pt")
    pts = torch.rand(1, 64, 3)
    model.eval()
    torch.testing.assert_close(frozen(pts), model(pts))
    assert main(["features", "export", "--ckpt", str(tmp_path / "nope.ckpt"), "--out", str(tmp_path / "g.pt")]) == 2


def _folded_sheet_clouds(points: int = 3000) -> tuple[torch.Tensor, torch.Tensor]:
    """Canonical coordinates ``(1, N, 3)`` of what the camera sees of a hand-made sheet flat
    (state A) and with its right third (u > 2/3) folded over onto the middle third (state B):
    in B the middle third (1/3 < u < 2/3) is hidden under the flap, the rest is visible."""
    from cloth_fixtures import SIDE, single_sheet
    from fcbv.sim.batch import GarmentBatch
    from fcbv.sim.camera import Camera, CameraConfig

    sheet = single_sheet(cells=30, garment_id=0)
    hinge = (2.0 / 3.0 - 0.5) * SIDE
    folded = sheet.vertices.copy()
    flap = folded[:, 0] > hinge + 1e-6
    folded[flap, 0] = 2.0 * hinge - folded[flap, 0]  # mirrored about the fold line
    folded[flap, 2] = 0.01  # lying on the middle third
    camera = Camera(CameraConfig(num_points=points), device="cpu")
    batch = GarmentBatch.from_garments([sheet, sheet])
    obs = camera.observe(batch, np.concatenate([sheet.vertices, folded]), [np.random.default_rng(s) for s in (0, 1)])
    return tuple(torch.from_numpy(o.canonical)[None] for o in obs)


def test_tolerant_matching_keeps_exact_matches_and_maps_hidden_points_to_the_nearest_visible_one() -> None:
    flat, folded = _folded_sheet_clouds()
    u_seen = folded[0, :, 0]
    assert not ((u_seen > 0.36) & (u_seen < 0.64)).any()  # the middle third is hidden in B
    tolerance = 0.1
    args = dict(anchors=4000, negatives=None, match_max_distance=0.03, negative_min_distance=0.1, side_weight=1.0)
    strict = sample_correspondences(flat, folded, generator=torch.Generator().manual_seed(0), **args)
    tolerant = sample_correspondences(flat, folded, generator=torch.Generator().manual_seed(0), match_tolerance=tolerance, **args)
    u = flat[0, tolerant["anchor"][0], 0]
    visible, hidden = (u < 0.30) | (u > 0.70), (u > 0.36) & (u < 0.64)
    # exact matches stay exact: the same positives, flagged exact and trained on either way
    assert tolerant["anchor_exact"][0, visible].all() and tolerant["anchor_valid"][0, visible].all()
    assert torch.equal(tolerant["anchor_exact"], strict["anchor_exact"]) and torch.equal(tolerant["positive"], strict["positive"])
    assert torch.equal(strict["anchor_valid"], strict["anchor_exact"])  # without tolerance hidden points are dropped
    assert not strict["anchor_valid"][0, hidden].any()
    # a hidden point's stand-in is the nearest point B shows (brute force), within the cap
    anchor_canonical = flat[0, tolerant["anchor"][0]]
    gap = torch.cdist(anchor_canonical, folded[0])
    stand_in = tolerant["anchor_valid"][0] & ~tolerant["anchor_exact"][0]
    assert (stand_in & hidden).sum() > 100
    chosen = gap.gather(1, tolerant["positive"][0][:, None])[:, 0]
    torch.testing.assert_close(chosen[stand_in], gap.min(1).values[stand_in])
    assert (chosen[stand_in] <= tolerance).all() and (chosen[stand_in] > 0.03).all()
    # stand-ins sit at the hidden band's edges: the seen left third or the flap's fold line
    seen_u = folded[0, tolerant["positive"][0][stand_in & hidden], 0]
    assert ((seen_u < 0.36) | (seen_u > 0.64)).all()
    # nothing beyond the cap is matched: the middle of the hidden band stays unmatched
    far = (u > 1 / 3 + tolerance + 0.02) & (u < 2 / 3 - tolerance - 0.02)
    assert far.sum() > 50 and not tolerant["anchor_valid"][0, far].any()
    # no negative of a stand-in lies near it: neither within the exclusion radius of the anchor nor of the stand-in
    near_stand_in = torch.cdist(folded[0, tolerant["positive"][0]], folded[0]) <= 0.1
    assert not (tolerant["negative_valid"][0] & near_stand_in).any()
    assert not (tolerant["negative_valid"][0] & (gap <= 0.1)).any()


def test_tolerant_matching_with_sampled_negatives_and_its_bounds() -> None:
    flat, folded = _folded_sheet_clouds(points=1500)
    c = sample_correspondences(flat, folded, anchors=500, negatives=64, match_max_distance=0.03, negative_min_distance=0.1,
                               side_weight=1.0, generator=torch.Generator().manual_seed(2), match_tolerance=0.1)
    from_positive = (folded[0, c["negative"][0]] - folded[0, c["positive"][0]][:, None]).norm(dim=-1)
    assert not (c["negative_valid"][0] & (from_positive <= 0.1)).any() and c["negative_valid"].any()
    assert (c["anchor_valid"] & ~c["anchor_exact"]).any()
    with pytest.raises(ValueError, match="match_tolerance"):
        FeaturePretrainer(network=tiny_network(), match_max_distance=0.03, match_tolerance=0.01)


@pytest.mark.parametrize("negatives", [8, None])
def test_pretrainer_trains_on_stand_ins_only_when_tolerant(negatives: int | None) -> None:
    """With ``match_tolerance`` the loss also counts the anchors hidden in B (another loss than
    the exact-match one), and a training step runs with sampled or dense negatives."""
    flat, folded = _folded_sheet_clouds(points=600)
    batch = {"points_a": flat * 0.4, "points_b": folded * 0.4, "colors_a": torch.zeros_like(flat),
             "colors_b": torch.zeros_like(folded), "canonical_a": flat, "canonical_b": folded,
             "same_garment": torch.tensor([True])}
    losses = {}
    for tolerance in (None, 0.1):
        torch.manual_seed(0)
        model = FeaturePretrainer(network=tiny_network(), anchors=128, negatives=negatives, match_tolerance=tolerance)
        losses[tolerance] = model._losses(batch, "train")
        losses[tolerance].backward()
        assert torch.isfinite(losses[tolerance])
    assert losses[None].item() != pytest.approx(losses[0.1].item())


def test_canonical_regression_loss_is_the_side_weighted_l1() -> None:
    predicted = torch.tensor([[[0.1, 0.2, 1.0], [0.5, 0.5, -1.0]]])
    truth = torch.tensor([[[0.4, 0.6, 1.0], [0.5, 0.5, 1.0]]])
    loss, uv_error = canonical_regression_loss(predicted, truth, side_weight=0.5)
    assert loss.item() == pytest.approx(((0.3 + 0.4) + 0.5 * 2.0) / 2)
    assert uv_error.item() == pytest.approx(0.5 / 2)


def test_canonical_term_teaches_the_features_where_points_lie(tmp_path: Path) -> None:
    """With ``lambda_canonical`` the probe's (u, v) error on a sheet's deformations falls far below
    what constant guessing gives, and the probe leaves the export: F_feat alone, same features,
    and a pre-trainer without the term has no probe (so earlier checkpoints load unchanged)."""
    L.seed_everything(0)
    assert FeaturePretrainer(network=tiny_network()).canonical_probe is None
    with pytest.raises(ValueError, match="lambda_canonical"):
        FeaturePretrainer(network=tiny_network(), lambda_canonical=-1.0)
    model = FeaturePretrainer(network=tiny_network(), lambda_cd=0.0, lambda_co=0.0, lambda_canonical=1.0, lr=3e-3)
    data = SheetPairs(count=64, items=4)
    batch = next(iter(DataLoader(data, batch_size=len(data))))
    canonical = torch.cat([batch["canonical_a"], batch["canonical_b"]])
    guess = (canonical[..., :2] - canonical[..., :2].mean(dim=(0, 1))).norm(dim=-1).mean().item()

    def uv_error() -> float:
        model.eval()
        with torch.no_grad():
            fa, fb = model._pair_features(batch)
            return canonical_regression_loss(model.canonical_probe(torch.cat([fa, fb])), canonical, 1.0)[1].item()

    trainer = L.Trainer(max_epochs=100, accelerator="cpu", logger=False, enable_checkpointing=False,
                        enable_progress_bar=False, enable_model_summary=False)
    trainer.fit(model, DataLoader(data, batch_size=4, shuffle=True))
    after = uv_error()
    assert after < 0.4 * guess, (after, guess)
    frozen = load_frozen_features(export_features(model, tmp_path / "f.pt"))
    pts = batch["points_a"][:1]
    torch.testing.assert_close(frozen(pts), model(pts))
    assert not any("probe" in k for k in frozen.state_dict())
