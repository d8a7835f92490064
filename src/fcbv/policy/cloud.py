"""Reading a user's point cloud for ``fcbv infer``: ``.ply``/``.obj`` (trimesh) or ``.npz``
(arrays ``points`` and optionally ``colors``), validated, resampled to the graphs' N."""

from __future__ import annotations

import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from fcbv.policy.select import resample_points

#: Fewer points than this cannot describe a garment for the network.
MIN_POINTS = 64


class CloudError(ValueError):
    """A point-cloud file that cannot be used, named with what is wrong."""


def load_cloud(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """``points (N, 3)`` float32 and ``colors (N, 3)`` in [0, 1] (or ``None``)."""
    path = Path(path)
    if not path.is_file():
        raise CloudError(f"{path}: no such file")
    colors = None
    if path.suffix == ".npz":
        with np.load(path) as data:
            if "points" not in data:
                raise CloudError(f"{path}: an .npz cloud needs an array 'points' (N, 3); it has {sorted(data.files)}")
            points = np.asarray(data["points"])
            colors = np.asarray(data["colors"]) if "colors" in data else None
    elif path.suffix in (".ply", ".obj", ".off", ".stl", ".glb"):
        import trimesh

        try:
            geometry = trimesh.load(path, process=False)
        except Exception as error:
            raise CloudError(f"{path}: trimesh cannot read it ({error})") from None
        points = np.asarray(getattr(geometry, "vertices", np.zeros((0, 3))))
        vc = getattr(getattr(geometry, "visual", None), "vertex_colors", None)
        if vc is not None and len(vc) == len(points):
            colors = np.asarray(vc)[:, :3] / 255.0
    else:
        raise CloudError(f"{path}: unknown cloud format {path.suffix!r}; use .ply, .obj or .npz")
    if points.ndim != 2 or points.shape[1] != 3:
        raise CloudError(f"{path}: points must be (N, 3), got shape {points.shape}")
    if len(points) < MIN_POINTS:
        raise CloudError(f"{path}: {len(points)} points; at least {MIN_POINTS} are needed")
    if not np.isfinite(points).all():
        raise CloudError(f"{path}: {int((~np.isfinite(points)).any(axis=1).sum())} points have NaN or infinite coordinates")
    if colors is not None:
        colors = np.asarray(colors, dtype=np.float64)
        if colors.shape != points.shape or not np.isfinite(colors).all():
            raise CloudError(f"{path}: colors must be finite (N, 3) like the points, got {colors.shape}")
        colors = colors / 255.0 if colors.max() > 1.0 else colors
    return points.astype(np.float32), None if colors is None else colors.astype(np.float32)


def cloud_observation(points: np.ndarray, colors: np.ndarray | None, num_points: int, camera, seed: int = 0, name: str = "cloud"):
    """An observation-like object (points, colors, pixels) with exactly ``num_points`` points;
    pixels are the camera's projection of the points."""
    rng = np.random.default_rng(seed)
    if len(points) != num_points:
        warnings.warn(f"{name}: resampled from {len(points)} to {num_points} points (the model's N)", stacklevel=2)
        points, colors = resample_points(num_points, rng, points, colors)
    if colors is None:
        colors = np.full_like(points, 0.5)
    return SimpleNamespace(points=points, colors=colors, pixels=camera.project(points).astype(np.float32))
