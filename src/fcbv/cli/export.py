"""``fcbv export``: the ONNX graphs of an FCBV-Net checkpoint, for torch-free inference."""

from __future__ import annotations

from jsonargparse import ArgumentParser, Namespace

from fcbv.cli.common import usage_errors


def export_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("--ckpt", type=str, required=True, help="An FCBV-Net checkpoint (.ckpt) written by fcbv fit")
    parser.add_argument("--out", type=str, required=True, help="Folder for scores.onnx, pair_value.onnx and policy.json")
    parser.add_argument("--num_points", type=int, default=10_000, help="N the graphs take (paper: 10,000)")


def run_export(cfg: Namespace) -> int:
    """Export, then log the folder to W&B as a model artifact (offline unless ``WANDB_MODE`` says
    otherwise)."""
    from dataclasses import asdict

    from fcbv.policy.export import export_onnx, log_export
    from fcbv.sim.camera import CameraConfig

    with usage_errors(FileNotFoundError, ValueError):
        out = export_onnx(cfg.ckpt, cfg.out, cfg.num_points, camera=asdict(CameraConfig()))
    print(f"{out}: scores.onnx, pair_value.onnx, policy.json (N = {cfg.num_points}, checked with onnx.checker)")
    log_export(out, cfg.ckpt)
    return 0
