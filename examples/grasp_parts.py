"""Where on the garment a policy's flings and drags take hold: for each grasp, the simulated
particle nearest to the grasp point, read in the garment's flat pattern (its canonical
coordinates), and the landmark (shoulders, hem corners, sleeve cuffs, collar) nearest to it there.

Rolls a policy out from seeded crumpled starts of the CPU-scale simulator (2.5 cm edges, 2,048
observed points, at most 8 actions, as the CPU table) and writes one row per action: primitive,
coverage before and after, and for Fling and Drag the two grasps' vertices, canonical
coordinates, nearest landmarks and the grasp width. ``--summary`` prints, per primitive, how
often each pair of landmarks was grasped and what those actions gained.

    python examples/grasp_parts.py --policy oracle --style long_sleeve --seeds 0 1 --out docs/results/grasp-parts/oracle.json
    python examples/grasp_parts.py --policy oracle --landmark_reach 0.10 --style long_sleeve --seeds 0 1 --out .../oracle-reach.json
    python examples/grasp_parts.py --policy fcbv --checkpoint checkpoints/fcbv-cpu/7/fcbv-cpu.ckpt --style long_sleeve --seeds 0 1 --out .../v7.json
    python examples/grasp_parts.py --policy fcbv --checkpoint runs/fcbv-cpu/checkpoints/last.ckpt --done_at_coverage none --out .../m.json
    python examples/grasp_parts.py --summary docs/results/grasp-parts/*.json
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

import numpy as np

from fcbv.io import atomic_write_bytes


def landmark_of(canonical: np.ndarray, marks: dict[str, np.ndarray]) -> tuple[str, float]:
    """The landmark whose mean canonical position is nearest to ``canonical`` (2,), and the distance."""
    return min(((name, float(np.linalg.norm(canonical - m))) for name, m in marks.items()), key=lambda kv: kv[1])


def rollout(policy, env, starts: list[tuple[int, int]], max_actions: int) -> list[dict]:
    """One row per executed action of every start, in order."""
    rows = []
    for garment_id, seed in starts:
        observations = env.reset([garment_id], seed=[seed])
        garment = env.batch.garments[0]
        canonical = garment.canonical[:, :2]
        marks = {name: canonical[index].mean(0) for name, index in garment.labels.items()}
        policy.reset(env)
        coverages = [float(env.coverage[0])]
        for _ in range(max_actions):
            if env.done.all():
                break
            actions = policy.act(observations)
            action = actions[0]
            row = {"garment": garment_id, "seed": seed, "style": garment.style, "primitive": action.primitive.value,
                   "before": float(env.coverage[0])}
            if action.primitive.value in ("fling", "drag"):
                positions = env.garment_positions()[0]
                grasps, _, _ = env.action_points(actions)
                row["parts"] = []
                for point in grasps[0]:
                    vertex = int(np.argmin(np.linalg.norm(positions - point, axis=1)))
                    name, distance = landmark_of(canonical[vertex], marks)
                    row["parts"].append({"vertex": vertex, "canonical": canonical[vertex].tolist(), "landmark": name,
                                         "distance": distance})
                row["width"] = float(np.linalg.norm(grasps[0][0] - grasps[0][1]))
            observations, _, after, _ = env.step(actions)
            row["after"] = float(after[0])
            rows.append(row)
            coverages.append(float(after[0]))
        print(garment_id, seed, garment.style, " ".join(f"{c:.2f}" for c in coverages), flush=True)
    return rows


def summary(rows: list[dict]) -> str:
    """Per primitive: actions, mean gain, median width, and per grasped landmark pair (sides
    merged: ``shoulder+shoulder`` is both shoulders or one twice) count and mean gain; then the
    episodes' end coverage."""
    lines = []
    for primitive in ("fling", "drag"):
        taken = [r for r in rows if r["primitive"] == primitive and "parts" in r]
        if not taken:
            continue
        gain = lambda rs: float(np.mean([r["after"] - r["before"] for r in rs]))
        lines.append(f"{primitive}: {len(taken)} actions, mean gain {gain(taken):+.3f}, median width "
                     f"{np.median([r['width'] for r in taken]):.2f} m")
        pairs = collections.defaultdict(list)
        for r in taken:
            pairs["+".join(sorted(p["landmark"].split("_")[-1] for p in r["parts"]))].append(r)
        for key, rs in sorted(pairs.items(), key=lambda kv: -len(kv[1])):
            lines.append(f"    {key:20s} {len(rs):3d}  gain {gain(rs):+.3f}")
    ends = {}
    for r in rows:
        ends[(r["garment"], r["seed"])] = r["after"]
    lines.append(f"episodes: {len(ends)}, end coverage mean {np.mean(list(ends.values())):.3f}, "
                 f"ending >= 0.80: {sum(v >= 0.8 for v in ends.values())}")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", choices=["oracle", "fcbv"], default="oracle")
    parser.add_argument("--checkpoint", help="--policy fcbv: the FCBV-Net checkpoint")
    parser.add_argument("--done_at_coverage", type=lambda v: None if v == "none" else float(v), default=0.90,
                        help="--policy fcbv: selection.done_at_coverage (v7's 0.90); none for a network without a coverage head")
    parser.add_argument("--landmark_reach", type=float, default=0.0, help="--policy oracle: OracleConfig.landmark_reach (m)")
    parser.add_argument("--style", default="long_sleeve", help="the unseen garments of this style")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="crumple seeds; every garment with each")
    parser.add_argument("--max_actions", type=int, default=8)
    parser.add_argument("--sim_config", default="configs/eval/cpu.yaml",
                        help="the simulator settings: this config's sim block (default: the CPU table's)")
    parser.add_argument("--out", help="JSON file of the rows")
    parser.add_argument("--summary", nargs="+", metavar="JSON", help="print the summary of written files instead")
    args = parser.parse_args()
    if args.summary:
        for path in args.summary:
            print(f"== {path}\n{summary(json.loads(Path(path).read_text()))}")
        return

    from fcbv.policy.factory import make_policy
    from fcbv.policy.oracle import OracleConfig
    from fcbv.policy.select import PolicyConfig
    from fcbv.sim.env import GarmentEnv, load_sim_config
    from fcbv.sim.garments import sample_params

    if args.policy == "fcbv" and not args.checkpoint:
        parser.error("--policy fcbv needs --checkpoint")
    sim = load_sim_config(args.sim_config)
    env = GarmentEnv(sim)
    unseen = list(env.registry.unseen_ids)
    garments = [g for g in unseen if sample_params(g, sim.garments)[0] == args.style]
    if not garments:
        parser.error(f"no unseen garment of style {args.style!r}")
    starts = [(g, s) for s in args.seeds for g in garments]
    if args.policy == "fcbv":
        policy = make_policy("fcbv", checkpoint=args.checkpoint,
                             selection=PolicyConfig(num_points=1024, min_grasp_width=0.40, done_at_coverage=args.done_at_coverage))
    else:
        policy = make_policy("oracle", oracle=OracleConfig(landmark_reach=args.landmark_reach))
    rows = rollout(policy, env, starts, args.max_actions)
    if args.out:
        data = json.dumps(rows).encode()
        atomic_write_bytes(Path(args.out), lambda f: f.write(data))
    print(summary(rows))


if __name__ == "__main__":
    main()
