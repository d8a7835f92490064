"""Pinhole geometry: :func:`look_at_rotation` for a posed camera, and :class:`PinholeGeometry`, the
intrinsics, pose, projection and back-projection that :class:`~fcbv.sim.camera.Camera` inherits.
"""

from __future__ import annotations

import numpy as np


def look_at_rotation(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``(3, 3)`` rotation taking OpenCV camera axes (x right, y down, z forward) to world for a
    camera at ``position`` looking at ``target``, the image's top towards world +y (as the
    overhead camera's) or, for a camera looking along y, towards +z."""
    forward = target - position
    if not np.linalg.norm(forward) > 0:
        raise ValueError(f"a camera cannot look at its own position {tuple(position)}")
    forward = forward / np.linalg.norm(forward)
    top = np.array([0.0, 1.0, 0.0]) if abs(forward[1]) < 0.99 else np.array([0.0, 0.0, 1.0])
    down = -(top - forward * (top @ forward))
    down /= np.linalg.norm(down)
    return np.column_stack([np.cross(down, forward), down, forward])


class PinholeGeometry:
    """A pinhole camera's geometry: intrinsics, pose, projection and the rays through pixels.

    The frames and pixel conventions are :mod:`fcbv.sim.camera`'s. A subclass sets ``config`` (its
    ``image_size`` and ``height``), ``focal`` (pixels), ``principal`` ``(2,)``, ``_position`` ``(3,)``
    and ``_rotation`` ``(3, 3)`` (OpenCV camera axes to world), as :class:`~fcbv.sim.camera.Camera` does.
    """

    @property
    def K(self) -> np.ndarray:
        """Intrinsic matrix, shape ``(3, 3)``: fx = fy, principal point at the image centre."""
        return np.array(
            [
                [self.focal, 0.0, self.principal[0]],
                [0.0, self.focal, self.principal[1]],
                [0.0, 0.0, 1.0],
            ]
        )

    @property
    def position(self) -> np.ndarray:
        """Camera centre in the world frame, shape ``(3,)``."""
        return self._position.copy()

    @property
    def world_from_camera(self) -> np.ndarray:
        """Rotation taking OpenCV camera axes (x right, y down, z forward) to world, ``(3, 3)``
        (overhead: ``diag(1, -1, -1)``)."""
        return self._rotation.copy()

    @property
    def world_from_camera_pose(self) -> np.ndarray:
        """The camera's pose, ``(4, 4)``: camera-frame points (OpenCV axes) to world."""
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = self._rotation, self._position
        return pose

    @property
    def table_half_extent(self) -> float:
        """Half the side of the square of table (z = 0) the image covers, metres."""
        return 0.5 * self.config.image_size * self.config.height / self.focal

    def project(self, points: np.ndarray) -> np.ndarray:
        """Continuous pixel coordinates of world points.

        Args:
            points: Shape ``(N, 3)``, world metres, below the camera (z < height).

        Returns:
            ``(u, v)``, shape ``(N, 2)``, float64; pixel ``(i, j)`` spans ``[i, i+1) x [j, j+1)``.
        """
        points = np.asarray(points, np.float64).reshape(-1, 3)
        in_camera = (points - self.position) @ self.world_from_camera  # rows: R^T (p - c)
        if np.any(in_camera[:, 2] <= 0.0):
            raise ValueError("points at or above the camera height cannot be projected")
        return in_camera[:, :2] / in_camera[:, 2:3] * self.focal + self.principal

    def pixel_rays(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rays through continuous pixel coordinates.

        Args:
            uv: Shape ``(N, 2)``.

        Returns:
            origins ``(N, 3)`` (the camera centre) and unit directions ``(N, 3)``, world frame.
        """
        directions = self._ray_directions(uv)
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        return np.broadcast_to(self.position, directions.shape).copy(), directions

    def unproject(self, uv: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """World points at ``depth`` along the optical axis behind pixels: (N, 2), (N,) -> (N, 3)."""
        return self.position + np.asarray(depth, np.float64)[:, None] * self._ray_directions(uv)

    def _ray_directions(self, uv: np.ndarray) -> np.ndarray:
        """World ray directions with unit depth (z component -1), shape ``(N, 3)``."""
        uv = np.asarray(uv, np.float64).reshape(-1, 2)
        normalised = (uv - self.principal) / self.focal
        in_camera = np.concatenate([normalised, np.ones((len(uv), 1))], axis=1)
        return in_camera @ self.world_from_camera.T
