"""Collector throughput: transitions per minute written to shards.

    python benchmarks/collect_speed.py --device cpu --batch 1 8 --policy oracle random
    python benchmarks/collect_speed.py --device cuda:0 --batch 8 64 --policy oracle random

Each (policy, batch size): one batch of episodes of ``--steps`` actions (crumple, observe,
policy, primitive, observation, coverage, shard write), timed end to end by
:func:`fcbv.data.collect.collect` into a temporary folder. A one-environment, one-action run
first compiles the kernels, so every row is warm. Prints one JSON line per row (the machine,
the code measured and the settings) and appends them to ``--out`` (default
``benchmarks/results/collect_speed.jsonl``; ``''`` writes none).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path


def measure(config, batch: int, steps: int, policy: str) -> dict:
    from fcbv.data.collect import collect

    with tempfile.TemporaryDirectory() as tmp:
        run = replace(config, out=tmp, policy=policy, batch_size=batch, max_steps=steps, target=batch * steps)
        start = time.perf_counter()
        writer = collect(run, progress=False)
        wall = time.perf_counter() - start
        count = writer.count
    return {
        "policy": policy, "batch": batch, "steps": steps, "transitions": count,
        "wall_s": round(wall, 2), "transitions_per_min": round(60.0 * count / wall, 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--batch", type=int, nargs="+", default=[1, 8])
    parser.add_argument("--policy", nargs="+", default=["oracle", "random"])
    parser.add_argument("--steps", type=int, default=4, help="actions per episode (collect config default)")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "collect_speed.jsonl"),
                        help="JSON lines file the rows are appended to ('' writes none)")
    args = parser.parse_args()

    import warp as wp
    from provenance import provenance, record, warp_machine

    from fcbv.data.collect import CollectConfig

    wp.config.quiet = True
    config = CollectConfig(device=args.device)
    measure(config, 1, 1, "random")  # compile kernels, record graphs
    machine = {"device": warp_machine(wp.get_device(args.device)), **provenance()}
    rows = [{**machine, **measure(config, batch, args.steps, policy)} for policy in args.policy for batch in args.batch]
    record(rows, args.out)


if __name__ == "__main__":
    main()
