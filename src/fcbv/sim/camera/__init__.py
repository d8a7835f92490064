"""Overhead pinhole RGB-D camera rendered by Warp ray casting, and the point cloud it observes.

One camera looks straight down at every environment of a :class:`~fcbv.sim.batch.GarmentBatch`.
All environments are ray cast in one launch against one ``wp.Mesh``: each environment's particles
are shifted by its own offset (environments sit on a square grid whose pitch is far larger than
any garment), so a ray cast from environment ``b``'s camera can only hit environment ``b``'s
garment. The same code runs on ``"cpu"`` and ``"cuda:0"``; host <-> device copies are limited to
the positions (when given as numpy), the per-environment bounds (``6 B`` floats), the rays that
the host samples and the images / points that are returned.

Conventions:

* world frame: metres, z up, the table is the plane z = 0 (see :mod:`fcbv.sim.garments`);
* the camera sits at ``(0, 0, height)`` of every environment and looks along -z. Image column
  ``u`` grows with world +x, image row ``v`` grows downwards with world -y, so the top of the
  image is +y (the collar side). In OpenCV terms the camera frame is (x, y, z)_cam =
  (x, -y, height - z)_world;
* pixel ``(column i, row j)`` covers the square ``[i, i + 1) x [j, j + 1)`` of continuous pixel
  coordinates ``(u, v)``; its centre is ``(i + 0.5, j + 0.5)``, and images are indexed
  ``image[row, column]``;
* depth is the distance along the optical axis, ``height - z``; where no garment is hit the

One module a concept, each name importable from here as well:

* :mod:`~fcbv.sim.camera.renderer`: :class:`CameraConfig`, :class:`Camera`, :class:`Observation`,
  :class:`RenderedImages`, :class:`EmptyViewError`, :func:`garment_colors`, :func:`sample_mask_pixels` and
  :func:`draw_hits` (how an observation's points are drawn);
* :mod:`~fcbv.sim.camera.pinhole`: :func:`look_at_rotation` and :class:`PinholeGeometry` (intrinsics,
  pose, projection), which :class:`Camera` inherits;
* :mod:`~fcbv.sim.camera.scene`: the batch's device arrays that coverage borrows too (:func:`batch_arrays`,
  :func:`device_positions`, :func:`env_bounds`) and :class:`EnvScene`, all environments in one mesh;
* :mod:`~fcbv.sim.camera.kernels`: the Warp kernels.
"""

from fcbv.sim.camera.kernels import (
    accumulate_env_bounds,
    cast_camera_rays,
    fill_pixel_centre_rays,
    offset_env_positions,
    shade_hits,
)
from fcbv.sim.camera.pinhole import PinholeGeometry, look_at_rotation
from fcbv.sim.camera.scene import (
    BatchArrays,
    EnvScene,
    Positions,
    batch_arrays,
    build_env_scene,
    device_positions,
    env_bounds,
    env_grid_offsets,
)
from fcbv.sim.camera.renderer import (
    RGB,
    Camera,
    CameraConfig,
    EmptyViewError,
    Observation,
    RayCast,
    RenderedImages,
    draw_hits,
    garment_colors,
    sample_mask_pixels,
)

__all__ = [
    "RGB",
    "BatchArrays",
    "Camera",
    "CameraConfig",
    "EmptyViewError",
    "EnvScene",
    "Observation",
    "PinholeGeometry",
    "Positions",
    "RayCast",
    "RenderedImages",
    "accumulate_env_bounds",
    "batch_arrays",
    "build_env_scene",
    "cast_camera_rays",
    "device_positions",
    "draw_hits",
    "env_bounds",
    "env_grid_offsets",
    "fill_pixel_centre_rays",
    "garment_colors",
    "look_at_rotation",
    "offset_env_positions",
    "sample_mask_pixels",
    "shade_hits",
]
