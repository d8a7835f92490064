"""Hand-built garments for camera and coverage tests (independent of the procedural generator)."""

from __future__ import annotations

import numpy as np

from fcbv.sim.garments import Garment

SIDE = 0.4  # metres, edge of the test square
LAYER_GAP = 0.01  # metres, front layer height above the back layer


def _grid(cells: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid coordinates (x, y) of a (cells+1)^2 lattice over the square, and canonical (u, v)."""
    ticks = np.linspace(0.0, 1.0, cells + 1)
    u, v = np.meshgrid(ticks, ticks, indexing="xy")  # u along columns (x), v along rows (y)
    return (u - 0.5) * SIDE, (v - 0.5) * SIDE, np.stack([u, v], axis=-1)


def _quad_faces(index: np.ndarray, up: bool) -> np.ndarray:
    """Two triangles per lattice quad; counter-clockwise seen from +z when ``up``."""
    a, b = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
    c, d = index[1:, 1:].ravel(), index[1:, :-1].ravel()
    tris = [np.stack([a, b, c], 1), np.stack([a, c, d], 1)]
    if not up:
        tris = [t[:, [0, 2, 1]] for t in tris]
    return np.concatenate(tris).astype(np.int32)


def single_sheet(cells: int = 20, name: str = "sheet", garment_id: int | None = None) -> Garment:
    """One-layer square at z = 0 whose faces point up (+z): from above one sees its outside."""
    x, y, uv = _grid(cells)
    vertices = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1).astype(np.float32)
    canonical = np.concatenate([uv.reshape(-1, 2), np.ones((x.size, 1))], 1).astype(np.float32)
    index = np.arange(x.size).reshape(x.shape)
    return Garment(name=name, vertices=vertices, faces=_quad_faces(index, up=True),
                   canonical=canonical, garment_id=garment_id)


def two_layer_square(cells: int = 20, name: str = "square", garment_id: int | None = None) -> Garment:
    """Two-layer 0.4 m square: back layer z = 0 facing -z, front z = 0.01 facing +z, sewn at x = +-0.2."""
    x, y, uv = _grid(cells)
    seam = np.zeros(x.shape, bool)
    seam[:, 0] = seam[:, -1] = True
    front_index = np.arange(x.size).reshape(x.shape)
    back_index = front_index.copy()
    interior = ~seam
    back_index[interior] = x.size + np.arange(interior.sum())

    z_front = np.where(seam, LAYER_GAP / 2, LAYER_GAP)
    side_front = np.where(seam, 0.0, 1.0)
    front = np.stack([x.ravel(), y.ravel(), z_front.ravel()], 1)
    back = np.stack([x[interior], y[interior], np.zeros(interior.sum())], 1)
    vertices = np.concatenate([front, back]).astype(np.float32)
    canonical = np.concatenate([
        np.concatenate([uv.reshape(-1, 2), side_front.reshape(-1, 1)], 1),
        np.concatenate([uv[interior], -np.ones((interior.sum(), 1))], 1),
    ]).astype(np.float32)
    faces = np.concatenate([_quad_faces(front_index, up=True), _quad_faces(back_index, up=False)])
    return Garment(name=name, vertices=vertices, faces=faces, canonical=canonical, garment_id=garment_id)


def rotate_z(points: np.ndarray, angle: float) -> np.ndarray:
    """Rotate points ``(N, 3)`` about the z axis by ``angle`` radians."""
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return (points @ rotation.T).astype(np.float32)
