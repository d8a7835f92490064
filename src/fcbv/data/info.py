"""``fcbv data info``: what a collected dataset holds."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fcbv.data.labels import CLASS_REWARD_THRESHOLD, gated_counts
from fcbv.data.shards import read_shards
from fcbv.sim.primitives import Primitive

#: Reward histogram bin edges (rewards lie in [0, 1)).
REWARD_BINS = (0.0, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0)


def dataset_summary(path: str | Path, class_reward_threshold: float = CLASS_REWARD_THRESHOLD) -> dict:
    """Counts per primitive and source, how many labels per primitive pass the class loss's
    reward gate (:func:`fcbv.data.labels.class_gate` with ``r_c = class_reward_threshold``, for
    each gate scope: annotations trusted, the default, and every label gated, the paper's), a
    reward histogram and the garments covered; bad shards are listed and left out."""
    data, errors = read_shards(path, skip_bad=True)
    primitives = [p.value for p in Primitive]
    counts = np.bincount(data["primitive"].astype(np.int64), minlength=len(primitives)) if len(data["primitive"]) else np.zeros(len(primitives), int)
    sources, source_counts = np.unique(data["source"], return_counts=True)
    histogram, _ = np.histogram(data["reward"], bins=REWARD_BINS)
    return {
        "path": str(path),
        "transitions": int(len(data["reward"])),
        "episodes": int(len(np.unique(data["episode"]))),
        "primitives": dict(zip(primitives, counts.tolist())),
        "sources": dict(zip(sources.tolist(), source_counts.tolist())),
        "class_reward_threshold": float(class_reward_threshold),
        "gated_primitives": gated_counts(data, class_reward_threshold, "self_supervised"),
        "gated_primitives_all": gated_counts(data, class_reward_threshold, "all"),
        "reward_histogram": {f"[{a:g}, {b:g})": int(n) for a, b, n in zip(REWARD_BINS[:-1], REWARD_BINS[1:], histogram)},
        "mean_reward": float(data["reward"].mean()) if len(data["reward"]) else 0.0,
        "garments": sorted(int(g) for g in np.unique(data["garment_id"])),
        "bad_shards": errors,
    }


def format_summary(summary: dict) -> str:
    lines = [f"{summary['path']}: {summary['transitions']} transitions, {summary['episodes']} episodes"]
    lines.append("primitives: " + ", ".join(f"{k} {v}" for k, v in summary["primitives"].items()))
    r_c = f"{summary['class_reward_threshold']:g}"
    lines.append(f"class loss: (annotated, or r > {r_c}: the default gate) "
                 + ", ".join(f"{k} {v}" for k, v in summary["gated_primitives"].items()))
    lines.append(f"            (r > {r_c} or annotated Done: the paper's gate on every label) "
                 + ", ".join(f"{k} {v}" for k, v in summary["gated_primitives_all"].items()))
    lines.append("sources:    " + ", ".join(f"{k} {v}" for k, v in summary["sources"].items()))
    lines.append(f"reward:     mean {summary['mean_reward']:.3f}; " + ", ".join(f"{k} {v}" for k, v in summary["reward_histogram"].items()))
    garments = summary["garments"]
    lines.append(f"garments:   {len(garments)} ({', '.join(map(str, garments[:12]))}{' ...' if len(garments) > 12 else ''})")
    for error in summary["bad_shards"]:
        lines.append(f"bad shard:  {error}")
    return "\n".join(lines)
