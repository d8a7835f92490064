"""Per-kernel GPU/CPU time of one substep for B garments, to see where a frame goes.

    python benchmarks/sim_kernels.py --device cuda:0 --batch 64 [--grid-dim 32 128]

Garments lie flat (or, with ``--crumpled``, are crumpled as an episode's reset does) and are
lifted by their shoulders first, so contacts and tethers are live. Prints microseconds per
launch of every kernel and per frame (graph replay where CUDA), one JSON line per grid size,
and appends them to ``--out`` (default ``benchmarks/results/sim_kernels.jsonl``) with the
machine, the code measured and Warp's version.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np


def timed(fn, repeats: int) -> float:
    import warp as wp

    fn()
    wp.synchronize()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    wp.synchronize()
    return (time.perf_counter() - start) / repeats * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--grid-dim", type=int, nargs="+", default=[32])
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--crumpled", action="store_true", help="profile crumpled garments (dense contacts) instead of lifted flat ones")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "sim_kernels.jsonl"),
                        help="JSON lines file the rows are appended to ('' writes none)")
    args = parser.parse_args()

    import warp as wp

    from fcbv.sim import kernels
    from fcbv.sim.batch import GarmentBatch
    from fcbv.sim.cloth import ClothConfig, ClothSim
    from fcbv.sim.garments import GarmentRegistry
    from provenance import provenance, record, warp_machine

    wp.config.quiet = True
    device = wp.get_device(args.device)
    machine = warp_machine(device)

    registry = GarmentRegistry()
    batch = GarmentBatch.from_garments([registry[i] for i in range(args.batch)])
    for dim in args.grid_dim:
        sim = ClothSim(batch, ClothConfig(hash_grid_dim=dim), device=args.device)
        if args.crumpled:
            from fcbv.sim.crumple import CrumpleConfig, crumple
            from fcbv.sim.primitives import PrimitiveConfig

            crumple(sim, [np.random.default_rng([b, 0]) for b in range(args.batch)], CrumpleConfig(), PrimitiveConfig())
        q = sim.positions()
        points = np.stack(
            [
                [q[batch.env_slice(b)][g.labels[n]].mean(axis=0) for n in ("left_shoulder", "right_shoulder")]
                for b, g in enumerate(batch.garments)
            ]
        )
        sim.grasp(points, np.ones((args.batch, 2), bool), 0.025, 2.0)
        for _ in range(30):
            target = sim.gripper_positions
            target[:, :, 2] = np.minimum(target[:, :, 2] + 0.02, 0.6)
            sim.step(target)
        cfg, dev, P, dt = sim.config, sim.device, batch.num_particles, sim.config.substep_dt
        launches = {
            "apply_air_drag": lambda: wp.launch(kernels.apply_air_drag, dim=len(batch.faces), inputs=[sim.particle_q, sim._inv_mass, sim._grasp_gripper, sim._faces, cfg.air_drag, dt], outputs=[sim.particle_v], device=dev),
            "hash_grid_build": lambda: sim._grid.build(sim.particle_q, sim._grid_cell, groups=sim._particle_env),
            "build_contact_lists": lambda: wp.launch(kernels.build_contact_lists, dim=P, inputs=[sim._grid.id, sim.particle_q, sim._particle_env, sim._search_radius, sim._ring_start, sim._ring_neighbors], outputs=[sim._contact_list, sim._contact_count], device=dev),
            "solve_distance_constraints": lambda: wp.launch(kernels.solve_distance_constraints, dim=len(sim.topology.pairs), inputs=[sim.particle_q, sim._inv_mass, sim._grasp_gripper, sim._pairs, sim._rest_length, sim._compliance, dt], outputs=[sim._delta, sim._delta_count], device=dev),
            "solve_self_collisions": lambda: wp.launch(kernels.solve_self_collisions, dim=P, inputs=[sim.particle_q, sim.particle_q_prev, sim._inv_mass, sim._grasp_gripper, sim._particle_env, sim._contact_distance, sim._contact_list, sim._contact_count, cfg.self_friction], outputs=[sim._delta, sim._delta_count], device=dev),
            "project_particles": lambda: wp.launch(kernels.project_particles, dim=P, inputs=[sim._delta, sim._delta_count, 0.0, sim.particle_q_prev, sim._inv_mass, sim._grasp_gripper, cfg.table_thickness, cfg.table_static_friction, cfg.table_kinetic_friction, sim._tether_anchor, sim._tether_length], outputs=[sim.particle_q], device=dev),
            "frame": lambda: sim.step(sim.gripper_positions),
        }
        row = {"device": args.device, "machine": machine, **provenance(), "warp": wp.__version__,
               "batch": args.batch, "particles": P, "grid_dim": dim, "crumpled": args.crumpled}
        for name, fn in launches.items():
            row[name + "_us"] = round(timed(fn, args.repeats if name != "frame" else max(5, args.repeats // 5)), 1)
        row["mean_contacts"] = round(float(sim._contact_count.numpy().mean()), 2)
        record([row], args.out)


if __name__ == "__main__":
    main()
