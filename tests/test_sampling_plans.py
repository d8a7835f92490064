"""Sampling plans: FPS indices drawn per item in the DataModule equal the model's own, leave the
losses unchanged, reach the model through a fit, and come out of worker processes."""

from __future__ import annotations

from pathlib import Path

import lightning as L
import numpy as np
import pytest
import torch

from fcbv.data.augment import AugmentConfig, sample_pixel_transform, transform_points
from fcbv.data.datamodule import GarmentDataModule, TransitionConfig
from fcbv.data.shards import ShardWriter
from fcbv.models.fcbv_net import FCBVNet
from fcbv.models.ops import centred_frame, farthest_point_sample
from fcbv.models.plans import NetworkPlan, SamplingPlan
from fcbv.models.numpy_fps import farthest_point_sample as numpy_fps
from fakes import camera_consistent_transitions, tiny_net


@pytest.fixture(scope="module")
def dataset_root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("transitions")
    ShardWriter(root).write(camera_consistent_transitions(10))  # 64 points each, 192 px images
    return root


def data_module(root: Path, model: FCBVNet | None = None, **kw) -> GarmentDataModule:
    """8 training items of 48 of the 64 points (subsampled and augmented per item)."""
    dm = GarmentDataModule(str(root), batch_size=4, transitions=TransitionConfig(num_points=48), **kw)
    dm.setup("fit")
    if model is not None:
        dm.use_sampling_plan(model.sampling_plan())
    return dm


def own_samples(model: FCBVNet, batch: dict[str, torch.Tensor]) -> dict[str, list[torch.Tensor]]:
    """What the model draws itself on ``batch`` (the clouds forward_batch hands each network)."""
    out = {"decoder_samples": model.decoder.trunk.sample_indices(centred_frame(batch["points"]))}
    extractor = getattr(model.features, "extractor", None)
    if extractor is not None:
        cloud = batch["feature_points"] if model.hparams.features_frame == "observed" else batch["points"]
        out["feature_samples"] = extractor.network.sample_indices(centred_frame(cloud, extractor.principal_frame))
    return out


def model_for(request, features: str, **kw) -> FCBVNet:
    if features == "xyz":
        return FCBVNet(net=tiny_net(feature_dim=3), input_features="xyz", **kw)
    return FCBVNet(str(request.getfixturevalue(features)), net=tiny_net(), **kw)


@pytest.mark.parametrize("features, frame", [("features_file", "observed"), ("features_file", "augmented"),
                                             ("framed_features_file", "observed"), ("xyz", "observed")])
def test_plans_are_the_samples_the_model_draws_itself(dataset_root: Path, request, features: str, frame: str) -> None:
    model = model_for(request, features, features_frame=frame)
    batch = next(iter(data_module(dataset_root, model).train_dataloader()))
    assert not torch.equal(batch["points"], batch["feature_points"])  # augmented: the two clouds differ
    expected = own_samples(model, batch)
    assert set(k for k in batch if k.endswith("_samples")) == set(expected)
    for key, levels in expected.items():
        assert [tuple(t.shape) for t in batch[key]] == [(4, 32), (4, 8)]
        for got, want in zip(batch[key], levels):
            assert got.dtype == torch.int64 and torch.equal(got, want), key


def test_losses_with_the_plan_equal_losses_without(dataset_root: Path, features_file: Path, monkeypatch) -> None:
    torch.manual_seed(0)
    model = FCBVNet(str(features_file), net=tiny_net())
    batch = next(iter(data_module(dataset_root, model).train_dataloader()))
    unplanned = {k: v for k, v in batch.items() if not k.endswith("_samples")}
    torch.manual_seed(1)
    without, out_without = model.losses(unplanned)
    monkeypatch.setattr("fcbv.models.pointnet2.farthest_point_sample", _no_fps)  # the plan is all it samples with
    torch.manual_seed(1)
    with_plan, out_with = model.losses(batch)
    for key in without:
        torch.testing.assert_close(with_plan[key], without[key], rtol=1e-6, atol=1e-7, msg=key)
    torch.testing.assert_close(out_with["q"], out_without["q"], rtol=1e-6, atol=1e-7)


def _no_fps(*args, **kwargs):
    raise AssertionError("the model ran farthest-point sampling although the batch had a plan")


def test_a_plan_of_the_wrong_network_is_an_error(dataset_root: Path, features_file: Path) -> None:
    model = FCBVNet(str(features_file), net=tiny_net())
    batch = next(iter(data_module(dataset_root, model).train_dataloader()))
    batch["decoder_samples"] = batch["decoder_samples"][:1]
    with pytest.raises(ValueError, match="decoder_samples: 1 levels of samples for a network of 2"):
        model.losses(batch)
    batch["decoder_samples"] = [batch["feature_samples"][0][:, :16], batch["feature_samples"][1]]
    with pytest.raises(ValueError, match=r"decoder_samples\[0\]: samples of shape \(4, 16\), expected \(4, 32\)"):
        model.losses(batch)


@pytest.mark.parametrize("sampling_plans", [True, False])
def test_a_fit_hands_the_plan_to_the_data_module(dataset_root: Path, features_file: Path, monkeypatch,
                                                 sampling_plans: bool) -> None:
    """Through ``Trainer.fit``, FCBVNet.setup hands the plan over and neither training nor
    validation samples in the model; with ``transitions.sampling_plans: false`` the model
    samples as before."""
    calls = []

    def counting_fps(pos, count):
        calls.append(count)
        return farthest_point_sample(pos, count)

    monkeypatch.setattr("fcbv.models.pointnet2.farthest_point_sample", counting_fps)
    model = FCBVNet(str(features_file), net=tiny_net())
    dm = GarmentDataModule(str(dataset_root), batch_size=4,
                           transitions=TransitionConfig(num_points=48, sampling_plans=sampling_plans))
    trainer = L.Trainer(max_steps=1, accelerator="cpu", logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, limit_val_batches=1, num_sanity_val_steps=1,
                        reload_dataloaders_every_n_epochs=1)
    trainer.fit(model, datamodule=dm)
    assert (dm.sampling_plan is not None) == sampling_plans
    assert (calls == []) == sampling_plans


def test_a_loader_with_two_workers_yields_plans(dataset_root: Path, features_file: Path) -> None:
    model = FCBVNet(str(features_file), net=tiny_net())
    dm = data_module(dataset_root, model, num_workers=2)
    batches = list(dm.train_dataloader()) + list(dm.val_dataloader())
    assert len(batches) == 3
    for batch in batches:
        for key, levels in own_samples(model, batch).items():
            assert all(torch.equal(got, want) for got, want in zip(batch[key], levels)), key


def test_networks_reading_one_cloud_share_their_common_levels() -> None:
    """Validation items are not augmented, so F_feat's and the decoder's clouds are equal and
    their common levels are sampled once; the shared result is what each would draw alone."""
    cloud = torch.rand(64, 3, generator=torch.Generator().manual_seed(2))
    plan = SamplingPlan({"feature_samples": NetworkPlan("feature_points", (32, 8)),
                         "decoder_samples": NetworkPlan("points", (32, 8, 4))})
    out = plan.item({"points": cloud, "feature_points": cloud.clone()})
    alone = SamplingPlan({"decoder_samples": NetworkPlan("points", (32, 8, 4))}).item({"points": cloud})
    assert all(torch.equal(a, b) for a, b in zip(out["feature_samples"], out["decoder_samples"][:2]))
    assert all(torch.equal(a, b) for a, b in zip(out["decoder_samples"], alone["decoder_samples"]))
    with pytest.raises(ValueError, match="cloud must be one of"):
        NetworkPlan("colors", (8,))


# ------------------------------------------------------------------ invariance of FPS
def garment_like(count: int = 256, seed: int = 0) -> np.ndarray:
    """A cloud shaped like a garment on the table: 0.5 m across, up to 8 cm high."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.25, 0.25, (count, 2)), rng.uniform(0.0, 0.08, count)]).astype(np.float32)


def fps_indices(points: np.ndarray, count: int = 64) -> list[int]:
    """FPS as the value decoder draws it: of the centred cloud, from point 0."""
    return farthest_point_sample(centred_frame(torch.from_numpy(points)[None]), count)[0].tolist()


def augmentation(scale: float, turns: bool, flips: bool, seed: int) -> np.ndarray:
    config = AugmentConfig(scale=(scale, scale), rotation=(-np.pi, np.pi) if turns else (0.0, 0.0),
                           flip_probability=0.5 if flips else 0.0)
    return sample_pixel_transform(np.random.default_rng(seed), config)


@pytest.mark.parametrize("seed", range(6))
def test_fps_is_unchanged_by_the_augmentation_s_turns_and_mirrors(seed: int) -> None:
    """Turns about z and mirrors are isometries: the same indices from the same start point
    (here exactly; in general up to float near-ties, since a turned coordinate is rounded)."""
    cloud = garment_like(seed=seed)
    assert fps_indices(transform_points(cloud, augmentation(1.0, turns=True, flips=True, seed=seed))) == fps_indices(cloud)
    mirrored = transform_points(cloud, np.diag([-1.0, 1.0]))  # exact in float: signs only
    assert fps_indices(mirrored) == fps_indices(cloud)


def test_fps_is_unchanged_by_a_uniform_scale_but_not_by_the_augmentation_s_xy_scale() -> None:
    """Scaling all three axes keeps which point is farthest, but the augmentation scales x and y
    only (z is the height above the table), which can change it: why plans are drawn from the
    augmented cloud, per item, and not once per transition."""
    cloud = garment_like()
    for s in (0.8, 1.2):
        assert fps_indices(cloud * np.float32(s)) == fps_indices(cloud)
    # from point 0, point 1 is farther (1 m vs 0.95 m) until x and y shrink by 0.8 (0.8 m)
    corner = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.95]], np.float32)
    assert fps_indices(corner, 2) == [0, 1]
    assert fps_indices(transform_points(corner, augmentation(0.8, turns=False, flips=False, seed=0)), 2) == [0, 2]


def test_fps_is_deterministic_start_at_point_0_and_first_index_on_ties() -> None:
    """Exact ties (four points 1 m from the start) go to the first index, in torch and in the
    numpy FPS that draws the plans alike."""
    cross = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], np.float32)
    torch_order = farthest_point_sample(torch.from_numpy(cross)[None], 5)[0].tolist()
    assert torch_order[:2] == [0, 1] and numpy_fps(cross[None], 5)[0].tolist() == torch_order
