"""The one LightningDataModule of fcbv.

``transitions`` mode: collected actions for FCBV-Net and its baselines.

Each item holds the observation (points, colours, per-point pixels, images), the action and
its reward, the same points before the augmentation (``feature_points``: what a frozen F_feat
reads, so that it sees clouds as the camera gives them), and per-head 2D Gaussian targets on the heatmap plane computed at load time after the
augmentation, scaled by the reward as the paper does. Heads: Fling (both grasp points), Pick
and Place (PickPlace's two points), Drag (both grasp points); ``heatmap_valid`` says which heads
have a target (those of the executed primitive; none for Done). Once the model has handed over
its sampling plan (:meth:`GarmentDataModule.use_sampling_plan`, called from FCBV-Net's
``setup``), each item also carries the farthest-point samples of every set-abstraction level of
F_feat and the value decoder (``feature_samples``, ``decoder_samples``: lists of ``(S_k,)``
int64), drawn in the DataLoader workers from the clouds the networks read
(:mod:`fcbv.models.plans`).

``deformations`` mode: pairs of observations of deformation-pool states for the feature
pre-trainer, two states of one garment (for L_CD) or of two garments (for L_CO), each point
carrying canonical coordinates so the pair is matched point to point.

Transitions come from shard folders on disk, or live from the collector (``online: true``): the
simulator runs the collector's policy while training, fresh episodes every epoch, and the
validation set is a fixed batch of episodes collected once at set-up.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, IterableDataset, get_worker_info

from fcbv.data.collect import CollectConfig
from fcbv.data.augment import AugmentConfig, sample_pixel_transform, transform_image, transform_pixels, transform_points
from fcbv.data.shards import concatenate_columns, read_shards
from fcbv.sim.env import SimConfig
from fcbv.vocabulary import HEADS, PRIMITIVE_HEADS, Primitive

if TYPE_CHECKING:
    from fcbv.models.plans import SamplingPlan

#: The label source of the annotator's transitions (the paper's human annotations); every other
#: source (``self_supervised``) is the policy's own.
ANNOTATED = "annotated"
#: Which action pixels each primitive's target puts on which heads.
_HEAD_PIXELS = {
    Primitive(p): ({a: ("p1", "p2")} if a == b else {a: ("p1",), b: ("p2",)}) for p, (a, b) in PRIMITIVE_HEADS.items()
} | {Primitive.DONE: {}}


def gaussian_heatmap(centres: Sequence[np.ndarray], size: int, sigma: float) -> np.ndarray:
    """Max of isotropic Gaussians (peak 1) at continuous pixels on a ``(size, size)`` grid of
    pixel centres."""
    coords = np.arange(size, dtype=np.float32) + 0.5
    out = np.zeros((size, size), dtype=np.float32)
    for u, v in centres:
        g = np.exp(-((coords[None, :] - u) ** 2 + (coords[:, None] - v) ** 2) / (2.0 * sigma**2))
        out = np.maximum(out, g.astype(np.float32))
    return out


def is_annotated(source: np.ndarray | str) -> np.ndarray:
    """Whether transitions' ``source`` labels are annotations (the paper's "human" labels)."""
    return np.asarray(source) == ANNOTATED


@dataclass
class TransitionConfig:
    heatmap_size: int = 192  # paper: the 192x192 projected plane
    heatmap_sigma: float = 4.0  # pixels; our choice (the paper does not give it)
    num_points: int | None = None  # subsample the cloud (None: keep all, paper N = 10,000)
    # Draw the model's farthest-point samples in the DataLoader workers (fcbv.models.plans) when
    # the model hands over a plan (FCBV-Net does). Our choice, on: the indices are the ones the
    # model would draw itself (same frame, same FPS, after the augmentation), so training is
    # unchanged, and the sequential FPS loop leaves the training step (false: the model samples).
    sampling_plans: bool = True


class TransitionDataset(Dataset):
    """Transitions held in memory, augmented per item from a per-epoch seeded generator; with a
    ``plan`` (:class:`~fcbv.models.plans.SamplingPlan`) each item also carries its samples."""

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
        self.plan: SamplingPlan | None = None
        _check_image_size(data, config)

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, item: int) -> dict[str, torch.Tensor]:
        i = int(self.indices[item])
        rng = np.random.default_rng([self.seed, self.epoch, i])
        return transition_item(self.data, i, self.config, self.augment, rng, self.plan)

    def labels(self) -> dict[str, np.ndarray]:
        """The items' ``primitive`` (int64), ``reward`` (float32), ``annotated`` (bool) and
        ``coverage_before`` (float32), each ``(len(self),)``, read from the columns (nothing is
        rendered or augmented)."""
        i = self.indices
        return {"primitive": self.data["primitive"][i].astype(np.int64), "reward": self.data["reward"][i].astype(np.float32),
                "annotated": is_annotated(self.data["source"][i]),
                "coverage_before": self.data["coverage_before"][i].astype(np.float32)}


def transition_item(
    data: dict[str, np.ndarray], i: int, config: TransitionConfig, augment: AugmentConfig | None,
    rng: np.random.Generator, plan: SamplingPlan | None = None,
) -> dict[str, torch.Tensor]:
    """Item ``i`` of columnar transition ``data``: subsampled, augmented (one transform for
    points, pixels, images and targets) and with its reward-scaled per-head targets; with a
    ``plan``, also the samples of every level of its networks (``feature_samples``,
    ``decoder_samples``: lists of ``(S_k,)`` int64), drawn from the clouds as subsampled and
    augmented here, the ones the networks read (not from the transition as stored: the scale
    augmentation, x and y only, and the subsampling change which points FPS picks)."""
    d, cfg = data, config
    points, colors, pixels = d["points"][i], d["colors"][i].astype(np.float32) / 255.0, d["pixels"][i]
    canonical = d["canonical"][i].astype(np.float32) if "canonical" in d else None
    if cfg.num_points is not None and cfg.num_points < len(points):
        keep = rng.choice(len(points), cfg.num_points, replace=False)
        points, colors, pixels = points[keep], colors[keep], pixels[keep]
        canonical = None if canonical is None else canonical[keep]
    p1, p2 = d["p1"][i], d["p2"][i]
    rgb = torch.from_numpy(d["rgb"][i]).permute(2, 0, 1).float() / 255.0
    depth = torch.from_numpy(d["depth"][i].astype(np.float32))[None]
    mask = torch.from_numpy(d["mask"][i].astype(np.float32))[None]
    observed = points  # F_feat's input: the cloud as the camera saw it, before the augmentation
    if augment is not None:
        matrix = sample_pixel_transform(rng, augment)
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
    item = {
        "points": torch.from_numpy(np.ascontiguousarray(points, dtype=np.float32)),
        "feature_points": torch.from_numpy(np.ascontiguousarray(observed, dtype=np.float32)),
        "colors": torch.from_numpy(np.ascontiguousarray(colors)),
        "pixels": torch.from_numpy(np.ascontiguousarray(pixels, dtype=np.float32)),
        "rgb": rgb,
        "depth": depth,
        "mask": mask,
        "primitive": torch.tensor(int(d["primitive"][i])),
        "p1": torch.from_numpy(np.asarray(p1, np.float32)),
        "p2": torch.from_numpy(np.asarray(p2, np.float32)),
        "reward": torch.tensor(reward, dtype=torch.float32),
        "coverage_before": torch.tensor(float(d["coverage_before"][i]), dtype=torch.float32),
        "annotated": torch.tensor(bool(is_annotated(d["source"][i]))),
        "heatmaps": torch.from_numpy(heatmaps),
        "heatmap_valid": torch.from_numpy(valid),
        "index": torch.tensor(i),
    }
    if canonical is not None:  # privileged, where the transitions hold it; not augmented, as F_feat's features
        item["canonical"] = torch.from_numpy(np.ascontiguousarray(canonical))
    if plan is not None:
        item.update(plan.item(item))
    return item


def _check_image_size(data: dict[str, np.ndarray], config: TransitionConfig) -> None:
    size = data["rgb"].shape[1] if len(data["rgb"]) else config.heatmap_size
    if size != config.heatmap_size:
        raise ValueError(
            f"observation images are {size}x{size} but heatmap_size is {config.heatmap_size}: "
            "the action pixels are image pixels, so the two must agree"
        )


class OnlineTransitionDataset(IterableDataset):
    """Transitions collected live: every epoch ``transitions`` fresh ones from new episodes.

    Epoch ``e`` runs a fresh block of the collector's numbered episodes (each a seeded
    garment and crumple, as in :func:`fcbv.data.collect.collect`), split across DataLoader workers
    and distributed ranks so that none repeats another's. The simulator is built lazily in the
    process that iterates, so workers each own one.

    Args:
        collect: Collector settings (policy, split, batch of environments, steps per episode).
        transitions: Transitions per epoch (across all workers and ranks).
        config: Heatmap and subsampling settings.
        augment: Augmentation (``None``: off).
        policy: A policy object overriding ``collect.policy`` (a trained model, for the
            self-supervised rounds of the iterative recipe).
    """

    def __init__(
        self, collect, transitions: int, config: TransitionConfig, augment: AugmentConfig | None,
        policy=None, seed: int = 0,
    ) -> None:
        if transitions < 1:
            raise ValueError(f"online transitions per epoch must be >= 1, got {transitions}")
        self.collect, self.transitions, self.config, self.augment, self.policy, self.seed = (
            collect, transitions, config, augment, policy, seed,
        )
        self.epoch = 0
        self.plan: SamplingPlan | None = None  # as TransitionDataset's
        self._env = None

    def __len__(self) -> int:
        return self.transitions

    def _shard(self) -> tuple[int, int]:
        """(index, count) of this consumer among all workers of all ranks."""
        worker = get_worker_info()
        worker_id, workers = (worker.id, worker.num_workers) if worker is not None else (0, 1)
        rank, world = 0, 1
        if torch.distributed.is_available() and torch.distributed.is_initialized():
            rank, world = torch.distributed.get_rank(), torch.distributed.get_world_size()
        return rank * workers + worker_id, world * workers

    def __iter__(self):
        from fcbv.data.collect import make_policy, run_episodes
        from fcbv.data.shards import concatenate
        from fcbv.sim.env import GarmentEnv

        index, count = self._shard()
        if self._env is None:
            self._env = GarmentEnv(self.collect.sim, device=self.collect.device)
        if self.policy is None:  # built once per consumer (a model policy loads a checkpoint)
            self.policy = make_policy(self.collect)
        policy = self.policy
        quota = self.transitions // count + (index < self.transitions % count)
        batch = self.collect.batch_size
        # an epoch never needs more episodes than transitions; consumers take interleaved batches
        base = self.epoch * (self.transitions + count * batch)
        produced, block = 0, index
        while produced < quota:
            episodes = [base + block * batch + j for j in range(batch)]
            block += count
            records = run_episodes(self._env, policy, self.collect, episodes)[: quota - produced]
            if not records:
                continue
            data = concatenate(records)
            _check_image_size(data, self.config)
            for i in range(len(records)):
                rng = np.random.default_rng([self.seed, self.epoch, int(data["episode"][i]), int(data["step"][i])])
                yield transition_item(data, i, self.config, self.augment, rng, self.plan)
            produced += len(records)


def linear_schedule(first: int, last: int, epochs: int, epoch: int) -> int:
    """The value of a curriculum at ``epoch``: ``first`` at epoch 0, rising (or falling) linearly
    to ``last`` at ``epochs``, and ``last`` after that, rounded to an integer."""
    return int(round(first + (last - first) * min(1.0, epoch / epochs)))


class DeformationPairDataset(Dataset):
    """``pairs`` random pairs per epoch from a deformation pool, rendered on load.

    Args:
        pool: The pool to draw from.
        pairs: Items per epoch.
        cross_garment_probability: Share of pairs of two different garments (L_CO); the rest
            are two different states of one garment (L_CD).
        seed: Pair sampling seed (per epoch and item).
        augment: A transform drawn independently for each cloud of a pair (``None``: off), so
            features learn to ignore the garment's turn and size on the table. Flips should be
            off here: a mirrored top swaps its left and right canonical coordinates.
        state_gap: ``(first, last)``: the two states of a pair lie at most this many states
            apart, growing linearly from ``first`` at epoch 0 to ``last`` at ``state_gap_epochs``
            (a curriculum over a ``chain`` pool, whose neighbouring states differ by one action).
            ``None``: any two states.
        state_gap_epochs: Epochs over which the gap grows.
        deformation_level: ``(first, last)``: both states of a pair are drawn from states
            ``0 .. level`` of their garments' chains (in a ``chain`` pool a state's index is its
            number of random actions from flat), the level growing linearly from ``first`` at
            epoch 0 to ``last`` at ``deformation_level_epochs`` (:func:`linear_schedule`), so
            training starts on mildly deformed garments. ``None``: every state. Applies
            together with ``state_gap``.
        deformation_level_epochs: Epochs over which the level grows.
        exact_gap: Pairs of one garment exactly this many states apart (0: one state rendered
            twice), for evaluation by distance along a chain; needs ``cross_garment_probability``
            0 and overrides ``state_gap``.
    """

    def __init__(self, pool, pairs: int, cross_garment_probability: float = 0.5, seed: int = 0,
                 augment: AugmentConfig | None = None, state_gap: tuple[int, int] | None = None,
                 state_gap_epochs: int = 1, exact_gap: int | None = None,
                 deformation_level: tuple[int, int] | None = None, deformation_level_epochs: int = 1) -> None:
        if len(pool.garment_ids) < 2 and cross_garment_probability > 0:
            raise ValueError("cross-garment pairs need a pool of at least two garments")
        if state_gap is not None and (len(state_gap) != 2 or min(state_gap) < 1):
            raise ValueError(f"state_gap must be two gaps >= 1 (first, last), got {state_gap}")
        if state_gap_epochs < 1:
            raise ValueError(f"state_gap_epochs must be >= 1, got {state_gap_epochs}")
        if deformation_level is not None and (len(deformation_level) != 2 or min(deformation_level) < 1):
            raise ValueError(f"deformation_level must be two levels >= 1 (first, last), got {deformation_level}")
        if deformation_level_epochs < 1:
            raise ValueError(f"deformation_level_epochs must be >= 1, got {deformation_level_epochs}")
        if exact_gap is not None:
            if cross_garment_probability > 0:
                raise ValueError("exact_gap pairs two states of one garment: set cross_garment_probability to 0")
            shortest = min(pool.garment_ids, key=pool.num_states)
            if not 0 <= exact_gap < pool.num_states(shortest):
                raise ValueError(f"exact_gap {exact_gap} needs 0 <= gap < the states per garment; "
                                 f"garment {shortest} of the pool has {pool.num_states(shortest)}")
        self.exact_gap = exact_gap
        self.pool, self.pairs, self.cross, self.seed, self.augment = pool, pairs, cross_garment_probability, seed, augment
        self.state_gap, self.state_gap_epochs = state_gap, state_gap_epochs
        self.deformation_level, self.deformation_level_epochs = deformation_level, deformation_level_epochs
        self.epoch = 0

    @property
    def has_curriculum(self) -> bool:
        """Whether the pairs drawn depend on the epoch's curriculum (``state_gap`` or
        ``deformation_level``), which reaches the dataset when the loader is rebuilt."""
        return self.state_gap is not None or self.deformation_level is not None

    @property
    def max_gap(self) -> int | None:
        """The largest state gap of a pair in the current epoch (``None``: unlimited)."""
        if self.state_gap is None:
            return None
        return linear_schedule(*self.state_gap, self.state_gap_epochs, self.epoch)

    @property
    def max_level(self) -> int | None:
        """The highest state index (number of random actions from flat) of a pair in the current
        epoch (``None``: unlimited)."""
        if self.deformation_level is None:
            return None
        return linear_schedule(*self.deformation_level, self.deformation_level_epochs, self.epoch)

    def _states(self, rng: np.random.Generator, count_a: int, count_b: int, cross: bool) -> tuple[int, int]:
        if self.exact_gap is not None:
            a = int(rng.integers(count_a - self.exact_gap))
            return a, a + self.exact_gap
        level = self.max_level
        if level is not None:  # states 0 .. level only
            count_a, count_b = min(count_a, level + 1), min(count_b, level + 1)
        gap = self.max_gap
        if gap is None:
            a = int(rng.integers(count_a))
            b = int(rng.integers(count_b)) if cross or count_b < 2 else int((a + rng.integers(1, count_b)) % count_b)
            return a, b
        a = int(rng.integers(count_a))
        low, high = max(0, a - gap), min(count_b - 1, a + gap)
        choices = [s for s in range(low, high + 1) if cross or s != a or count_b < 2]
        return a, int(rng.choice(choices)) if choices else min(a, count_b - 1)

    def __len__(self) -> int:
        return self.pairs

    def __getitem__(self, item: int) -> dict[str, torch.Tensor]:
        rng = np.random.default_rng([self.seed, self.epoch, item])
        ids = self.pool.garment_ids
        first = int(rng.choice(ids))
        cross = rng.random() < self.cross
        second = int(rng.choice([g for g in ids if g != first])) if cross else first
        a, b = self._states(rng, self.pool.num_states(first), self.pool.num_states(second), cross)
        obs_a, obs_b = self.pool.observe([(first, a), (second, b)], rng)
        out = {"same_garment": torch.tensor(not cross), "garment_ids": torch.tensor([first, second])}
        for key, obs in (("a", obs_a), ("b", obs_b)):
            points = obs.points
            if self.augment is not None:
                points = transform_points(points, sample_pixel_transform(rng, self.augment))
            out[f"points_{key}"] = torch.from_numpy(np.ascontiguousarray(points, dtype=np.float32))
            out[f"colors_{key}"] = torch.from_numpy(obs.colors)
            out[f"canonical_{key}"] = torch.from_numpy(obs.canonical)
        return out


class GarmentDataModule(L.LightningDataModule):
    """Transitions from one or more shard folders, split 80/20 (seeded), augmented for training;
    or, in ``deformations`` mode, pairs from a training and a validation deformation pool.

    Augmentation and online episodes are seeded by ``(seed, epoch, item)``; the epoch reaches the
    datasets when Lightning rebuilds the training loader, so trainer configs set
    ``reload_dataloaders_every_n_epochs: 1`` (a warning says so otherwise).

    Args:
        roots: ``transitions``: dataset folders written by ``fcbv collect``; ``deformations``:
            the training pool folder, then (optionally) the validation pool folder.
        mode: ``"transitions"`` or ``"deformations"``.
        pairs_per_epoch: ``deformations``: training pairs per epoch (a quarter of it for
            validation).
        cross_garment_probability: ``deformations``: share of two-garment pairs.
        state_gap, state_gap_epochs: ``deformations``: the pair curriculum of
            :class:`DeformationPairDataset` (training pairs; validation pairs take any states).
        deformation_level, deformation_level_epochs: ``deformations``: the deformation-level
            curriculum of :class:`DeformationPairDataset` (training pairs only, as ``state_gap``).
        sim: ``deformations``: simulator/camera settings that render the pool states.
        batch_size: Paper: 8.
        val_fraction: Paper: 20 % of the 1,300 actions for validation.
        seed: Split and augmentation seed.
        augment: Train-time augmentation (``None``: off). Validation is never augmented. In
            ``deformations`` mode each cloud of a pair gets its own transform.
        transitions: Heatmap and subsampling settings, and whether items carry the model's
            sampling plan (``sampling_plans``; :meth:`use_sampling_plan`).
        num_workers: DataLoader workers (they also draw the sampling plans; with 0 the main
            process does).
        online: ``transitions``: collect live instead of reading ``roots`` (which may be empty).
        collect: ``online``: the collector's settings (policy, split, environments, device).
        online_transitions: ``online``: fresh training transitions per epoch.
        online_val_transitions: ``online``: validation transitions, collected once at set-up
            from episodes of another seed (``collect.seed + 1``), so never seen in training.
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
        sim: SimConfig | None = None,
        online: bool = False,
        collect: CollectConfig | None = None,
        online_transitions: int = 256,
        online_val_transitions: int = 64,
        state_gap: tuple[int, int] | None = None,
        state_gap_epochs: int = 1,
        deformation_level: tuple[int, int] | None = None,
        deformation_level_epochs: int = 1,
    ) -> None:
        super().__init__()
        self.online, self.collect = online, collect
        self.online_transitions, self.online_val_transitions = online_transitions, online_val_transitions
        self.state_gap, self.state_gap_epochs = state_gap, state_gap_epochs
        self.deformation_level, self.deformation_level_epochs = deformation_level, deformation_level_epochs
        self.policy = None  # a policy object for the online collector (set by the recipe)
        if mode not in ("transitions", "deformations"):
            raise ValueError(f"mode must be 'transitions' or 'deformations', got {mode!r}")
        self.mode, self.pairs_per_epoch, self.cross_garment_probability, self.sim = mode, pairs_per_epoch, cross_garment_probability, sim
        self.roots = [roots] if isinstance(roots, (str, Path)) else list(roots or [])
        if not self.roots and not (online and mode == "transitions"):
            raise ValueError("roots is empty: name at least one dataset folder, or set online: true")
        if not 0.0 <= val_fraction < 1.0:
            raise ValueError(f"val_fraction must lie in [0, 1), got {val_fraction}")
        self.batch_size, self.val_fraction, self.seed = batch_size, val_fraction, seed
        self.augment, self.transitions, self.num_workers = augment, transitions, num_workers
        self.train_set: TransitionDataset | None = None
        self.val_set: TransitionDataset | None = None
        self.sampling_plan: SamplingPlan | None = None

    def use_sampling_plan(self, plan: SamplingPlan | None) -> bool:
        """Items of the transition datasets carry ``plan``'s samples from now on (for the loaders
        built after this call), unless ``transitions.sampling_plans`` is off or the mode is
        ``deformations``; returns whether they do. FCBV-Net calls this from its ``setup``."""
        self.sampling_plan = plan if self.mode == "transitions" and self.transitions.sampling_plans else None
        self._hand_plan()
        return self.sampling_plan is not None

    def _hand_plan(self) -> None:
        for dataset in (self.train_set, self.val_set):
            if isinstance(dataset, (TransitionDataset, OnlineTransitionDataset)):
                dataset.plan = self.sampling_plan

    def setup(self, stage: str | None = None) -> None:
        if self.mode == "deformations":
            self._setup_deformations()
            return
        if self.online:
            self._setup_online()
            self._hand_plan()
            return
        data = concatenate_columns([read_shards(root)[0] for root in self.roots])
        count = len(data["reward"])
        if count == 0:
            raise ValueError(f"no transitions in {', '.join(map(str, self.roots))}")
        order = np.random.default_rng(self.seed).permutation(count)
        num_val = int(round(self.val_fraction * count))
        self.train_set = TransitionDataset(data, order[num_val:], self.transitions, self.augment, self.seed)
        self.val_set = TransitionDataset(data, order[:num_val], self.transitions, None, self.seed)
        self._hand_plan()

    def train_labels(self) -> dict[str, np.ndarray] | None:
        """The training split's labels (:meth:`TransitionDataset.labels`), for statistics a model
        takes from its training data (balanced class weights); ``None`` where the split is not
        known in advance (``online``, whose transitions are collected while training) or holds no
        transitions (``deformations``). Sets the data up if that has not happened yet."""
        if self.mode != "transitions" or self.online:
            return None
        if self.train_set is None:
            self.setup("fit")
        return self.train_set.labels()

    def _setup_online(self) -> None:
        from dataclasses import replace

        from fcbv.data.collect import CollectConfig, make_policy, run_episodes
        from fcbv.data.shards import concatenate
        from fcbv.sim.env import GarmentEnv

        collect = self.collect or CollectConfig()
        self.train_set = OnlineTransitionDataset(collect, self.online_transitions, self.transitions, self.augment, self.policy, self.seed)
        val_config = replace(collect, seed=collect.seed + 1)
        env = GarmentEnv(val_config.sim, device=val_config.device)
        policy = self.policy or make_policy(val_config)
        records, episode = [], 0
        while len(records) < self.online_val_transitions:
            episodes = list(range(episode, episode + val_config.batch_size))
            records += run_episodes(env, policy, val_config, episodes)
            episode += val_config.batch_size
        data = concatenate(records[: self.online_val_transitions])
        self.val_set = TransitionDataset(data, np.arange(len(data["reward"])), self.transitions, None, self.seed)

    def _setup_deformations(self) -> None:
        from fcbv.data.pools import DeformationPool
        from fcbv.sim.env import GarmentEnv, SimConfig

        env = GarmentEnv(self.sim or SimConfig())
        train_pool = DeformationPool(self.roots[0], env)
        val_pool = DeformationPool(self.roots[1], env) if len(self.roots) > 1 else train_pool
        self.train_set = DeformationPairDataset(train_pool, self.pairs_per_epoch, self.cross_garment_probability, self.seed,
                                                self.augment, self.state_gap, self.state_gap_epochs,
                                                deformation_level=self.deformation_level,
                                                deformation_level_epochs=self.deformation_level_epochs)
        self.val_set = DeformationPairDataset(val_pool, max(1, self.pairs_per_epoch // 4), self.cross_garment_probability, self.seed + 1)

    def train_dataloader(self) -> DataLoader:
        if self.trainer is not None:
            self.train_set.epoch = self.trainer.current_epoch
            curriculum = getattr(self.train_set, "has_curriculum", False)
            if self.trainer.reload_dataloaders_every_n_epochs != 1 and (self.augment is not None or self.online or curriculum):
                from lightning.pytorch.utilities import rank_zero_warn

                rank_zero_warn(
                    "GarmentDataModule seeds augmentation and online episodes, and sets the pair curriculum, by epoch, "
                    "which reaches the datasets when the loader is rebuilt: set trainer.reload_dataloaders_every_n_epochs: 1 "
                    "or every epoch repeats the first one's draws"
                )
        if isinstance(self.train_set, IterableDataset):
            return DataLoader(self.train_set, batch_size=self.batch_size, num_workers=self.num_workers)
        return DataLoader(self.train_set, batch_size=self.batch_size, shuffle=True, num_workers=self.num_workers,
                          generator=torch.Generator().manual_seed(self.seed))

    def val_dataloader(self) -> DataLoader:
        return DataLoader(self.val_set, batch_size=self.batch_size, shuffle=False, num_workers=self.num_workers)
