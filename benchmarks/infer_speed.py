"""Decision latency of the FCBV-Net policy: torch eager against ONNX Runtime.

    python benchmarks/infer_speed.py                       # paper scale, N = 10,000, this CPU
    python benchmarks/infer_speed.py --device cuda:0       # torch on the GPU beside ORT (CUDA EP if present)

A paper-scale FCBV-Net (random weights: speed does not depend on them) is saved, exported with
``fcbv.policy.export``, and both policies decide on the same observation (one cloud): sampling,
F_feat, value decoder, primitive head, candidates and NN_Q over all candidate pairs. ``--repeat``
decisions after ``--warmup`` are timed, the back ends taking turns decision by decision, so a
load that comes and goes on a shared machine weighs on both alike; prints one JSON line per back
end (mean and median) and the speed-up of the medians, and appends the lines to ``--out``
(default ``benchmarks/results/infer_speed.jsonl``) with the machine, the code measured and the
settings.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=10_000)
    parser.add_argument("--device", default="cpu", help="torch device of the eager back end")
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--threads", type=int, default=0, help="torch and ORT intra-op threads (0: library default)")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "infer_speed.jsonl"),
                        help="JSON lines file the rows are appended to ('' writes none)")
    args = parser.parse_args()

    import os
    import platform

    import lightning as L
    import torch
    from provenance import provenance, record

    from fcbv.models.features import FeatureExtractor, export_features
    from fcbv.models.fcbv_net import FCBVNet
    from fcbv.policy.export import example_inputs, export_onnx
    from fcbv.policy.onnx import OnnxBackend
    from fcbv.policy.select import PolicyConfig, SelectingPolicy
    from fcbv.policy.torch_backend import TorchBackend

    if args.threads:
        torch.set_num_threads(args.threads)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        torch.manual_seed(0)
        model = FCBVNet(str(export_features(FeatureExtractor(), tmp / "f.pt")))
        trainer = L.Trainer(max_steps=0, logger=False, enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False)
        trainer.strategy.connect(model)
        trainer.save_checkpoint(tmp / "m.ckpt")
        start = time.perf_counter()
        export_onnx(tmp / "m.ckpt", tmp / "onnx", args.points)
        export_s = time.perf_counter() - start
        points, colors, pixels = example_inputs(args.points, 192, batch=1, seed=1)
        obs = SimpleNamespace(points=points[0], colors=colors[0], pixels=pixels[0])
        config = PolicyConfig()
        backends = {"torch eager": TorchBackend(FCBVNet.load_checkpoint(tmp / "m.ckpt"), args.device)}
        providers = ["CUDAExecutionProvider", "CPUExecutionProvider"] if args.device.startswith("cuda") else None
        threads = {"threads": args.threads} if args.threads else {}  # (trees before the option had none)
        backends["onnxruntime"] = OnnxBackend(tmp / "onnx", providers, **threads)
        policies = {name: SelectingPolicy(backend, config) for name, backend in backends.items()}
        for _ in range(args.warmup):
            for policy in policies.values():
                policy.decide([obs])
        times = {name: [] for name in policies}
        for _ in range(args.repeat):
            for name, policy in policies.items():  # turns: one decision each
                t = time.perf_counter()
                policy.decide([obs])
                if args.device.startswith("cuda"):
                    torch.cuda.synchronize()
                times[name].append(time.perf_counter() - t)
        device = torch.cuda.get_device_name(0) if args.device.startswith("cuda") else "cpu"
        cpu = f"{platform.machine()} CPU, {os.cpu_count()} cores, {torch.get_num_threads()} torch threads"
        for name, backend in backends.items():
            extra = {"providers": backend.sessions["scores"].get_providers()} if name == "onnxruntime" else {}
            row = {"backend": name, "device": device, "machine": device if device != "cpu" else cpu, **provenance(),
                   "points": args.points, "repeat": args.repeat, "warmup": args.warmup, "threads": args.threads,
                   "ms_mean": round(1000 * float(np.mean(times[name])), 1),
                   "ms_median": round(1000 * float(np.median(times[name])), 1), "export_s": round(export_s, 1), **extra}
            rows.append(row)
    record(rows, args.out)  # one JSON line per back end and run, appended
    if len(rows) == 2:
        print(json.dumps({"speedup_onnx_over_torch": round(rows[0]["ms_median"] / rows[1]["ms_median"], 2)}))


if __name__ == "__main__":
    main()
