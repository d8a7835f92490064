"""GarmentDataModule (transitions): split, targets, and augmentation consistency."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from fcbv.data.augment import AugmentConfig, sample_pixel_transform, transform_image, transform_pixels
from fcbv.data.datamodule import HEADS, GarmentDataModule, TransitionConfig, gaussian_heatmap
from fcbv.data.shards import ShardWriter
from fcbv.sim.camera import Camera, CameraConfig
from fakes import camera_consistent_transitions, small_collect_config

SIZE = 192



@pytest.fixture()
def dataset_root(tmp_path: Path) -> Path:
    ShardWriter(tmp_path).write(camera_consistent_transitions(10))
    return tmp_path


def test_split_is_80_20_seeded_and_disjoint(dataset_root: Path) -> None:
    dm = GarmentDataModule(str(dataset_root), batch_size=4, seed=3)
    dm.setup()
    train, val = set(dm.train_set.indices.tolist()), set(dm.val_set.indices.tolist())
    assert len(train) == 8 and len(val) == 2 and not train & val
    again = GarmentDataModule(str(dataset_root), batch_size=4, seed=3)
    again.setup()
    assert set(again.val_set.indices.tolist()) == val
    batch = next(iter(dm.train_dataloader()))
    assert batch["points"].shape == (4, 64, 3) and batch["heatmaps"].shape == (4, len(HEADS), SIZE, SIZE)


def test_heatmap_targets_follow_the_primitive_and_the_reward(dataset_root: Path) -> None:
    dm = GarmentDataModule(str(dataset_root), augment=None, val_fraction=0.0)
    dm.setup()
    data = dm.train_set.data
    for item in range(len(dm.train_set)):
        sample = dm.train_set[item]
        i = int(sample["index"])
        primitive = int(data["primitive"][i])
        expected = {0: ["fling"], 1: ["drag"], 2: ["pick", "place"], 3: []}[primitive]
        assert [HEADS[k] for k in np.nonzero(sample["heatmap_valid"].numpy())[0]] == expected
        if expected:
            k = HEADS.index(expected[0])
            u, v = (int(c) for c in data["p1"][i])
            # the Gaussian of p1 peaks in p1's pixel at the reward (0.5), not at 1
            assert float(sample["heatmaps"][k, v, u]) == pytest.approx(0.5, abs=0.02)
            assert float(sample["heatmaps"][k].max()) == pytest.approx(0.5, abs=0.02)
            assert float(sample["heatmaps"][k, (v + SIZE // 2) % SIZE, (u + SIZE // 2) % SIZE]) < 0.5


def test_gaussian_heatmap_is_a_unit_peak_gaussian() -> None:
    h = gaussian_heatmap([np.array([10.5, 20.5])], 32, sigma=2.0)
    assert h[20, 10] == pytest.approx(1.0)
    assert h[20, 12] == pytest.approx(np.exp(-4.0 / 8.0), rel=1e-5)


def test_augmentation_keeps_action_pixels_on_their_points(dataset_root: Path) -> None:
    """After augmentation each action pixel still lands on the point it labelled (within a
    pixel): the moved 3D point projects onto the moved action pixel."""
    camera = Camera(CameraConfig())
    dm = GarmentDataModule(str(dataset_root), val_fraction=0.0, augment=AugmentConfig())
    dm.setup()
    for epoch in range(3):
        dm.train_set.epoch = epoch
        for item in range(len(dm.train_set)):
            s = dm.train_set[item]
            points, p1, p2 = s["points"].numpy(), s["p1"].numpy(), s["p2"].numpy()
            assert np.abs(camera.project(points[3]) - p1).max() < 1.0
            assert np.abs(camera.project(points[40]) - p2).max() < 1.0
            np.testing.assert_allclose(camera.project(points), s["pixels"].numpy(), atol=1e-2)


def test_image_warp_moves_a_bright_pixel_like_the_pixel_transform() -> None:
    rng = np.random.default_rng(0)
    matrix = sample_pixel_transform(rng, AugmentConfig())
    image = torch.zeros(1, SIZE, SIZE)
    u, v = 120, 70
    image[0, v - 1 : v + 2, u - 1 : u + 2] = 1.0
    warped = transform_image(image, matrix, "nearest")
    expected = transform_pixels(np.array([u + 0.5, v + 0.5]), matrix, SIZE)
    rows, cols = np.nonzero(warped[0].numpy() > 0.5)
    assert np.hypot(cols.mean() + 0.5 - expected[0], rows.mean() + 0.5 - expected[1]) < 1.5


def test_mismatched_heatmap_size_is_a_clear_error(dataset_root: Path) -> None:
    dm = GarmentDataModule(str(dataset_root), transitions=TransitionConfig(heatmap_size=96))
    with pytest.raises(ValueError, match="heatmap_size"):
        dm.setup()


def test_online_source_collects_fresh_episodes_every_epoch() -> None:
    """``online: true`` runs the collector live: the configured count per epoch, valid targets,
    new episodes in a new epoch, and a validation set from episodes of another seed."""

    collect = small_collect_config(Path("unused"))
    size = collect.sim.camera.image_size
    dm = GarmentDataModule(
        [], online=True, collect=collect, online_transitions=5, online_val_transitions=3, batch_size=2,
        transitions=TransitionConfig(heatmap_size=size), augment=AugmentConfig(),
    )
    dm.setup()
    assert len(dm.val_set) == 3
    epochs = []
    for epoch in range(2):
        dm.train_set.epoch = epoch
        items = list(dm.train_set)
        assert len(items) == 5
        for s in items:
            assert s["points"].shape == (collect.sim.camera.num_points, 3)
            assert torch.isfinite(s["heatmaps"]).all()
            assert s["heatmaps"].shape == (len(HEADS), size, size)
        epochs.append({tuple(s["points"][0].tolist()) for s in items})
    assert not epochs[0] & epochs[1]
    batch = next(iter(dm.train_dataloader()))
    assert batch["points"].shape[0] == 2


def test_online_without_roots_or_with_bad_counts_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="roots is empty"):
        GarmentDataModule([])

    dm = GarmentDataModule([], online=True, collect=small_collect_config(Path("unused")), online_transitions=0)
    with pytest.raises(ValueError, match="online transitions per epoch"):
        dm.setup()
