"""FCBV-Net training speed at paper scale: optimizer steps per second through Lightning.

    python benchmarks/train_speed.py --accelerator gpu            # N = 10,000, batch 8, D = 512
    python benchmarks/train_speed.py --accelerator gpu --sampling-plans
    python benchmarks/train_speed.py --accelerator cpu --points 2048 --steps 5
    python benchmarks/train_speed.py --accelerator cpu --ckpt checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt --points 1024 --sampling-plans

A randomly initialised F_feat (frozen, paper-scale network) and the paper-scale FCBV-Net train on
synthetic transitions shaped like GarmentDataModule's (points on a 0.5 m patch, their camera
pixels, 192x192 reward-scaled targets), so the timing covers the whole step: the frozen F_feat
forward, the value decoder, all four loss terms, backward and Adam. ``--ckpt`` trains a saved
FCBV-Net instead (e.g. the shipped CPU-scale one, with its own F_feat). With
``--sampling-plans`` the loader's workers draw every item's farthest-point samples, as
GarmentDataModule does with ``transitions.sampling_plans`` (the model's
``sampling_plan().item``, :mod:`fcbv.models.plans`), so the step does no FPS; without it the
model samples in the step. The first ``--warmup`` steps are not timed. Prints one JSON line with
the machine, the commit, the settings, steps/s and the projected time of the paper's 100
epochs of 1,040 training samples (80 % of 1,300).
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from provenance import provenance, record


class SyntheticTransitions(torch.utils.data.Dataset):
    """``count`` synthetic items of ``points`` points; with a ``plan``
    (:class:`fcbv.models.plans.SamplingPlan`) each also carries its samples."""

    def __init__(self, count: int, points: int, size: int = 192, plan=None) -> None:
        self.count, self.points, self.size, self.plan = count, points, size, plan

    def __len__(self) -> int:
        return self.count

    def __getitem__(self, i: int) -> dict:
        from fcbv.data.datamodule import HEADS, gaussian_heatmap

        rng = np.random.default_rng(i)
        xyz = np.column_stack([rng.uniform(-0.25, 0.25, (self.points, 2)), rng.uniform(0, 0.05, self.points)]).astype(np.float32)
        pixels = np.column_stack([self.size / 2 + 100 * xyz[:, 0], self.size / 2 - 100 * xyz[:, 1]]).astype(np.float32)
        primitive = int(rng.integers(3))
        heads = {0: [0], 1: [3], 2: [1, 2]}[primitive]
        heatmaps = np.zeros((len(HEADS), self.size, self.size), np.float32)
        valid = np.zeros(len(HEADS), bool)
        for k in heads:
            heatmaps[k] = 0.6 * gaussian_heatmap([pixels[3], pixels[40]], self.size, 4.0)
            valid[k] = True
        item = {
            "points": torch.from_numpy(xyz), "colors": torch.from_numpy(rng.random((self.points, 3), dtype=np.float32)),
            "pixels": torch.from_numpy(pixels), "primitive": torch.tensor(primitive), "p1": torch.from_numpy(pixels[3]),
            "p2": torch.from_numpy(pixels[40]), "reward": torch.tensor(0.6), "annotated": torch.tensor(bool(i % 2)),
            "heatmaps": torch.from_numpy(heatmaps), "heatmap_valid": torch.from_numpy(valid),
        }
        if self.plan is not None:
            item.update(self.plan.item(item))
        return item


def step_timer():
    """A Lightning callback recording the wall time at the end of every training batch (after
    the GPU has finished it)."""
    import lightning as L

    class StepTimer(L.Callback):
        def __init__(self) -> None:
            self.times: list[float] = []

        def on_train_batch_end(self, trainer, *rest) -> None:
            if torch.cuda.is_available() and trainer.strategy.root_device.type == "cuda":
                torch.cuda.synchronize()
            self.times.append(time.perf_counter())

    return StepTimer()


def machine(accelerator: str) -> str:
    """The card, or the CPU with its cores and torch threads."""
    if accelerator == "gpu":
        return torch.cuda.get_device_name(0)
    return f"{platform.machine()} CPU, {os.cpu_count()} cores, {torch.get_num_threads()} torch threads"


def model_for(ckpt: str | None, tmp: Path):
    """The paper-scale FCBV-Net with a random frozen F_feat (D = 512), or the one in ``ckpt``."""
    from fcbv.models.features import FeatureExtractor, export_features
    from fcbv.models.fcbv_net import FCBVNet

    if ckpt is not None:
        return FCBVNet.load_checkpoint(ckpt)
    return FCBVNet(str(export_features(FeatureExtractor(), tmp / "f_feat.pt")))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--accelerator", default="gpu")
    parser.add_argument("--points", type=int, default=10_000)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--steps", type=int, default=30, help="timed steps")
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--precision", default="32-true")
    parser.add_argument("--workers", type=int, default=4, help="DataLoader workers")
    parser.add_argument("--sampling-plans", action="store_true",
                        help="the workers draw every item's FPS samples (GarmentDataModule's transitions.sampling_plans)")
    parser.add_argument("--ckpt", help="train this FCBV-Net checkpoint instead of the paper-scale networks (random init)")
    parser.add_argument("--out", help="also append the JSON line to this file")
    args = parser.parse_args()
    if args.warmup < 1:
        parser.error("--warmup must be >= 1 (the first step's end starts the clock)")

    import lightning as L

    with tempfile.TemporaryDirectory() as tmp:
        model = model_for(args.ckpt, Path(tmp))
        total = args.warmup + args.steps
        plan = model.sampling_plan() if args.sampling_plans else None
        items = SyntheticTransitions(total * args.batch, args.points, plan=plan)
        data = torch.utils.data.DataLoader(items, batch_size=args.batch, num_workers=args.workers)
        timer = step_timer()
        trainer = L.Trainer(accelerator=args.accelerator, devices=1, max_steps=total, logger=False, enable_checkpointing=False,
                            enable_progress_bar=False, enable_model_summary=False, callbacks=[timer], precision=args.precision)
        trainer.fit(model, data)
    timed = np.diff(timer.times[args.warmup - 1 :])
    steps_per_s = 1.0 / float(np.mean(timed))
    epoch_steps = int(np.ceil(1040 / args.batch))
    device = torch.cuda.get_device_name(0) if args.accelerator == "gpu" else "cpu"
    row = {
        "device": device, "machine": machine(args.accelerator), **provenance(),
        "model": Path(args.ckpt).name if args.ckpt else "paper scale (random init)", "points": args.points,
        "batch": args.batch, "precision": args.precision, "workers": args.workers, "sampling_plans": args.sampling_plans,
        "steps": args.steps, "warmup": args.warmup,
        "steps_per_s": round(steps_per_s, 3), "samples_per_s": round(steps_per_s * args.batch, 2),
        "projected_100_epochs_min": round(100 * epoch_steps / steps_per_s / 60.0, 1),
        "trainable_params": sum(p.numel() for p in model.parameters() if p.requires_grad),
    }
    record([row], args.out)  # one JSON line per run, appended


if __name__ == "__main__":
    main()
