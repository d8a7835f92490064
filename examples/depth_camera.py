"""The policy from a depth camera beside the table, end to end in the simulator.

Crumples a garment, renders it from a camera at another pose than the policy's overhead one
(a robot's head or wrist camera), writes that view as a robot would hand it to ``fcbv infer``
(``depth``, ``K``, ``table_from_camera``, ``rgb``), runs ``fcbv infer`` on it and draws the
decision in both frames: the depth camera's image with the chosen points (``camera.p1_pixel``,
``camera.p2_pixel``) and the observation the policy's overhead camera would make of the garment
that view shows, what the policy decided on (``p1``, ``p2``).

    python examples/depth_camera.py --out docs/figures/depth-camera.png
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--garment", type=int, default=460)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--position", type=float, nargs=3, default=(0.9, -0.7, 1.2), help="the depth camera, table frame (m)")
    parser.add_argument("--model", default="fcbv-cpu")
    parser.add_argument("--out", default="outputs/depth-camera.png")
    args = parser.parse_args()

    from fcbv.cli import parse_subcommand
    from fcbv.policy.depth import load_depth_view, view_observation
    from fcbv.sim import show
    from fcbv.sim.camera import Camera, CameraConfig
    from fcbv.sim.env import GarmentEnv
    from fcbv.vocabulary import Action

    sim = parse_subcommand("demo", [])["sim"]  # the demo's garment resolution
    env = GarmentEnv(sim)
    env.reset([args.garment], seed=[args.seed])
    camera = Camera(CameraConfig(image_size=320, fov_deg=50.0, position=tuple(args.position)))
    images = camera.render(env.batch, env.sim.particle_q)
    K = camera.K.copy()
    K[:2, 2] -= 0.5  # OpenCV's convention: a pixel's centre at its integer coordinates
    with tempfile.TemporaryDirectory() as tmp:
        view_file = Path(tmp) / "view.npz"
        np.savez(view_file, depth=images.depth[0], K=K, table_from_camera=camera.world_from_camera_pose, rgb=images.rgb[0])
        result = subprocess.run([sys.executable, "-m", "fcbv", "infer", str(view_file), "--model", args.model],
                                capture_output=True, text=True, check=True)
        decision = json.loads(result.stdout)
        view = load_depth_view(view_file)
    print(json.dumps(decision, indent=1))

    primitive = decision["primitive"]
    side = show.caption(images.rgb[0], f"depth camera: {primitive}",
                        None if primitive == "done" else Action(primitive, decision["camera"]["p1_pixel"], decision["camera"]["p2_pixel"]))
    overhead = Camera(CameraConfig())
    seen = view_observation(view, overhead, np.random.default_rng(0))  # what fcbv infer decided on (its --seed 0)
    top = show.caption(show.splat(seen.pixels, seen.colors, overhead.config.image_size), f"policy's view: {primitive}",
                       None if primitive == "done" else Action(primitive, decision["p1"], decision["p2"]))
    top = np.asarray(show.Image.fromarray(top).resize((320, 320)))
    out = show.save_image(show.strip([side, top]), args.out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
