"""``fcbv data info``: what a collected dataset holds."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from fcbv.data.labels import CLASS_REWARD_THRESHOLD, gated_counts
from fcbv.data.shards import read_manifest, read_shards
from fcbv.vocabulary import Primitive

#: Reward histogram bin edges (rewards lie in [0, 1)).
REWARD_BINS = (0.0, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0)
#: Our choice: band edges of the coverage before an action (crumpled | half-smoothed | nearly
#: smooth | above the 0.8 threshold).
COVERAGE_BANDS = (0.5, 0.65, 0.8)
#: A fling that gains less coverage than this gained nothing (our choice, for ``fcbv data info``'s style line).
NO_GAIN = 0.02


def coverage_bands(action_log: Sequence[Sequence[dict]], edges: Sequence[float] = COVERAGE_BANDS) -> list[dict]:
    """Records (``primitive``, ``coverage_before``, ``dcov``), in lists (per trial or episode),
    per band of the coverage before an action (``[0, e0), [e0, e1), ..., [e_last, inf)``):
    ``low``, ``high`` (``None``: open), ``actions``, and per primitive ``count`` and
    ``dcov_mean`` (``None`` for none, and for Done)."""
    records = [r for trial in action_log for r in trial]
    bounds = [0.0, *edges, None]
    out = []
    for low, high in zip(bounds[:-1], bounds[1:]):
        inside = [r for r in records if r["coverage_before"] >= low and (high is None or r["coverage_before"] < high)]
        per = {}
        for p in Primitive:
            mine = [r for r in inside if Primitive.parse(r["primitive"]) is p]
            dcov = float(np.mean([r["dcov"] for r in mine])) if mine and p is not Primitive.DONE else None
            per[p.value] = {"count": len(mine), "dcov_mean": dcov}
        out.append({"low": low, "high": high, "actions": len(inside), "primitives": per})
    return out


def dataset_summary(path: str | Path, class_reward_threshold: float = CLASS_REWARD_THRESHOLD) -> dict:
    """Counts per primitive, source and acting policy (a branching collection's alternatives
    are ``"<policy>+branch"``), how many labels per primitive pass the class loss's
    reward gate (:func:`fcbv.data.labels.class_gate` with ``r_c = class_reward_threshold``, for
    each gate scope: annotations trusted, the default, and every label gated, the paper's), a
    reward histogram and the garments covered; bad shards are listed and left out."""
    data, errors = read_shards(path, skip_bad=True)
    primitives = [p.value for p in Primitive]
    counts = np.bincount(data["primitive"].astype(np.int64), minlength=len(primitives)) if len(data["primitive"]) else np.zeros(len(primitives), int)
    sources, source_counts = np.unique(data["source"], return_counts=True)
    policies, policy_counts = np.unique(np.asarray(data["policy"]).astype(str), return_counts=True)
    histogram, _ = np.histogram(data["reward"], bins=REWARD_BINS)
    return {
        "path": str(path),
        "transitions": int(len(data["reward"])),
        "episodes": int(len(np.unique(data["episode"]))),
        "primitives": dict(zip(primitives, counts.tolist())),
        "sources": dict(zip(sources.tolist(), source_counts.tolist())),
        "policies": dict(zip(policies.tolist(), policy_counts.tolist())),
        "class_reward_threshold": float(class_reward_threshold),
        "gated_primitives": gated_counts(data, class_reward_threshold, "self_supervised"),
        "gated_primitives_all": gated_counts(data, class_reward_threshold, "all"),
        "reward_histogram": {f"[{a:g}, {b:g})": int(n) for a, b, n in zip(REWARD_BINS[:-1], REWARD_BINS[1:], histogram)},
        "mean_reward": float(data["reward"].mean()) if len(data["reward"]) else 0.0,
        "coverage_bands": coverage_bands([transition_records(data)]),
        "garments": sorted(int(g) for g in np.unique(data["garment_id"])),
        "fling_styles": fling_styles(path, data),
        "bad_shards": errors,
    }


def fling_styles(path: str | Path, data: dict) -> dict:
    """Per garment style (:func:`fcbv.sim.garments.garment_styles`, with the collection's recorded
    garment settings): the Flings' ``count``, ``dcov_mean`` and ``no_gain``, the share that
    gained less than :data:`NO_GAIN`. Empty when the flung garments are not procedural ones (ids
    beyond the registry: garments loaded from meshes).

    Raises:
        ValueError: the recorded garment settings are not fields of this version's
            :class:`~fcbv.sim.garments.GarmentConfig`, so the styles cannot be drawn as collected.
    """
    from fcbv.sim.garments import GarmentError, garment_styles

    flings = np.asarray(data["primitive"]) == list(Primitive).index(Primitive.FLING)
    if not flings.any():
        return {}
    settings = (read_manifest(path).get("metadata") or {}).get("sim", {}).get("garments")
    ids = np.asarray(data["garment_id"], np.int64)[flings]
    try:
        styles = np.array(garment_styles(ids.tolist(), settings))
    except GarmentError:  # ids beyond the procedural registry: garments loaded from meshes
        return {}
    except TypeError as error:
        raise ValueError(f"{path}: the recorded garment settings (manifest metadata sim.garments) are not those of "
                         f"GarmentConfig ({error}), so the garments' styles cannot be drawn as collected") from error
    gain = (np.asarray(data["coverage_after"], np.float64) - np.asarray(data["coverage_before"], np.float64))[flings]
    return {str(style): {"count": int((styles == style).sum()), "dcov_mean": float(gain[styles == style].mean()),
                         "no_gain": float((gain[styles == style] < NO_GAIN).mean())} for style in sorted(set(styles))}


def transition_records(data: dict) -> list[dict]:
    """A dataset's transitions as records of :func:`coverage_bands` (``primitive`` name,
    ``coverage_before``, ``dcov``)."""
    names = [p.value for p in Primitive]
    before, after = np.asarray(data["coverage_before"], np.float64), np.asarray(data["coverage_after"], np.float64)
    return [{"primitive": names[int(p)], "coverage_before": float(b), "dcov": float(a - b)}
            for p, b, a in zip(data["primitive"], before, after)]


def band_label(band: dict) -> str:
    """``[low, high)`` of a :func:`coverage_bands` band (``>= low`` for the open last one)."""
    return f"[{band['low']:.2f}, {band['high']:.2f})" if band["high"] is not None else f">= {band['low']:.2f}"


def band_cell(band: dict) -> str:
    """A band's actions, then per primitive used its count (mean coverage change)."""
    used = [f"{k} {v['count']}" + ("" if v["dcov_mean"] is None else f" ({v['dcov_mean']:+.3f})")
            for k, v in band["primitives"].items() if v["count"]]
    return f"{band['actions']}: " + ", ".join(used) if used else "0"


def format_summary(summary: dict) -> str:
    lines = [f"{summary['path']}: {summary['transitions']} transitions, {summary['episodes']} episodes"]
    lines.append("primitives: " + ", ".join(f"{k} {v}" for k, v in summary["primitives"].items()))
    r_c = f"{summary['class_reward_threshold']:g}"
    lines.append(f"class loss: (annotated, or r > {r_c}: the default gate) "
                 + ", ".join(f"{k} {v}" for k, v in summary["gated_primitives"].items()))
    lines.append(f"            (r > {r_c} or annotated Done: the paper's gate on every label) "
                 + ", ".join(f"{k} {v}" for k, v in summary["gated_primitives_all"].items()))
    lines.append("sources:    " + ", ".join(f"{k} {v}" for k, v in summary["sources"].items()))
    lines.append("policies:   " + ", ".join(f"{k} {v}" for k, v in summary["policies"].items()))
    lines.append(f"reward:     mean {summary['mean_reward']:.3f}; " + ", ".join(f"{k} {v}" for k, v in summary["reward_histogram"].items()))
    lines.append("coverage before each transition (transitions: per primitive count (mean coverage change)):")
    lines += [f"            {band_label(b)} {band_cell(b)}" for b in summary["coverage_bands"]]
    garments = summary["garments"]
    lines.append(f"garments:   {len(garments)} ({', '.join(map(str, garments[:12]))}{' ...' if len(garments) > 12 else ''})")
    if summary.get("fling_styles"):
        lines.append(f"flings by garment style (count (mean coverage change, share gaining < {NO_GAIN:g})): "
                     + ", ".join(f"{k} {v['count']} ({v['dcov_mean']:+.3f}, {100 * v['no_gain']:.0f} %)"
                                 for k, v in summary["fling_styles"].items()))
    for error in summary["bad_shards"]:
        lines.append(f"bad shard:  {error}")
    return "\n".join(lines)
