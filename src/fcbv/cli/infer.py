"""``fcbv infer``: the action for a point cloud or a depth camera's image from an ONNX export or
zoo model, as JSON on stdout (and, with ``--plot``, a figure of the decision). Nothing here
imports torch."""

from __future__ import annotations

import json
from pathlib import Path

from jsonargparse import ArgumentParser, Namespace

from fcbv.cli.common import usage_errors
from fcbv.cli.onnx_model import onnx_model

#: The version of ``fcbv infer``'s JSON: a key's meaning never changes within one version.
INFER_SCHEMA = 1


def infer_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("cloud", type=str, help="A point cloud in the table frame (.ply, .obj, or .npz with points and optional "
                        "colors), or a depth view (.npz with depth, K, table_from_camera and optional rgb, mask, depth_scale)")
    parser.add_argument("--model", type=str, required=True, help="An export folder (fcbv export) or a zoo model name")
    parser.add_argument("--model_version", type=str | None, default=None, help="A zoo model's version (default: its newest)")
    parser.add_argument("--seed", type=int, default=0, help="Seeds the points drawn from a depth view (as the policy's camera draws "
                        "them) or a cloud's resampling to the model's N")
    parser.add_argument("--plot", type=str | None, default=None,
                        help="Also write a PNG of the decision: the cloud as the policy's camera sees it with the chosen "
                             "points, beside the chosen primitive's Q map")


def run_infer(cfg: Namespace) -> int:
    """Observe the cloud or depth view as the policy's overhead camera would, decide, and print
    the decision (points in the table frame; a depth view's also in its camera's frame)."""
    import numpy as np

    from fcbv.policy.cloud import CloudError, check_cloud_in_view, cloud_observation, load_cloud
    from fcbv.policy.depth import DepthViewError, garment_cloud, in_camera_frame, is_depth_view, load_depth_view, view_observation
    from fcbv.policy.onnx import onnx_policy
    from fcbv.sim.camera import Camera, CameraConfig

    folder, _ = onnx_model(cfg.model, cfg.model_version)
    frame = None  # the caller's camera: (table_from_camera, K or None)
    with usage_errors(CloudError, DepthViewError, FileNotFoundError, ValueError):
        policy = onnx_policy(folder)
        camera = Camera(CameraConfig(**policy.backend.spec.get("camera", {})))
        if is_depth_view(cfg.cloud):
            view = load_depth_view(cfg.cloud)
            check_cloud_in_view(garment_cloud(view)[0], camera, Path(cfg.cloud).name)
            obs = view_observation(view, camera, np.random.default_rng(cfg.seed))  # as the policy's camera would see it
            frame = (view.table_from_camera, view.K)
        else:
            points, colors = load_cloud(cfg.cloud)
            obs = cloud_observation(points, colors, policy.backend.num_points, camera, cfg.seed, Path(cfg.cloud).name)
        decision = policy.decide([obs], maps=cfg.plot is not None)[0]
    if cfg.plot is not None:
        plot_decision(decision, obs, camera.config.image_size, cfg.plot)
    out = {"schema": INFER_SCHEMA, **{k: decision[k] for k in ("primitive", "p1", "p2", "p1_xyz", "p2_xyz", "value", "probabilities")}}
    if frame is not None:
        out["camera"] = in_camera_frame(decision, *frame)
    print(json.dumps(out, indent=1))
    return 0


def plot_decision(decision: dict, obs, size: int, path: str) -> Path:
    """``fcbv infer --plot``: the cloud splatted on the policy camera's image with the chosen
    points, beside the chosen primitive's Q map (Done: the cloud alone)."""
    from fcbv.io import check_writable
    from fcbv.sim import show
    from fcbv.vocabulary import Action

    check_writable(Path(path).parent if Path(path).parent != Path("") else Path("."))
    action = Action(decision["primitive"], decision["p1"], decision["p2"])
    cloud = show.splat(obs.pixels, obs.colors, size)
    panels = [show.caption(cloud, f"{action.primitive.value}, p {max(decision['probabilities']):.2f}", action)]
    if action.primitive.value != "done":
        panels.append(show.decision_map(cloud, decision, action))
    return show.save_image(show.strip(panels), path)
