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


def open_front_top(
    width: float = 0.5,
    length: float = 0.6,
    cell: float = 0.025,
    neck_width: float = 0.2,
    armhole_depth: float = 0.2,
    front_gap: float = 0.1,
    name: str = "open_front",
) -> Garment:
    """A sleeveless two-layer top whose front is open from hem to neck (a cardigan, a vest).

    The back is the whole ``width`` x ``length`` rectangle at z = 0 facing -z; the front is two
    panels at z = ``LAYER_GAP`` facing +z, ``front_gap`` apart in the middle (0: their inner
    edges touch, on separate vertices). The layers are sewn (share vertices) only at the side
    seams (x = +-width/2, from the hem up to the armhole) and the shoulders (the top edge outside
    the neck); the hem, the armholes, the neck and the front between the panels are open.
    A lattice of ``cell``-sized quads, two triangles each; ``front_gap`` a multiple of ``cell``.
    """
    nx, ny = int(round(width / cell)), int(round(length / cell))
    x = np.linspace(-0.5 * width, 0.5 * width, nx + 1)
    y = np.linspace(-0.5 * length, 0.5 * length, ny + 1)
    tol = 1e-9

    def sewn(i: int, j: int) -> bool:
        side_seam = i in (0, nx) and y[j] <= y[-1] - armhole_depth + tol
        shoulder = j == ny and abs(x[i]) >= 0.5 * neck_width - tol
        return side_seam or shoulder

    index: dict[tuple, int] = {}
    points: list[tuple[float, float, float, float]] = []  # x, y, z, side

    def vertex(i: int, j: int, layer: int) -> int:
        """Vertex of node (i, j) on ``layer`` (-1 back, 0 / 1 the left / right front panel)."""
        key = ("seam", i, j) if sewn(i, j) else (layer, i, j)
        if key not in index:
            index[key] = len(points)
            side = 0 if key[0] == "seam" else (-1 if layer < 0 else 1)
            points.append((x[i], y[j], LAYER_GAP * 0.5 * (1 + side), side))
        return index[key]

    faces = []
    for c in range(nx):
        front_panel = 0 if x[c + 1] <= -0.5 * front_gap + tol else 1 if x[c] >= 0.5 * front_gap - tol else None
        for r in range(ny):
            corners = [(c, r), (c + 1, r), (c + 1, r + 1), (c, r + 1)]
            back = [vertex(i, j, -1) for i, j in corners]
            faces += [[back[0], back[2], back[1]], [back[0], back[3], back[2]]]  # facing -z
            if front_panel is not None:
                front = [vertex(i, j, front_panel) for i, j in corners]
                faces += [[front[0], front[1], front[2]], [front[0], front[2], front[3]]]  # facing +z
    p = np.array(points)
    uv = (p[:, :2] - p[:, :2].min(axis=0)) / np.ptp(p[:, :2], axis=0)
    return Garment(
        name=name,
        vertices=p[:, :3].astype(np.float32),
        faces=np.array(faces, dtype=np.int32),
        canonical=np.column_stack([uv, p[:, 3]]).astype(np.float32),
    )
