"""What in a cloud tells how flat the garment is: cross-validated ridge regressions of each
state's coverage on the heights of its points and on the pooled features of a trained FCBV-Net
(its primitive head's input), folds grouped by garment so no garment is in training and test.

    python examples/coverage_cues.py --data data/cpu/oracle --checkpoint checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt \
        --out docs/results/coverage-cues/cues.json

Every state of the collection is one sample: ``num_points`` of its cloud drawn at random (seeded,
as a policy resamples), its recorded ``coverage_before`` the target. Per cue set the JSON holds
the mean absolute error of the predicted coverage and the AUC with which the prediction ranks
states at or above 0.80 and 0.90 over the others. This is what ``fcbv.models.fcbv_net.CoverageHead``
reads (the heights' mean and spread) and why.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from fcbv.data.shards import read_shards
from fcbv.io import atomic_write_bytes
from fcbv.models.fcbv_net import FCBVNet


def auc(score: np.ndarray, positive: np.ndarray) -> float:
    """The probability that a random positive scores above a random negative (ties: half)."""
    pos, neg = score[positive], score[~positive]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    return float((pos[:, None] > neg[None, :]).mean() + 0.5 * (pos[:, None] == neg[None, :]).mean())


def grouped_ridge(x: np.ndarray, y: np.ndarray, groups: np.ndarray, folds: int, lam: float, seed: int) -> np.ndarray:
    """Out-of-fold ridge predictions of ``y`` from standardised ``x`` ``(S, F)``, the folds split
    by ``groups`` (garments)."""
    x = (x - x.mean(0)) / (x.std(0) + 1e-9)
    x = np.c_[x, np.ones(len(x))]
    garments = np.unique(groups)
    np.random.default_rng(seed).shuffle(garments)
    out = np.empty_like(y)
    for fold in np.array_split(garments, folds):
        test = np.isin(groups, fold)
        a = x[~test]
        w = np.linalg.solve(a.T @ a + lam * np.eye(a.shape[1]), a.T @ y[~test])
        out[test] = x[test] @ w
    return out


def cues(data: dict, model: FCBVNet, num_points: int, seed: int, batch: int = 16) -> dict[str, np.ndarray]:
    """Per state: the heights' mean and standard deviation (metres) and the pooled input of the
    model's primitive head (mean centre || max-pooled features of the last set abstraction)."""
    rng = np.random.default_rng(seed)
    captured: dict = {}
    hook = model.primitive_head.register_forward_hook(lambda module, inputs, output: captured.update(x=inputs))
    heights, pooled = [], []
    try:
        with torch.no_grad():
            for start in range(0, len(data["points"]), batch):
                rows = range(start, min(start + batch, len(data["points"])))
                picks = [rng.choice(data["points"].shape[1], num_points, replace=False) for _ in rows]
                points = torch.from_numpy(np.stack([data["points"][i][p] for i, p in zip(rows, picks)]))
                colors = torch.from_numpy(np.stack([data["colors"][i][p] for i, p in zip(rows, picks)]).astype(np.float32) / 255.0)
                pixels = torch.from_numpy(np.stack([data["pixels"][i][p] for i, p in zip(rows, picks)]))
                model(points, colors, pixels)
                x, pos = captured["x"]
                pooled.append(torch.cat([pos.mean(1), x.amax(1)], dim=-1).numpy())
                heights.append(np.stack([points[..., 2].mean(1).numpy(), points[..., 2].std(1).numpy()], axis=1))
    finally:
        hook.remove()
    heights_all = np.concatenate(heights)
    return {"heights (mean, std)": heights_all, "height spread (std) only": heights_all[:, 1:],
            "pooled features": np.concatenate(pooled)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", required=True, help="a collection folder (fcbv collect)")
    parser.add_argument("--checkpoint", required=True, help="an FCBV-Net checkpoint whose pooled features are one cue")
    parser.add_argument("--num-points", type=int, default=1024)
    parser.add_argument("--folds", type=int, default=5)
    parser.add_argument("--ridge", type=float, default=10.0, help="ridge penalty on standardised cues")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True, help="JSON file written (temp file + rename)")
    args = parser.parse_args(argv)
    data, _ = read_shards(args.data)
    model = FCBVNet.load_checkpoint(args.checkpoint)
    coverage = data["coverage_before"].astype(np.float64)
    result = {"data": args.data, "checkpoint": args.checkpoint, "states": int(len(coverage)),
              "garments": int(len(np.unique(data["garment_id"]))), "num_points": args.num_points, "folds": args.folds,
              "ridge": args.ridge, "seed": args.seed, "states_at_or_above": {"0.80": int((coverage >= 0.8).sum()), "0.90": int((coverage >= 0.9).sum())},
              "cues": {}}
    for name, x in cues(data, model, args.num_points, args.seed).items():
        predicted = grouped_ridge(x.astype(np.float64), coverage, data["garment_id"], args.folds, args.ridge, args.seed)
        result["cues"][name] = {"features": int(x.shape[1]), "mae": float(np.abs(predicted - coverage).mean()),
                                "auc_0.80": auc(predicted, coverage >= 0.8), "auc_0.90": auc(predicted, coverage >= 0.9)}
        print(f"{name:28s} ({x.shape[1]:3d} features): MAE {result['cues'][name]['mae']:.3f}, "
              f"AUC >= 0.80 {result['cues'][name]['auc_0.80']:.3f}, >= 0.90 {result['cues'][name]['auc_0.90']:.3f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out, lambda f: f.write((json.dumps(result, indent=1) + "\n").encode()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
