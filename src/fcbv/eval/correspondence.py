"""``fcbv features eval``: how well F_feat matches points across deformations and garments.

On pairs from a deformation pool (the unseen one), every query point of cloud A whose part is
visible in cloud B (its canonical correspondence lies within ``match_max_distance``) is matched
to the point of B with the most similar feature; the match is correct when it lies within
``distance`` metres, or within ``size_fraction`` of garment B's size (the longer side of its
flat pattern), of the true correspondence. Pairs are of one garment in two states ("same") or
of two garments ("cross"), with each cloud as it lies ("as placed") or turned and scaled by a
random transform of its own ("turned"); optionally also for pairs of one garment a fixed number of
states apart along the pool's chain ("by gap"). References: the same network untrained, and the
nearest neighbour in normalised xyz (each cloud centred and divided by its RMS radius).
"""

from __future__ import annotations

import io
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from torch import Tensor

from fcbv.data.augment import AugmentConfig
from fcbv.io import atomic_write_bytes
from fcbv.models.features import FeatureExtractor, canonical_distances, load_frozen_features, match_share, nearest_by_features
from fcbv.models.ops import gather_points
from fcbv.sim.env import SimConfig


@dataclass
class CorrespondenceConfig:
    features: str = "runs/f_feat.pt"  # an F_feat export (fcbv features export)
    pool: str = "data/pools/unseen"  # the unseen deformation pool
    out: str = "runs/features-eval"  # table (Markdown, JSON) and the PCA figure
    pairs: int = 32  # pairs per condition; our choice
    queries: int = 512  # query points per pair; our choice
    distance: float = 0.03  # m (issue: within 3 cm)
    size_fraction: float = 0.10  # of garment size (issue: within 10 %)
    match_max_distance: float = 0.03  # canonical; as the pre-trainer
    side_weight: float = 1.0
    turn: AugmentConfig = field(default_factory=lambda: AugmentConfig(flip_probability=0.0))  # "turned" pairs
    state_gaps: list[int] = field(default_factory=lambda: [1, 2, 4, 7])  # "by gap" table ([]: none); our choice
    figure_garment: int | None = None  # PCA figure garment (None: the pool's first)
    figure_states: int = 4
    batch_size: int = 8
    seed: int = 0
    device: str = "cpu"
    sim: SimConfig = field(default_factory=SimConfig)


def normalised_xyz(points: Tensor) -> Tensor:
    """``(B, N, 3)`` centred on the mean and divided by the RMS radius."""
    centred = points - points.mean(dim=1, keepdim=True)
    return centred / centred.square().sum(-1).mean(-1).sqrt()[:, None, None].clamp_min(1e-9)


def nearest_by_distance(values_a: Tensor, values_b: Tensor, query: Tensor) -> Tensor:
    """For ``query`` ``(B, Q)`` points of A, the index in B nearest in ``values``."""
    return torch.cdist(gather_points(values_a, query), values_b).argmin(-1)


def evaluate_pairs(batch: dict[str, Tensor], matchers: dict[str, Callable[[Tensor, Tensor, Tensor], Tensor]],
                   config: CorrespondenceConfig, sizes: Tensor, generator: torch.Generator) -> dict[str, Tensor]:
    """Per matcher, ``(B, 2)`` accuracies (within ``distance``, within ``size_fraction``)."""
    size, count = batch["points_a"].shape[:2]
    query = torch.randint(count, (size, config.queries), generator=generator).to(batch["points_a"].device)
    distance, truth = canonical_distances(gather_points(batch["canonical_a"], query), batch["canonical_b"], config.side_weight).min(-1)
    valid = distance <= config.match_max_distance
    thresholds = torch.stack([torch.full_like(sizes, config.distance), config.size_fraction * sizes], dim=-1)
    out = {}
    for name, matcher in matchers.items():
        out[name] = match_share(matcher(batch, query), truth, batch["points_b"], valid, thresholds)
    return out


def _feature_matcher(network: torch.nn.Module, use_rgb: bool) -> Callable:
    @torch.no_grad()
    def match(batch: dict[str, Tensor], query: Tensor) -> Tensor:
        fa = network(batch["points_a"], batch["colors_a"] if use_rgb else None)
        fb = network(batch["points_b"], batch["colors_b"] if use_rgb else None)
        return nearest_by_features(fa, fb, query)

    return match


def _xyz_matcher(batch: dict[str, Tensor], query: Tensor) -> Tensor:
    return nearest_by_distance(normalised_xyz(batch["points_a"]), normalised_xyz(batch["points_b"]), query)


def evaluate_correspondence(config: CorrespondenceConfig, progress: bool = True) -> dict:
    """Run the evaluation; writes ``table.md``, ``results.json`` and ``features-pca.png`` under
    ``config.out`` and returns the results."""
    from fcbv.data.datamodule import DeformationPairDataset
    from fcbv.data.pools import DeformationPool
    from fcbv.sim.env import GarmentEnv

    frozen = load_frozen_features(config.features, config.device)
    torch.manual_seed(config.seed)
    untrained = FeatureExtractor.from_settings(frozen.extractor.settings()).to(config.device).eval()
    matchers = {
        "pretrained F_feat": _feature_matcher(frozen, frozen.use_rgb),
        "random-init network": _feature_matcher(untrained, frozen.use_rgb),
        "nearest normalised xyz": _xyz_matcher,
    }
    env = GarmentEnv(config.sim)
    pool = DeformationPool(config.pool, env)
    gap_sets = {gap: DeformationPairDataset(pool, config.pairs, 0.0, config.seed, exact_gap=gap) for gap in config.state_gaps}
    generator = torch.Generator().manual_seed(config.seed)
    results: dict = {"config": _jsonable(asdict(config)), "rows": []}
    conditions = [(kind, orientation) for kind in ("same", "cross") for orientation in ("as placed", "turned")]
    for kind, orientation in conditions:
        dataset = DeformationPairDataset(pool, config.pairs, 0.0 if kind == "same" else 1.0, config.seed,
                                         config.turn if orientation == "turned" else None)
        for name, acc in _mean_accuracy(dataset, matchers, config, env, generator).items():
            results["rows"].append({"method": name, "pairs": kind, "orientation": orientation,
                                    "acc_distance": acc[0], "acc_size": acc[1]})
        if progress:
            print(f"{kind} garment, {orientation}: " + ", ".join(
                f"{r['method']} {r['acc_distance']:.3f}" for r in results["rows"][-len(matchers):]), flush=True)
    results["gap_rows"] = []
    for gap, dataset in gap_sets.items():
        for name, acc in _mean_accuracy(dataset, matchers, config, env, generator).items():
            results["gap_rows"].append({"method": name, "gap": gap, "acc_distance": acc[0], "acc_size": acc[1]})
        if progress:
            print(f"same garment, {gap} states apart: " + ", ".join(
                f"{r['method']} {r['acc_distance']:.3f}" for r in results["gap_rows"][-len(matchers):]), flush=True)
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    table = format_table(results["rows"], config)
    if results["gap_rows"]:
        table += "\n" + format_gap_table(results["gap_rows"], config)
    atomic_write_bytes(out / "table.md", lambda f: f.write(table.encode()))
    atomic_write_bytes(out / "results.json", lambda f: f.write(json.dumps(results, indent=1).encode()))
    figure = feature_pca_figure(frozen, pool, config)
    atomic_write_bytes(out / "features-pca.png", lambda f: f.write(figure))
    results["table"] = table
    return results


def _mean_accuracy(dataset, matchers: dict[str, Callable], config: CorrespondenceConfig, env,
                   generator: torch.Generator) -> dict[str, list[float]]:
    """Per matcher, the two accuracies averaged over every pair of ``dataset``."""
    from torch.utils.data import DataLoader

    sums = {name: torch.zeros(2) for name in matchers}
    for batch in DataLoader(dataset, batch_size=config.batch_size):
        batch = {k: v.to(config.device) for k, v in batch.items()}
        sizes = torch.tensor([env.registry[int(g)].size for g in batch["garment_ids"][:, 1]], dtype=torch.float32)
        for name, acc in evaluate_pairs(batch, matchers, config, sizes.to(config.device), generator).items():
            sums[name] += acc.sum(0).cpu()
    return {name: (total / len(dataset)).tolist() for name, total in sums.items()}


def format_table(rows: list[dict], config: CorrespondenceConfig) -> str:
    """Markdown: one row per method, a column pair per condition."""
    conditions = list(dict.fromkeys((r["pairs"], r["orientation"]) for r in rows))
    head = "| method | " + " | ".join(f"{p} garment, {o}: ≤{100 * config.distance:g} cm / ≤{100 * config.size_fraction:g} % size"
                                     for p, o in conditions) + " |"
    lines = [head, "|---|" + "---:|" * len(conditions)]
    for method in dict.fromkeys(r["method"] for r in rows):
        cells = []
        for p, o in conditions:
            r = next(r for r in rows if r["method"] == method and r["pairs"] == p and r["orientation"] == o)
            cells.append(f"{r['acc_distance']:.3f} / {r['acc_size']:.3f}")
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def format_gap_table(rows: list[dict], config: CorrespondenceConfig) -> str:
    """Markdown: one row per method, a column per state gap (same garment, as placed)."""
    gaps = list(dict.fromkeys(r["gap"] for r in rows))
    head = (f"| same garment, as placed, states apart: ≤{100 * config.distance:g} cm / ≤{100 * config.size_fraction:g} % size | "
            + " | ".join(str(g) for g in gaps) + " |")
    lines = [head, "|---|" + "---:|" * len(gaps)]
    for method in dict.fromkeys(r["method"] for r in rows):
        cells = [next(f"{r['acc_distance']:.3f} / {r['acc_size']:.3f}" for r in rows if r["method"] == method and r["gap"] == g)
                 for g in gaps]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


@torch.no_grad()
def feature_pca_figure(frozen, pool, config: CorrespondenceConfig) -> bytes:
    """PNG: F_feat's features of several states of one garment, projected on their first three
    principal components (fitted over all states together) and shown as RGB from above."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    garment = config.figure_garment if config.figure_garment is not None else pool.garment_ids[0]
    states = list(range(min(config.figure_states, pool.num_states(garment))))
    observations = pool.observe([(garment, k) for k in states], np.random.default_rng(config.seed))
    points = torch.from_numpy(np.stack([o.points for o in observations])).to(config.device)
    colors = torch.from_numpy(np.stack([o.colors for o in observations])).to(config.device)
    features = frozen(points, colors if frozen.use_rgb else None).cpu().numpy()
    flat = features.reshape(-1, features.shape[-1])
    centred = flat - flat.mean(0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    rgb = centred @ vt[:3].T
    rgb = (rgb - rgb.min(0)) / np.maximum(rgb.max(0) - rgb.min(0), 1e-9)
    rgb = rgb.reshape(len(states), -1, 3)
    fig, axes = plt.subplots(1, len(states), figsize=(3.2 * len(states), 3.4))
    for ax, k, obs, c in zip(np.atleast_1d(axes), states, observations, rgb):
        order = np.argsort(obs.points[:, 2])  # draw the top layer last
        ax.scatter(obs.points[order, 0], obs.points[order, 1], c=c[order], s=2, linewidths=0)
        ax.set_aspect("equal")
        ax.set_title("flat" if k == 0 else f"state {k}", fontsize=9)
        ax.set_xticks([]), ax.set_yticks([])
    fig.suptitle(f"F_feat features (PCA to RGB), unseen garment {garment}", fontsize=10)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return buffer.getvalue()


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return str(value)
    return value
