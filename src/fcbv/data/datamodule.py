"""The one LightningDataModule of fcbv.

``transitions`` mode: collected actions for FCBV-Net and its baselines.

Each item holds the observation (points, colours, per-point pixels, images), the action and
its reward, and per-head 2D Gaussian targets on the heatmap plane computed at load time after the
augmentation, scaled by the reward as the paper does. Heads: Fling (both grasp points), Pick
and Place (PickPlace's two points), Drag (both grasp points); ``heatmap_valid`` says which heads
have a target (those of the executed primitive; none for Done).

``deformations`` mode: pairs of observations of deformation-pool states for the feature
pre-trainer, two states of one garment (for L_CD) or of two garments (for L_CO), each point
carrying canonical coordinates so the pair is matched point to point.

The live-collector source (``online``) is still to come; the sources are folders on disk.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from fcbv.data.augment import AugmentConfig, sample_pixel_transform, transform_image, transform_pixels, transform_points
from fcbv.data.shards import read_shards
from fcbv.sim.primitives import Primitive

#: Heatmap heads in order (paper: one Fling, two PickPlace, one Drag decoder).
HEADS: tuple[str, ...] = ("fling", "pick", "place", "drag")
#: Which action pixels each primitive's target puts on which heads.
_HEAD_PIXELS = {
    Primitive.FLING: {"fling": ("p1", "p2")},
    Primitive.DRAG: {"drag": ("p1", "p2")},
    Primitive.PICK_PLACE: {"pick": ("p1",), "place": ("p2",)},
    Primitive.DONE: {},
}


def gaussian_heatmap(centres: Sequence[np.ndarray], size: int, sigma: float) -> np.ndarray:
    """Max of isotropic Gaussians (peak 1) at continuous pixels on a ``(size, size)`` grid of
    pixel centres."""
    coords = np.arange(size, dtype=np.float32) + 0.5
    out = np.zeros((size, size), dtype=np.float32)
    for u, v in centres:
        g = np.exp(-((coords[None, :] - u) ** 2 + (coords[:, None] - v) ** 2) / (2.0 * sigma**2))
        out = np.maximum(out, g.astype(np.float32))
    return out


@dataclass
class TransitionConfig:
    heatmap_size: int = 192  # paper: the 192x192 projected plane
    heatmap_sigma: float = 4.0  # pixels; our choice (the paper does not give it)
    num_points: int | None = None  # subsample the cloud (None: keep all, paper N = 10,000)


class TransitionDataset(Dataset):
    """Transitions held in memory, augmented per item from a per-epoch seeded generator."""

    def __init__(
        self,
        data: dict[str, np.ndarray],
        indices: np.ndarray,
        config: TransitionConfig,
        augment: AugmentConfig | None,
        seed: int = 0,
    ) -> None:
        self.data, self.indices, self.config, self.augment, self.seed = data, indices, config, augment, seed
        self.epoch = 0
        size = data["rgb"].shape[1] if len(data["rgb"]) else config.heatmap_size
        if size != config.heatmap_size:
            raise ValueError(
                f"observation images are {size}x{size} but heatmap_size is {config.heatmap_size}: "
                "the action pixels are image pixels, so the two must agree"
            )

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, item: int) -> dict[str, torch.Tensor]:
        i = int(self.indices[item])
        d, cfg = self.data, self.config
        rng = np.random.default_rng([self.seed, self.epoch, i])
        points, colors, pixels = d["points"][i], d["colors"][i].astype(np.float32) / 255.0, d["pixels"][i]
        if cfg.num_points is not None and cfg.num_points < len(points):
            keep = rng.choice(len(points), cfg.num_points, replace=False)
            points, colors, pixels = points[keep], colors[keep], pixels[keep]
        p1, p2 = d["p1"][i], d["p2"][i]
        rgb = torch.from_numpy(d["rgb"][i]).permute(2, 0, 1).float() / 255.0
        depth = torch.from_numpy(d["depth"][i].astype(np.float32))[None]
        mask = torch.from_numpy(d["mask"][i].astype(np.float32))[None]
        if self.augment is not None:
            matrix = sample_pixel_transform(rng, self.augment)
            size = cfg.heatmap_size
            points = transform_points(points, matrix)
            pixels = transform_pixels(pixels, matrix, size)
            p1, p2 = transform_pixels(p1, matrix, size), transform_pixels(p2, matrix, size)
            rgb, depth = transform_image(rgb, matrix), transform_image(depth, matrix, "nearest")
            mask = transform_image(mask, matrix, "nearest")
        primitive = Primitive(list(Primitive)[int(d["primitive"][i])])
        reward = float(d["reward"][i])
        heatmaps = np.zeros((len(HEADS), cfg.heatmap_size, cfg.heatmap_size), dtype=np.float32)
        valid = np.zeros(len(HEADS), dtype=bool)
        for head, names in _HEAD_PIXELS[primitive].items():
            k = HEADS.index(head)
            centres = [{"p1": p1, "p2": p2}[n] for n in names]
            heatmaps[k] = reward * gaussian_heatmap(centres, cfg.heatmap_size, cfg.heatmap_sigma)
            valid[k] = True
        return {
            "points": torch.from_numpy(np.ascontiguousarray(points)),
            "colors": torch.from_numpy(np.ascontiguousarray(colors)),
            "pixels": torch.from_numpy(np.ascontiguousarray(pixels)),
            "rgb": rgb,
            "depth": depth,
            "mask": mask,
            "primitive": torch.tensor(int(d["primitive"][i])),
            "p1": torch.from_numpy(np.asarray(p1, np.float32)),
            "p2": torch.from_numpy(np.asarray(p2, np.float32)),
            "reward": torch.tensor(reward),
            "annotated": torch.tensor(d["source"][i] == "annotated"),
            "heatmaps": torch.from_numpy(heatmaps),
            "heatmap_valid": torch.from_numpy(valid),
            "index": torch.tensor(i),
        }


class DeformationPairDataset(Dataset):
    """``pairs`` random pairs per epoch from a deformation pool, rendered on load.

    Args:
        pool: The pool to draw from.
        pairs: Items per epoch.
        cross_garment_probability: Share of pairs of two different garments (L_CO); the rest
            are two different states of one garment (L_CD).
        seed: Pair sampling seed (per epoch and item).
    """

    def __init__(self, pool, pairs: int, cross_garment_probability: float = 0.5, seed: int = 0) -> None:
        if len(pool.garment_ids) < 2 and cross_garment_probability > 0:
            raise ValueError("cross-garment pairs need a pool of at least two garments")
        self.pool, self.pairs, self.cross, self.seed = pool, pairs, cross_garment_probability, seed
        self.epoch = 0

    def __len__(self) -> int:
        return self.pairs

    def __getitem__(self, item: int) -> dict[str, torch.Tensor]:
        rng = np.random.default_rng([self.seed, self.epoch, item])
        ids = self.pool.garment_ids
        first = int(rng.choice(ids))
        cross = rng.random() < self.cross
        second = int(rng.choice([g for g in ids if g != first])) if cross else first
        states_a, states_b = self.pool.num_states(first), self.pool.num_states(second)
        a = int(rng.integers(states_a))
        b = int(rng.integers(states_b)) if cross or states_b < 2 else int((a + rng.integers(1, states_b)) % states_b)
        obs_a, obs_b = self.pool.observe([(first, a), (second, b)], rng)
        out = {"same_garment": torch.tensor(not cross), "garment_ids": torch.tensor([first, second])}
        for key, obs in (("a", obs_a), ("b", obs_b)):
            out[f"points_{key}"] = torch.from_numpy(obs.points)
            out[f"colors_{key}"] = torch.from_numpy(obs.colors)
            out[f"canonical_{key}"] = torch.from_numpy(obs.canonical)
        return out


class GarmentDataModule(L.LightningDataModule):
    """Transitions from one or more shard folders, split 80/20 (seeded), augmented for training;
    or, in ``deformations`` mode, pairs from a training and a validation deformation pool.

    Args:
        roots: ``transitions``: dataset folders written by ``fcbv collect``; ``deformations``:
            the training pool folder, then (optionally) the validation pool folder.
        mode: ``"transitions"`` or ``"deformations"``.
        pairs_per_epoch: ``deformations``: training pairs per epoch (a quarter of it for
            validation).
        cross_garment_probability: ``deformations``: share of two-garment pairs.
        sim: ``deformations``: simulator/camera settings that render the pool states.
        batch_size: Paper: 8.
        val_fraction: Paper: 20 % of the 1,300 actions for validation.
        seed: Split and augmentation seed.
        augment: Train-time augmentation (``None``: off). Validation is never augmented.
        transitions: Heatmap and subsampling settings.
        num_workers: DataLoader workers.
    """

    def __init__(
        self,
        roots: Sequence[str] | str,
        batch_size: int = 8,
        val_fraction: float = 0.2,
        seed: int = 0,
        augment: AugmentConfig | None = AugmentConfig(),
        transitions: TransitionConfig = TransitionConfig(),
        num_workers: int = 0,
        mode: str = "transitions",
        pairs_per_epoch: int = 256,
        cross_garment_probability: float = 0.5,
        sim=None,
    ) -> None:
        super().__init__()
        if mode not in ("transitions", "deformations"):
            raise ValueError(f"mode must be 'transitions' or 'deformations', got {mode!r}")
        self.mode, self.pairs_per_epoch, self.cross_garment_probability, self.sim = mode, pairs_per_epoch, cross_garment_probability, sim
        self.roots = [roots] if isinstance(roots, (str, Path)) else list(roots)
        if not 0.0 <= val_fraction < 1.0:
            raise ValueError(f"val_fraction must lie in [0, 1), got {val_fraction}")
        self.batch_size, self.val_fraction, self.seed = batch_size, val_fraction, seed
        self.augment, self.transitions, self.num_workers = augment, transitions, num_workers
        self.train_set: TransitionDataset | None = None
        self.val_set: TransitionDataset | None = None

    def setup(self, stage: str | None = None) -> None:
        if self.mode == "deformations":
            self._setup_deformations()
            return
        parts = [read_shards(root)[0] for root in self.roots]
        data = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        count = len(data["reward"])
        if count == 0:
            raise ValueError(f"no transitions in {', '.join(map(str, self.roots))}")
        order = np.random.default_rng(self.seed).permutation(count)
        num_val = int(round(self.val_fraction * count))
        self.train_set = TransitionDataset(data, order[num_val:], self.transitions, self.augment, self.seed)
        self.val_set = TransitionDataset(data, order[:num_val], self.transitions, None, self.seed)

    def _setup_deformations(self) -> None:
        from fcbv.data.pools import DeformationPool
        from fcbv.sim.env import GarmentEnv, SimConfig

        env = GarmentEnv(self.sim or SimConfig())
        train_pool = DeformationPool(self.roots[0], env)
        val_pool = DeformationPool(self.roots[1], env) if len(self.roots) > 1 else train_pool
        self.train_set = DeformationPairDataset(train_pool, self.pairs_per_epoch, self.cross_garment_probability, self.seed)
        self.val_set = DeformationPairDataset(val_pool, max(1, self.pairs_per_epoch // 4), self.cross_garment_probability, self.seed + 1)

    def train_dataloader(self) -> DataLoader:
        if self.trainer is not None:
            self.train_set.epoch = self.trainer.current_epoch
        return DataLoader(self.train_set, batch_size=self.batch_size, shuffle=True, num_workers=self.num_workers,
                          generator=torch.Generator().manual_seed(self.seed))

    def val_dataloader(self) -> DataLoader:
        return DataLoader(self.val_set, batch_size=self.batch_size, shuffle=False, num_workers=self.num_workers)
