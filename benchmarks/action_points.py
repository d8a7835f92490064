"""How far the 3D points FCBV-Net chooses lie from the ray casts of its pixels, and what grasping
at them instead does to the rollout.

    python benchmarks/action_points.py                               # the demo's garment alone
    python benchmarks/action_points.py --garments 460 455 470 481    # a batch of four

The zoo's default model on ONNX Runtime acts on the demo's simulator settings
(``configs/sim/demo.yaml``: 2.5 cm edges, 5,000 points), every garment with crumple seed 0. Per
action it prints the largest distance (mm) between the observed cloud points the policy chose
and the points the environment's ray casts of their pixels give (what it grasps by default),
and for a PickPlace how far its place head's cloud point lies from the table point under its
pixel (where it places; they differ by the perspective of a point above the table). Then the
per-step coverages of the same rollout run twice: on the pixels (the default) and on the
policy's points (``points=True``). Appends one JSON line per run to ``--out`` (default
``benchmarks/results/action_points.jsonl``) with the code measured: per environment the largest
distance and the two coverage sequences.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fcbv.cli.onnx_model import onnx_model, onnx_policy
from fcbv.policy.select import decision_action
from fcbv.sim.camera import CameraConfig
from fcbv.sim.env import GarmentEnv, SimConfig
from fcbv.sim.garments import GarmentConfig


def chosen_place(decision: dict) -> np.ndarray:
    """The x, y of a PickPlace decision's place (``p2_xyz``: a cloud point, or mirrored)."""
    return np.asarray(decision["p2_xyz"], np.float64)[:2]


def rollout(env: GarmentEnv, policy, garments: list[int], steps: int, points: bool, measure: bool,
            largest: list[float] | None = None) -> list[list[float]]:
    """Per step the coverages; with ``measure``, a line per action with its point distances and
    each environment's largest distance (mm) kept in ``largest``."""
    observations = env.reset(garments, seed=[0] * len(garments))
    coverages = []
    for step in range(steps):
        decisions = policy.decide(observations)
        actions = [decision_action(d, points) for d in decisions]
        if measure:
            pixels = np.array([[a.p1, a.p2] for a in actions], np.float64)
            cast, _ = env.raycast_each(pixels)
            for b, d in enumerate(decisions):
                if d["primitive"] == "done":
                    continue
                grasps = 1 if d["primitive"] == "pick_place" else 2  # a PickPlace places under p2
                chosen = np.array([d["p1_xyz"], d["p2_xyz"]], np.float64)[:grasps]
                mm = 1000.0 * np.linalg.norm(cast[b, :grasps] - chosen, axis=1)
                if largest is not None:
                    largest[b] = max(largest[b], float(mm.max()))
                place = ""
                if grasps == 1:  # the place head's cloud point against the table point under p2, in the table plane
                    table = env.table_points(pixels[b : b + 1, 1])[0]
                    place = f"; place: |table point - cloud point| {1000.0 * np.linalg.norm(table[:2] - chosen_place(d)):.3f} mm in x, y"
                print(f"step {step + 1} env {b} {d['primitive']:<10s} |ray cast - cloud point| max {mm.max():.6f} mm{place}")
        observations, _, coverage, _ = env.step(actions)
        coverages.append(np.round(coverage, 3).tolist())
    return coverages


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--garments", type=int, nargs="+", default=[460])
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "action_points.jsonl"),
                        help="JSON lines file the run is appended to ('' writes none)")
    args = parser.parse_args()
    from provenance import provenance, record

    config = SimConfig(garments=GarmentConfig(edge_length=0.025), camera=CameraConfig(num_points=5000))
    env = GarmentEnv(config)
    policy = onnx_policy(onnx_model(None)[0])
    largest = [0.0] * len(args.garments)
    pixels = rollout(env, policy, args.garments, args.steps, points=False, measure=True, largest=largest)
    points = rollout(env, policy, args.garments, args.steps, points=True, measure=False)
    for step, (a, b) in enumerate(zip(pixels, points)):
        print(f"step {step + 1} coverage on pixels {a}  on points {b}{'' if a == b else '  (differs)'}")
    row = {**provenance(), "garments": args.garments, "steps": args.steps, "num_points": config.camera.num_points,
           "largest_mm": [round(v, 6) for v in largest],
           "coverage_pixels": [list(c) for c in zip(*pixels)], "coverage_points": [list(c) for c in zip(*points)]}
    record([row], args.out)


if __name__ == "__main__":
    main()
