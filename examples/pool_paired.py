"""One method against a reference, paired trial by trial, within and across several evaluations.

    python examples/pool_paired.py --method "FCBV-Net oracle 5200" --reference "FCBV-Net oracle 1300" \
        --out docs/results/data-scale-pooled.md docs/results/data-scale-*/results.json

Each ``results.json`` (written by ``fcbv evaluate``) ran both methods on identical seeded starts;
the script checks that the starts match, then writes one row per file and a pooled row over every
trial of every file: the FinalCovH5 difference (mean, 95 % half-width, paired t, above/equal/
below) from :func:`fcbv.eval.metrics.paired_difference`. Pooling is sound where the files' starts
are distinct draws; a set re-run on another simulator repeats its garments and crumple seeds, so
the script names every file's device and seed beside its row.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from fcbv.eval.metrics import coverage_after, pad_trajectory, paired_difference
from fcbv.io import atomic_write_bytes


def final_coverages(results: dict, method: str, condition: str) -> tuple[np.ndarray, list]:
    """FinalCovH5 per trial ``(T,)`` and the starts of ``method`` under ``condition``."""
    try:
        row = results["methods"][method][condition]
    except KeyError:
        raise SystemExit(f"no method {method!r} with condition {condition!r}; methods: {', '.join(results['methods'])}") from None
    config = results["config"]
    padded = np.stack([pad_trajectory(t, config["max_actions"]) for t in row["trajectories"]])  # a trial that said Done keeps its coverage
    return coverage_after(padded, config.get("final_actions", 5)), row["starts"]


def row(label: str, d: dict) -> str:
    return (f"| {label} | {d['trials']} | {d['mean']:+.3f} ± {d['ci95']:.3f} | {d['t']:.2f} | "
            f"{d['above']}/{d['equal']}/{d['below']} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", nargs="+", type=Path, help="results.json files of fcbv evaluate")
    parser.add_argument("--method", required=True)
    parser.add_argument("--reference", required=True)
    parser.add_argument("--condition", default="unseen")
    parser.add_argument("--out", type=Path, default=None, help="Markdown file to write (printed either way)")
    args = parser.parse_args()

    lines = [f"{args.method} against {args.reference}, {args.condition} garments, FinalCovH5 paired trial by trial:", "",
             "| results | trials | ΔFinalCovH5 ↑ | t | above/equal/below |", "|---|---:|---:|---:|---:|"]
    ours, theirs = [], []
    for path in args.results:
        results = json.loads(path.read_text())
        a, starts_a = final_coverages(results, args.method, args.condition)
        b, starts_b = final_coverages(results, args.reference, args.condition)
        if starts_a != starts_b:
            raise SystemExit(f"{path}: {args.method!r} and {args.reference!r} did not run the same starts")
        config = results["config"]
        label = f"`{path.parent.name}` (device {config.get('device', 'cpu')}, seed {config.get('seed')})"
        lines.append(row(label, paired_difference(a, b)))
        ours.append(a)
        theirs.append(b)
    lines.append(row(f"pooled, {len(args.results)} files", paired_difference(np.concatenate(ours), np.concatenate(theirs))))
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.out is not None:
        atomic_write_bytes(args.out, lambda f: f.write(text.encode()))


if __name__ == "__main__":
    main()
