"""How much of a Fling's outcome its grasp pair decides, and how much where exactly the grippers
close: the noise in a label that one rollout gives a pair.

From seeded crumpled starts of unseen garments (the CPU table's simulator settings: 2.5 cm edges,
2,048 observed points), ``--pairs`` random Fling pairs per state (grasps at least 0.40 m apart,
:func:`fcbv.policy.exploration.alternative_actions`, as a branching collection draws them), each
simulated ``--rollouts`` times from a copy of the state:

- rollout 0: the pair as drawn;
- rollout 1: the pair as drawn again (what the simulator itself repeats);
- rollouts 2...: each grasp moved to a uniform other observed point within ``--jitter`` metres of
  it (by default 2 cm, less than the simulated grippers' 2.5 cm grasp radius: a grasp a policy
  can hardly tell from the drawn one).

Writes one row per rollout (state, pair, rollout, grasp points, coverage before and after,
reward), and ``--summary`` prints, for the coverage change and the reward: the spread between
pairs and within a pair (SDs, pairs centred on their state), the share of the variance the pair
explains (intraclass correlation), the correlation of two rollouts of one pair (a one-rollout
label's test-retest reliability), and how often the pair that is best by its drawn rollout is
also best by the mean of its moved ones.

    python examples/fling_label_noise.py --seeds 0 --garments 24 --out docs/results/fling-label-noise/seed0.json
    python examples/fling_label_noise.py --summary docs/results/fling-label-noise/seed*.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from fcbv.io import atomic_write_bytes


def moved_pair(points: np.ndarray, pair: tuple[int, int], jitter: float, rng: np.random.Generator) -> tuple[int, int]:
    """``pair``'s two observed-point indices, each replaced by a uniform other observed point
    within ``jitter`` metres of it (kept where it has none). ``points`` ``(N, 3)``."""
    out = []
    for index in pair:
        near = np.flatnonzero(np.square(points - points[index]).sum(axis=1) <= jitter * jitter)
        near = near[near != index]
        out.append(int(near[rng.integers(len(near))]) if len(near) else int(index))
    return out[0], out[1]


def state_rollouts(env, side, garment: int, seed: int, pairs: int, rollouts: int, jitter: float,
                   min_width: float) -> list[dict]:
    """The rows of one start: ``pairs`` x ``rollouts`` Flings, simulated together in ``side``."""
    from fcbv.policy.exploration import alternative_actions
    from fcbv.vocabulary import Action, Primitive

    obs = env.reset([garment], seed=[seed])[0]
    positions = env.garment_positions()[0]
    before = float(env.coverage[0])
    rng = np.random.default_rng([seed, garment, 23])
    drawn = alternative_actions(obs, Action(Primitive.FLING, (0.0, 0.0), (0.0, 0.0)), pairs, rng, min_width)
    pixels = np.asarray(obs.pixels, np.float64)
    points = np.asarray(obs.points, np.float64)
    index_of = {tuple(map(float, p)): i for i, p in enumerate(pixels)}
    actions, keys = [], []
    for m, action in enumerate(drawn):
        pair = (index_of[tuple(action.p1)], index_of[tuple(action.p2)])
        for r in range(rollouts):
            a, b = pair if r < 2 else moved_pair(points, pair, jitter, rng)
            actions.append(Action(Primitive.FLING, tuple(map(float, pixels[a])), tuple(map(float, pixels[b]))))
            keys.append((m, r, a, b))
    side.reset([garment] * len(actions), seed=[seed] * len(actions), positions=[positions] * len(actions))
    _, rewards, after, _ = side.step(actions)
    return [{"garment": garment, "seed": seed, "pair": m, "rollout": r, "grasps": [points[a].tolist(), points[b].tolist()],
             "before": before, "after": float(after[k]), "reward": float(rewards[k])}
            for k, (m, r, a, b) in enumerate(keys)]


def _table(rows: list[dict]) -> dict[tuple[int, int], np.ndarray]:
    """Per start, the ``(pairs, rollouts, 2)`` array of coverage change and reward."""
    starts: dict[tuple[int, int], dict[tuple[int, int], tuple[float, float]]] = {}
    for r in rows:
        starts.setdefault((r["garment"], r["seed"]), {})[(r["pair"], r["rollout"])] = (r["after"] - r["before"], r["reward"])
    out = {}
    for key, cells in starts.items():
        pairs = 1 + max(m for m, _ in cells)
        rollouts = 1 + max(r for _, r in cells)
        out[key] = np.array([[cells[(m, r)] for r in range(rollouts)] for m in range(pairs)], np.float64)
    return out


def label_noise(rows: list[dict]) -> dict[str, dict[str, float]]:
    """The statistics of ``--summary`` (see the module docstring), per outcome ``dcov`` and
    ``reward``; the moved rollouts (2...) are the within-pair sample, rollout 0 the label."""
    tables = _table(rows)
    out = {}
    for col, name in enumerate(("dcov", "reward")):
        repeat, best, first, second = [], [], [], []
        ss_within = ss_between = 0.0
        df_within = df_between = 0
        k = None
        for t in tables.values():
            values = t[..., col]
            moved = values[:, 2:]
            pairs, k = moved.shape
            pair_means = moved.mean(axis=1)
            ss_within += float(np.square(moved - pair_means[:, None]).sum())
            df_within += pairs * (k - 1)
            ss_between += float(k * np.square(pair_means - pair_means.mean()).sum())
            df_between += pairs - 1
            repeat.append(float(np.abs(values[:, 0] - values[:, 1]).max()))
            first.append(moved[:, 0] - moved[:, 0].mean())
            second.append(moved[:, 1] - moved[:, 1].mean())
            best.append(int(np.argmax(values[:, 0]) == np.argmax(pair_means)))
        ms_within, ms_between = ss_within / df_within, ss_between / df_between
        var_between = max((ms_between - ms_within) / k, 0.0)  # one-way random effects, pairs nested in starts
        out[name] = {
            "starts": len(tables), "pairs": df_between + len(tables), "moved_rollouts": k,
            "repeat_max_abs": max(repeat),
            "between_sd": float(np.sqrt(var_between)), "within_sd": float(np.sqrt(ms_within)),
            "icc": var_between / (var_between + ms_within) if var_between + ms_within > 0 else 0.0,
            "retest_r": float(np.corrcoef(np.concatenate(first), np.concatenate(second))[0, 1]),
            "best_agrees": float(np.mean(best)),
        }
    return out


def summary(rows: list[dict]) -> str:
    """The printed form of :func:`label_noise`."""
    lines = []
    for name, s in label_noise(rows).items():
        lines.append(f"{name}: {s['starts']} starts, {s['pairs']} pairs, {s['moved_rollouts']} moved rollouts each; "
                     f"same pair again: largest difference {s['repeat_max_abs']:.2g}")
        lines.append(f"    SD between pairs {s['between_sd']:.3f}, within a pair {s['within_sd']:.3f}, "
                     f"share of variance the pair explains (ICC) {s['icc']:.2f}")
        lines.append(f"    two moved rollouts of one pair: r = {s['retest_r']:.2f}; best pair by its drawn rollout "
                     f"is best by its moved mean in {100 * s['best_agrees']:.0f} % of starts")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="crumple seeds; every unseen garment with each")
    parser.add_argument("--garments", type=int, default=0, help="the first this many unseen garments (0: all)")
    parser.add_argument("--pairs", type=int, default=6, help="random Fling pairs per start")
    parser.add_argument("--rollouts", type=int, default=6, help="rollouts per pair: as drawn, again, then moved (>= 4)")
    parser.add_argument("--jitter", type=float, default=0.02, help="metres a moved grasp may lie from the drawn one")
    parser.add_argument("--min_width", type=float, default=0.40, help="metres between the two grasps, as v7 flings")
    parser.add_argument("--sim_config", default="configs/eval/cpu.yaml",
                        help="the simulator settings: this config's sim block (default: the CPU table's)")
    parser.add_argument("--out", help="JSON file of the rows")
    parser.add_argument("--summary", nargs="+", metavar="JSON", help="print the summary of written files instead")
    args = parser.parse_args()
    if args.summary:
        rows = [r for path in args.summary for r in json.loads(Path(path).read_text())]
        print(summary(rows))
        return
    if args.rollouts < 4:
        parser.error(f"--rollouts must be >= 4 (as drawn, again, and two moved), got {args.rollouts}")

    from fcbv.sim.env import GarmentEnv, load_sim_config

    sim = load_sim_config(args.sim_config)
    env, side = GarmentEnv(sim), GarmentEnv(sim)
    unseen = list(env.registry.unseen_ids)[: args.garments or None]
    rows = []
    for seed in args.seeds:
        for garment in unseen:
            start = state_rollouts(env, side, garment, seed, args.pairs, args.rollouts, args.jitter, args.min_width)
            gains = np.array([r["after"] - r["before"] for r in start]).reshape(args.pairs, args.rollouts)
            print(garment, seed, f"before {start[0]['before']:.2f}", " ".join(f"{g.mean():+.2f}±{g.std():.2f}" for g in gains),
                  flush=True)
            rows += start
    if args.out:
        data = json.dumps(rows).encode()
        atomic_write_bytes(Path(args.out), lambda f: f.write(data))
    print(summary(rows))


if __name__ == "__main__":
    main()
