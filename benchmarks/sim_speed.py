"""Wall seconds per Fling for B garments simulated in one batched model.

    python benchmarks/sim_speed.py --device cpu --batch 1 8
    python benchmarks/sim_speed.py --device cuda:0 --batch 1 8 64

Each batch size: B training garments are crumpled (not timed), then every environment executes
one Fling grasping its shoulders (timed: the primitive and the settling that follows, not the
observation). The crumple compiles the kernels and records the CUDA graph, so the Fling is
timed warm. Prints one JSON line per batch size and appends them to ``--out`` (default
``benchmarks/results/sim_speed.jsonl``) with the machine, the code measured and Warp's version.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np


def fling_scripts(env, prim):
    """A Fling by the two shoulders of every environment's garment."""
    q = env.sim.positions()
    pixels = np.zeros((env.num_envs, 2, 2))
    for b, garment in enumerate(env.batch.garments):
        sl = env.batch.env_slice(b)
        shoulders = [q[sl][garment.labels[name]].mean(axis=0) for name in ("left_shoulder", "right_shoulder")]
        pixels[b] = env.camera.project(np.stack(shoulders))
    points, _ = env.camera.raycast_pixels(env.batch, env.sim.particle_q, pixels)
    return [
        prim.fling_script(prim.ScriptContext(env.sim, b), points[b, 0], points[b, 1], env.config.primitives)
        for b in range(env.num_envs)
    ]


def time_fling(env, prim, batch: int, seed: int, profile: bool = False) -> dict:
    import warp as wp

    ids = list(range(batch))
    # the crumple inside reset runs every kernel of the fling: it compiles them and records the
    # CUDA graph, so the timed fling below is warm
    env.reset(ids, seed=[seed + i for i in ids])
    coverage_before = env.current_coverage()
    scripts = fling_scripts(env, prim)
    wp.synchronize()
    profiler = None
    if profile:
        import cProfile

        profiler = cProfile.Profile()
        profiler.enable()
    start = time.perf_counter()
    sim_start = env.sim.time
    prim.execute(env.sim, scripts, env.config.primitives)
    wp.synchronize()
    wall = time.perf_counter() - start
    if profiler is not None:
        import pstats

        profiler.disable()
        pstats.Stats(profiler).sort_stats("tottime").print_stats(12)
    coverage_after = env.current_coverage()
    return {
        "batch": batch,
        "particles": env.batch.num_particles,
        "wall_s_per_fling": round(wall, 3),
        "wall_s_per_garment": round(wall / batch, 4),
        "simulated_s": round(env.sim.time - sim_start, 3),
        "wall_per_simulated_s": round(wall / max(env.sim.time - sim_start, 1e-9), 3),
        # a physics sanity check beside the speed: the fling must raise coverage on every device
        "coverage_before": round(float(coverage_before.mean()), 3),
        "coverage_after": round(float(coverage_after.mean()), 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--batch", type=int, nargs="+", default=[1, 8])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-graph", action="store_true", help="step without CUDA graphs")
    parser.add_argument("--profile", action="store_true", help="print where the host spends the timed fling")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "sim_speed.jsonl"),
                        help="JSON lines file the rows are appended to ('' writes none)")
    parser.add_argument("--cloth", nargs="*", default=[], metavar="FIELD=VALUE", help="ClothConfig overrides")
    args = parser.parse_args()

    import warp as wp

    from fcbv.sim import primitives as prim
    from fcbv.sim.env import GarmentEnv, SimConfig
    from provenance import provenance, record, warp_machine

    wp.config.quiet = True
    config = SimConfig()
    config.cloth.use_cuda_graph = not args.no_graph
    overrides = {}
    for item in args.cloth:
        field, value = item.split("=", 1)
        overrides[field] = type(getattr(config.cloth, field))(value)
        setattr(config.cloth, field, overrides[field])
    device = wp.get_device(args.device)
    machine = warp_machine(device)
    for batch in args.batch:
        env = GarmentEnv(config, device=args.device)
        row = {"device": args.device, "machine": machine, **provenance(), "warp": wp.__version__,
               "cuda_graph": bool(device.is_cuda and not args.no_graph), **overrides}
        row.update(time_fling(env, prim, batch, args.seed, args.profile))
        record([row], args.out)


if __name__ == "__main__":
    main()
