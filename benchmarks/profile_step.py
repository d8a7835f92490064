"""Where a training step and a policy decision spend their time (torch.profiler).

    python benchmarks/profile_step.py                          # the shipped CPU-scale model, on the CPU
    python benchmarks/profile_step.py --paper --points 10000   # paper-scale networks (random init)
    python benchmarks/profile_step.py --device cuda            # on a GPU
    python benchmarks/profile_step.py --sampling-plans         # the batch carries its FPS samples

The training step is FCBV-Net's own ``losses`` on a batch shaped like the DataModule's
(``train_speed.SyntheticTransitions``), then backward and Adam; the decision is
``SelectingPolicy.act`` on one simulated observation. Each phase is a ``record_function`` range:
F_feat and the value decoder as wholes, and inside them farthest-point sampling, ball query and
k-NN interpolation (the PointNet++ steps that are loops of small kernels); the rest of a phase
is its MLPs, heads and losses. On a GPU every range ends in ``torch.cuda.synchronize()``, so a
range's time is the GPU work inside it (the syncs cost a little on their own). Prints, and with ``--out`` appends, one JSON line per phase:
milliseconds per step (inclusive: a range counts what runs inside it) and its share of the
step's wall time. With ``--sampling-plans`` the batch carries the FPS samples of every level, as
GarmentDataModule's loaders give them (``transitions.sampling_plans``), drawn before the
profile: the step's own cost without farthest-point sampling.
"""

from __future__ import annotations

import argparse
import platform
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import torch
from torch.profiler import ProfilerActivity, profile, record_function

from provenance import provenance, record
from train_speed import SyntheticTransitions

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "checkpoints" / "fcbv-cpu" / "5" / "fcbv-cpu.ckpt"
SAMPLING = ("farthest_point_sample", "ball_query", "knn_interpolate")


#: Synchronise the GPU at the end of every range, so that a range's wall time is the GPU work it
#: launched rather than the time to queue it (set by ``--device cuda``).
SYNC_RANGES = False


def labelled(fn, label: str):
    """``fn`` inside a profiler range named ``label`` (ending in a GPU sync if ``SYNC_RANGES``)."""
    def wrapped(*args, **kwargs):
        with record_function(label):
            out = fn(*args, **kwargs)
            if SYNC_RANGES:
                torch.cuda.synchronize()
            return out

    return wrapped


@contextmanager
def sampling_ranges():
    """Each PointNet++ sampling function, where the networks call it, inside its own range."""
    import fcbv.models.pointnet2 as pointnet2

    saved = {name: getattr(pointnet2, name) for name in SAMPLING}
    try:
        for name, fn in saved.items():
            setattr(pointnet2, name, labelled(fn, name))
        yield
    finally:
        for name, fn in saved.items():
            setattr(pointnet2, name, fn)


def model_for(args):
    from fcbv.models.fcbv_net import FCBVNet

    if not args.paper:
        return FCBVNet.load_checkpoint(args.ckpt)
    import tempfile

    from fcbv.models.features import FeatureExtractor, export_features

    folder = Path(tempfile.mkdtemp())
    return FCBVNet(str(export_features(FeatureExtractor(), folder / "f_feat.pt")))


def phase_times(prof, labels: list[str], steps: int) -> dict[str, float]:
    """Milliseconds per step inside each range (its CPU-side wall time, inclusive)."""
    # with CUDA activity a range is listed twice (its CPU side and its GPU annotation): keep the CPU side
    totals: dict[str, float] = {}
    for e in prof.key_averages():
        totals[e.key] = max(totals.get(e.key, 0.0), e.cpu_time_total)
    out = {}
    for label in labels:
        if label in totals:
            out[label] = totals[label] / 1000.0 / steps
    return out


def training_step_profile(model, batch, steps: int, warmup: int, device: str) -> tuple[dict, float]:
    model.to(device).train()
    optimizer = model.configure_optimizers()["optimizer"]
    model.features.forward = labelled(model.features.forward, "F_feat forward")
    model.decoder.forward = labelled(model.decoder.forward, "decoder forward")
    batch = {k: [t.to(device) for t in v] if isinstance(v, list) else v.to(device) for k, v in batch.items()}

    def step() -> None:
        losses, _ = labelled(model.losses, "losses (forward)")(batch)
        optimizer.zero_grad(set_to_none=True)
        labelled(losses["loss"].backward, "backward")()
        labelled(optimizer.step, "optimizer")()
        if device.startswith("cuda"):
            torch.cuda.synchronize()

    with sampling_ranges():
        for _ in range(warmup):
            step()
        activities = [ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if device.startswith("cuda") else [])
        with profile(activities=activities) as prof:
            start = time.perf_counter()
            for _ in range(steps):
                step()
            wall = (time.perf_counter() - start) * 1000.0 / steps
    labels = ["losses (forward)", "F_feat forward", "decoder forward", *SAMPLING, "backward", "optimizer"]
    return phase_times(prof, labels, steps), wall


def decision_profile(ckpt: str, points: int, steps: int, warmup: int, device: str) -> tuple[dict, float]:
    from fcbv.policy.select import PolicyConfig
    from fcbv.policy.torch_backend import torch_policy
    from fcbv.sim.env import GarmentEnv, SimConfig
    from fcbv.sim.garments import GarmentConfig
    from fcbv.sim.camera import CameraConfig

    env = GarmentEnv(SimConfig(garments=GarmentConfig(edge_length=0.025), camera=CameraConfig(num_points=2 * points)))
    observation = env.reset(460, seed=0)
    policy = torch_policy(ckpt, PolicyConfig(num_points=points), device)
    backend = policy.backend
    backend.scores = labelled(backend.scores, "scores (network)")
    backend.pair_values = labelled(backend.pair_values, "pair values (NN_Q)")
    with sampling_ranges():
        for _ in range(warmup):
            policy.act(observation)
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            start = time.perf_counter()
            for _ in range(steps):
                with record_function("decision"):
                    policy.act(observation)
            wall = (time.perf_counter() - start) * 1000.0 / steps
    labels = ["decision", "scores (network)", *SAMPLING, "pair values (NN_Q)"]
    return phase_times(prof, labels, steps), wall


def machine(device: str) -> str:
    if device.startswith("cuda"):
        return torch.cuda.get_device_name(0)
    import os

    return f"{platform.machine()} CPU, {os.cpu_count()} cores, {torch.get_num_threads()} torch threads"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", default=str(SHIPPED), help="FCBV-Net checkpoint (default: the shipped fcbv-cpu)")
    parser.add_argument("--paper", action="store_true", help="paper-scale networks, random init, instead of --ckpt")
    parser.add_argument("--points", type=int, default=1024)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--sampling-plans", action="store_true", help="the batch carries its FPS samples (drawn before the profile)")
    parser.add_argument("--out", help="append the JSON lines to this file")
    args = parser.parse_args()
    torch.manual_seed(0)
    global SYNC_RANGES
    SYNC_RANGES = args.device.startswith("cuda")

    model = model_for(args)
    items = SyntheticTransitions(args.batch, args.points, plan=model.sampling_plan() if args.sampling_plans else None)
    batch = torch.utils.data.default_collate([items[i] for i in range(args.batch)])
    rows = []
    train, train_wall = training_step_profile(model, batch, args.steps, args.warmup, args.device)
    rows += [{"profile": "training step", "phase": k, "ms": round(v, 1), "share": round(v / train_wall, 3)} for k, v in train.items()]
    rows.append({"profile": "training step", "phase": "wall", "ms": round(train_wall, 1), "share": 1.0})
    for row in rows:
        row["sampling_plans"] = args.sampling_plans  # the decision always samples itself
    if not args.paper:
        decide, decide_wall = decision_profile(args.ckpt, args.points, args.steps, args.warmup, args.device)
        rows += [{"profile": "decision", "phase": k, "ms": round(v, 1), "share": round(v / decide_wall, 3)} for k, v in decide.items()]
        rows.append({"profile": "decision", "phase": "wall", "ms": round(decide_wall, 1), "share": 1.0})
    common = {"machine": machine(args.device), "points": args.points, "batch": args.batch, "steps": args.steps,
              "model": "paper scale (random init)" if args.paper else Path(args.ckpt).name, **provenance()}
    record([{**row, **common} for row in rows], args.out)


if __name__ == "__main__":
    main()
