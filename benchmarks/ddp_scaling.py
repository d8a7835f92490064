"""FCBV-Net data-parallel scaling through Lightning's DDP: samples per second on 1, 2, 4 devices.

    python benchmarks/ddp_scaling.py --accelerator gpu --devices 1 2 4      # one host, paper scale
    python benchmarks/ddp_scaling.py --accelerator cpu --devices 1 2 --small --points 1024 --steps 6

Each device count runs in its own ``torch.distributed`` launch (Lightning's ``ddp`` strategy; on
CPU the gloo backend) for ``--warmup + --steps`` optimizer steps of batch 8 per device on synthetic
transitions (see ``train_speed.py``), then validates once. Rank 0 reports samples/s over the timed
steps (all devices), the scaling efficiency against one device, and the validation loss (the same
seed and data, so curves should agree within noise). ``--small`` uses configs/fcbv-cpu.yaml's
network instead of the paper's. Prints one JSON line per device count (with the settings and the
code measured) and appends them to ``--out`` (default ``benchmarks/results/ddp_scaling.jsonl``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from provenance import provenance, record

ROOT = Path(__file__).resolve().parents[1]


def run_one(args) -> None:
    """One DDP training run (Lightning re-executes this script in every process)."""
    import lightning as L
    import numpy as np
    import torch
    import yaml

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from train_speed import SyntheticTransitions, step_timer

    from fcbv.models.features import FeatureExtractor, export_features
    from fcbv.models.fcbv_net import FCBVConfig, FCBVNet
    from fcbv.models.pointnet2 import PointNet2Config

    L.seed_everything(0)
    tmp = Path(args.workdir)
    if args.small:
        cpu = yaml.safe_load((ROOT / "configs/pretrain-cpu.yaml").read_text())["model"]["init_args"]["network"]
        features, net = FeatureExtractor(PointNet2Config(**cpu)), FCBVConfig(**yaml.safe_load((ROOT / "configs/fcbv-cpu.yaml").read_text())["model"]["init_args"]["net"])
    else:
        features, net = FeatureExtractor(), FCBVConfig()
    path = tmp / "f_feat.pt"
    if not path.exists():
        export_features(features, path)
    model = FCBVNet(str(path), net=net)
    steps = args.warmup + args.steps
    train = torch.utils.data.DataLoader(SyntheticTransitions(steps * 8 * args.n, args.points), batch_size=8, num_workers=2)
    val = torch.utils.data.DataLoader(SyntheticTransitions(16 * args.n, args.points), batch_size=8)
    timer = step_timer()
    trainer = L.Trainer(accelerator=args.accelerator, devices=args.n, strategy="ddp" if args.n > 1 else "auto", max_steps=steps,
                        logger=False, enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False,
                        callbacks=[timer], num_sanity_val_steps=0, limit_val_batches=2, val_check_interval=steps)
    trainer.fit(model, train, val)
    if trainer.global_rank == 0:
        timed = np.diff(timer.times[args.warmup - 1 :])
        device = torch.cuda.get_device_name(0) if args.accelerator == "gpu" else "cpu"
        row = {"device": device, "devices": args.n, "points": args.points, "samples_per_s": round(8 * args.n / float(np.mean(timed)), 3),
               "val_loss": round(float(trainer.callback_metrics.get("val/loss", float("nan"))), 4)}
        (tmp / f"row-{args.n}.json").write_text(json.dumps(row))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--accelerator", default="gpu")
    parser.add_argument("--devices", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--points", type=int, default=10_000)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--small", action="store_true")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "ddp_scaling.jsonl"),
                        help="JSON lines file the rows are appended to ('' writes none)")
    parser.add_argument("--n", type=int, help=argparse.SUPPRESS)  # internal: one run
    parser.add_argument("--workdir", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.n is not None:
        run_one(args)
        return
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.devices:
            command = [sys.executable, __file__, "--n", str(n), "--workdir", tmp, "--accelerator", args.accelerator,
                       "--points", str(args.points), "--steps", str(args.steps), "--warmup", str(args.warmup)] + (["--small"] if args.small else [])
            subprocess.run(command, check=True)
            row = json.loads((Path(tmp) / f"row-{n}.json").read_text())
            row["efficiency"] = round(row["samples_per_s"] / (n * rows[0]["samples_per_s"]), 3) if rows else 1.0
            rows.append(row)
    settings = {"accelerator": args.accelerator, "steps": args.steps, "warmup": args.warmup, "small": args.small}
    record([{**row, **settings, **provenance()} for row in rows], args.out)


if __name__ == "__main__":
    main()
