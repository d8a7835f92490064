"""How well NN_Q ranks the pairs of one state: on a branching dataset (configs/collect/cpu-branch.yaml,
``branches > 0``), every state holds the pair the policy took and several alternatives, each
simulated from that state, so the pair head's values can be compared with what each pair really
gained. For each checkpoint and each state with at least ``--min_pairs`` Fling or Drag pairs:

- the Spearman rank correlation, over the state's pairs, of NN_Q's value with the coverage gain;
- the gain of NN_Q's best-valued pair minus the mean gain of the state's pairs (what choosing by
  NN_Q wins over choosing one of them at random), beside the same for the best pair (the ceiling);
- the same two for the pairs' grasp width (metres between the two points) as the score: how
  much a rule as plain as "the wider, the better" tells.

Each state's cloud is resampled to the model's N points, keeping the points the pairs grasp
(the actions are observed points), so every pair is scored on its own points.

    python examples/pair_ranking.py data/cpu/branch-unseen checkpoints/fcbv-cpu/7/fcbv-cpu.ckpt \
        runs/fcbv-cpu-branch-value/checkpoints/last.ckpt --out docs/results/branch-value/ranking.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from fcbv.data.shards import read_shards
from fcbv.io import atomic_write_bytes
from fcbv.policy.select import nearest_indices
from fcbv.vocabulary import PAIR_HEADS, Primitive

TWO_GRIPPERS = (list(Primitive).index(Primitive.FLING), list(Primitive).index(Primitive.DRAG))


def states(data: dict, min_pairs: int) -> list[np.ndarray]:
    """Index arrays of the transitions that share one state (episode and step), Fling or Drag
    ones only, with at least ``min_pairs`` of them."""
    keep = np.isin(data["primitive"], TWO_GRIPPERS)
    keys = data["episode"].astype(np.int64) * 1000 + data["step"].astype(np.int64)
    groups = [np.flatnonzero(keep & (keys == k)) for k in np.unique(keys[keep])]
    return [g for g in groups if len(g) >= min_pairs]


def summary(x: list[float]) -> dict:
    """Mean, 95 % half-width (normal) and count."""
    x = np.asarray(x, dtype=np.float64)
    half = 1.96 * x.std(ddof=1) / np.sqrt(len(x)) if len(x) > 1 else float("nan")
    return {"mean": float(x.mean()), "ci95": float(half), "n": int(len(x))}


def ranking(scores: list[np.ndarray], gains: list[np.ndarray]) -> dict:
    """Within-state Spearman of ``scores`` with ``gains`` (states where both vary) and the gain
    of the best-scored pair minus the state's mean gain."""
    rhos = [float(spearmanr(s, g)[0]) for s, g in zip(scores, gains) if np.ptp(s) > 0 and np.ptp(g) > 0]
    wins = [float(g[np.argmax(s)] - g.mean()) for s, g in zip(scores, gains)]
    return {"spearman": summary(rhos), "best_scored_minus_mean_gain": summary(wins)}


def grasps_of(data: dict, group: np.ndarray) -> np.ndarray:
    """``(len(group), 2)`` the observed points each pair grasps: those whose pixels the actions
    took (the nearest ones; 0 px away for collected data)."""
    pixels = data["pixels"][int(group[0])]
    return np.stack([nearest_indices(data[p][group], pixels) for p in ("p1", "p2")], axis=1)


def gains_of(data: dict, group: np.ndarray) -> np.ndarray:
    return data["coverage_after"][group] - data["coverage_before"][group]


def nn_q_values(model_path: str, data: dict, groups: list[np.ndarray], num_points: int, device: str, seed: int) -> list[np.ndarray]:
    """NN_Q's value of every pair of every state, each state's cloud resampled to ``num_points``
    with the grasped points kept."""
    from fcbv.models.fcbv_net import FCBVNet
    from fcbv.policy.torch_backend import TorchBackend

    backend = TorchBackend(FCBVNet.load_checkpoint(model_path), device)
    rng = np.random.default_rng(seed)
    out = []
    for group in groups:
        first = int(group[0])
        points, pixels, colors = data["points"][first], data["pixels"][first], data["colors"][first] / 255.0
        grasps = grasps_of(data, group)
        needed = np.unique(grasps)
        rest = np.setdiff1d(np.arange(len(points)), needed)
        chosen = np.concatenate([needed, rng.choice(rest, num_points - len(needed), replace=False)])
        where = {int(v): i for i, v in enumerate(chosen)}
        d = backend.scores(points[chosen][None], colors[chosen][None], pixels[chosen][None])["descriptors"][0]
        values = []
        for k, (a, b) in zip(group, grasps):
            heads = PAIR_HEADS[list(Primitive)[int(data["primitive"][k])].value]
            values.append(float(backend.pair_values(d[heads[0], [where[int(a)]]], d[heads[1], [where[int(b)]]])[0]))
        out.append(np.asarray(values))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("data", help="A branching dataset folder")
    parser.add_argument("checkpoints", nargs="+", help="FCBV-Net checkpoints to compare")
    parser.add_argument("--num_points", type=int, default=1024, help="Points per cloud (the model's N)")
    parser.add_argument("--min_pairs", type=int, default=4, help="Fewest Fling/Drag pairs a state needs")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--seed", type=int, default=0, help="Seeds the resampling")
    parser.add_argument("--out", default=None, help="Write the results as JSON here")
    args = parser.parse_args()
    data, _ = read_shards(args.data)
    groups = states(data, args.min_pairs)
    if not groups:
        raise SystemExit(f"{args.data}: no state with {args.min_pairs} or more Fling/Drag pairs (collect with branches > 0)")
    gains = [gains_of(data, g) for g in groups]
    widths = [np.linalg.norm(np.diff(data["points"][int(g[0])][grasps_of(data, g)], axis=1)[:, 0], axis=-1) for g in groups]
    results = {"data": args.data, "states": len(groups), "pairs": int(sum(map(len, groups))),
               "best_pair_minus_mean_gain": summary([float(g.max() - g.mean()) for g in gains]),
               "width": ranking(widths, gains),
               "models": [{"checkpoint": c, **ranking(nn_q_values(c, data, groups, args.num_points, args.device, args.seed), gains)}
                          for c in args.checkpoints]}
    text = json.dumps(results, indent=1)
    print(text)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(Path(args.out), lambda f: f.write((text + "\n").encode()))


if __name__ == "__main__":
    main()
