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
#: Metres, our choice: how wide (the larger side of its footprint on the table) a garment's cloud
#: may be; outside this it is in other units or not a garment.
GARMENT_SPAN = (0.1, 3.0)
#: Our choice: the share of a cloud's points that must project inside the camera's image (a
#: garment the camera sees; a cloud in another frame projects elsewhere).
MIN_IN_IMAGE = 0.95
#: The colour of the points of a cloud without colours: grey, the middle of the networks' range.
NO_COLOR = 0.5


class CloudError(ValueError):
    """A point-cloud file that cannot be used, named with what is wrong."""


def load_cloud(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """``points (N, 3)`` float32 and ``colors (N, 3)`` in [0, 1] (or ``None``)."""
    path = Path(path)
    if not path.is_file():
        raise CloudError(f"{path}: no such file")
    colors = None
    suffix = path.suffix.lower()
    if suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as data:
                if "points" not in data:
                    raise CloudError(f"{path}: an .npz cloud needs an array 'points' (N, 3); it has {sorted(data.files)}")
                points = np.asarray(data["points"])
                colors = np.asarray(data["colors"]) if "colors" in data else None
        except CloudError:
            raise
        except Exception as error:  # not a zip, a truncated file, pickled objects
            raise CloudError(f"{path}: not a readable .npz archive of arrays ({error})") from None
        if not (np.issubdtype(points.dtype, np.number) and (colors is None or np.issubdtype(colors.dtype, np.number))):
            raise CloudError(f"{path}: 'points' and 'colors' must be numeric arrays, got {points.dtype}"
                             + ("" if colors is None else f" and {colors.dtype}"))
    elif suffix in (".ply", ".obj", ".off", ".stl", ".glb"):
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


def check_cloud_in_view(points: np.ndarray, camera, name: str = "cloud") -> None:
    """A :class:`CloudError` unless ``points`` ``(N, 3)`` can be the garment the policy's camera
    sees: metres in the table frame (table at z = 0, the camera ``camera.config.height`` above
    the origin looking down), every point below the camera, a footprint :data:`GARMENT_SPAN`
    wide, and at least :data:`MIN_IN_IMAGE` of the points inside its image. Each message says
    what is wrong and how to fix it."""
    height, size = camera.config.height, camera.config.image_size
    frame = (f"fcbv infer takes points in metres in the table frame: the table at z = 0, the camera {height:g} m above "
             f"the origin looking down")
    above = int((points[:, 2] >= height).sum())
    if above:
        raise CloudError(f"{name}: {above} of {len(points)} points lie at or above the camera (z >= {height:g} m); {frame} "
                         f"(a cloud in millimetres or in the camera's own frame must be converted first)")
    span = float((points[:, :2].max(axis=0) - points[:, :2].min(axis=0)).max())
    if not GARMENT_SPAN[0] <= span <= GARMENT_SPAN[1]:
        raise CloudError(f"{name}: the points span {span:.3g} m across the table; a garment spans {GARMENT_SPAN[0]:g}-"
                         f"{GARMENT_SPAN[1]:g} m ({frame}; check the units)")
    uv = camera.project(points)
    inside = float(((uv >= 0) & (uv < size)).all(axis=1).mean())
    if inside < MIN_IN_IMAGE:
        raise CloudError(f"{name}: {100 * (1 - inside):.0f} % of the points project outside the camera's {size}x{size} image; "
                         f"{frame} (centre the garment under the camera)")


def cloud_observation(points: np.ndarray, colors: np.ndarray | None, num_points: int, camera, seed: int = 0, name: str = "cloud"):
    """An observation-like object (points, colors, pixels) with exactly ``num_points`` points;
    pixels are the camera's projection of the points (checked first: :func:`check_cloud_in_view`)."""
    check_cloud_in_view(points, camera, name)
    rng = np.random.default_rng(seed)
    if len(points) != num_points:
        warnings.warn(f"{name}: resampled from {len(points)} to {num_points} points (the model's N)", stacklevel=2)
        points, colors = resample_points(num_points, rng, points, colors)
    if colors is None:
        colors = np.full_like(points, NO_COLOR)
    return SimpleNamespace(points=points, colors=colors, pixels=camera.project(points).astype(np.float32))
