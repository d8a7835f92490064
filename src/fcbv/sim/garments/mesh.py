"""The garment mesh type every part of fcbv consumes: :class:`Garment`, :class:`GarmentError`, the
:data:`LANDMARKS` a generated top carries, the edge and face helpers, and :func:`validate_garment`.

The conventions of the mesh (metres, z up, the flat two-layer rest state, outward faces) are
:mod:`fcbv.sim.garments`'s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh


#: Names of the semantic landmarks a generated garment carries in ``Garment.labels``.
LANDMARKS: tuple[str, ...] = (
    "left_shoulder",
    "right_shoulder",
    "left_cuff",
    "right_cuff",
    "left_hem",
    "right_hem",
    "collar",
)

# The splits of a generated (registry) garment; a mesh loaded from a file is "external".
_SPLITS = ("train", "unseen")

# Small geometric tolerances (not tunable quantities, so they live here and not in the config).
_DEGENERATE_AREA_REL = 1e-8  # face area below this * (mean edge)^2 counts as degenerate


def _unique_edges(faces: np.ndarray, num_vertices: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unique undirected edges of ``faces`` (F, 3).

    Returns:
        ``(edges (E, 2) int64 with sorted rows, inverse (3F,) edge of each face side, counts (E,))``;
        face side ``k * F + f`` is edge ``(faces[f, k], faces[f, (k + 1) % 3])``.
    """
    faces = np.asarray(faces, dtype=np.int64)
    sides = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    n = max(int(num_vertices), 1)
    keys, inverse, counts = np.unique(sides[:, 0] * n + sides[:, 1], return_inverse=True, return_counts=True)
    return np.stack([keys // n, keys % n], axis=1), inverse.reshape(-1), counts


def _first_unique_faces(faces: np.ndarray, num_vertices: int) -> np.ndarray:
    """Sorted indices of the first copy of every face (same three vertices, any order)."""
    ordered = np.sort(np.asarray(faces, dtype=np.int64), axis=1)
    n = max(int(num_vertices), 1)
    if n < 2**21:  # n**3 fits in int64: one 1-D key per face (much faster than unique(axis=0))
        _, first = np.unique((ordered[:, 0] * n + ordered[:, 1]) * n + ordered[:, 2], return_index=True)
    else:
        _, first = np.unique(ordered, axis=0, return_index=True)
    return np.sort(first)


class GarmentError(ValueError):
    """A garment mesh or garment parameter is invalid; the message names the fault."""


@dataclass(frozen=True, eq=False)
class Garment:
    """A two-layer garment mesh in its flat rest state, with canonical coordinates and labels.

    Attributes:
        name: Human-readable identifier (``"tshirt-0042"`` or a file name).
        vertices: Flat rest positions, shape ``(V, 3)``, float32, metres.
        faces: Triangles, shape ``(F, 3)``, int32, outward oriented.
        canonical: Per-vertex canonical coordinates, shape ``(V, 3)``, float32:
            ``(u, v, side)`` with ``u, v`` in [0, 1] the normalised position in the flat
            pattern (u left to right, v hem to collar) and ``side`` +1 front, -1 back,
            0 on a seam. Two garments are matched point to point through these.
        labels: Landmark name -> vertex indices (int64 arrays), see :data:`LANDMARKS`.
            A loaded mesh may lack some; consumers that need one say so.
        garment_id: Registry id (0-498) or ``None`` for a loaded mesh.
        split: ``"train"``, ``"unseen"`` or ``"external"`` (loaded from a file).
        style: Style name (``"tshirt"``, ``"long_sleeve"``, ...) or ``"mesh"``.
        params: The shape parameters the garment was generated from.
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    canonical: np.ndarray
    labels: dict[str, np.ndarray] = field(default_factory=dict)
    garment_id: int | None = None
    split: str = "external"
    style: str = "mesh"
    params: dict[str, float] = field(default_factory=dict)

    @property
    def num_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def num_faces(self) -> int:
        return int(self.faces.shape[0])

    def edges(self) -> np.ndarray:
        """Unique undirected edges, shape ``(E, 2)``, int32, each row sorted."""
        return _unique_edges(self.faces, self.num_vertices)[0].astype(np.int32)

    def missing_labels(self, *names: str) -> list[str]:
        """Which of the landmarks ``names`` this garment does not carry (or carries empty)."""
        return [n for n in names if n not in self.labels or len(self.labels[n]) == 0]

    def require_labels(self, *names: str, needed_by: str | None = None) -> None:
        """Raise a clear error when a consumer (``needed_by``, e.g. ``"the oracle"``) needs
        landmarks this garment does not carry."""
        missing = self.missing_labels(*names)
        if missing:
            who = f"{needed_by} needs them" if needed_by else "they are needed here"
            raise GarmentError(
                f"garment {self.name!r} has no landmark(s) {', '.join(missing)}; {who} "
                "(generated garments carry them; the loader derives them from a mesh's openings where it can, "
                "docs/garments.md; else pass them with load_garment(..., labels=...))"
            )

    @property
    def size(self) -> float:
        """The longer side of the flat garment's bounding box in the table plane (metres)."""
        extent = self.vertices[:, :2].max(axis=0) - self.vertices[:, :2].min(axis=0)
        return float(extent.max())

    @property
    def side(self) -> np.ndarray:
        """Per-vertex side, shape ``(V,)``, int8: +1 front layer, -1 back layer, 0 seam."""
        return np.rint(self.canonical[:, 2]).astype(np.int8)

    @property
    def layer_gap(self) -> float:
        """Height of the front layer above the back layer in the flat state (metres).

        Read it here rather than recomputing ``layer_gap_ratio * mean edge``: the mean edge of
        the two-layer mesh differs slightly from the pattern's, from which the gap was made.
        """
        return float(self.vertices[:, 2].max() - self.vertices[:, 2].min())

    def to_trimesh(self) -> trimesh.Trimesh:
        """The flat rest state as a :class:`trimesh.Trimesh` (no processing, same vertex order)."""
        return trimesh.Trimesh(self.vertices.astype(np.float64), self.faces, process=False)


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def _face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    v = vertices.astype(np.float64)
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def _mean_edge_3d(vertices: np.ndarray, faces: np.ndarray) -> float:
    v = vertices.astype(np.float64)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return float(np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1).mean())


def _degenerate_mask(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Faces with a repeated vertex or (almost) zero area relative to the mesh's edge size."""
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0])
    if repeated.all():
        return repeated
    scale = _mean_edge_3d(vertices, faces[~repeated]) ** 2
    return repeated | (_face_areas(vertices, faces) <= _DEGENERATE_AREA_REL * scale)


def validate_garment(garment: Garment) -> None:
    """Raise :class:`GarmentError` naming the first fault of ``garment``; return quietly if none.

    Checks array shapes, finite values, face indices, degenerate and duplicate faces, label
    indices, and for generated garments (split ``train`` / ``unseen``) every :data:`LANDMARKS`.
    """
    g, who = garment, f"garment {garment.name!r}"
    v, f, c = np.asarray(g.vertices), np.asarray(g.faces), np.asarray(g.canonical)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
        raise GarmentError(f"{who}: vertices must have shape (V, 3) with V > 0, got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise GarmentError(f"{who}: faces must have shape (F, 3) with F > 0, got {f.shape}")
    if c.shape != v.shape:
        raise GarmentError(f"{who}: canonical has shape {c.shape}, vertices {v.shape}")
    if not np.issubdtype(f.dtype, np.integer):
        raise GarmentError(f"{who}: faces must be integers, got {f.dtype}")
    if not (np.isfinite(v).all() and np.isfinite(c).all()):
        raise GarmentError(f"{who}: vertices or canonical contain NaN or infinite values")
    if f.min() < 0 or f.max() >= len(v):
        raise GarmentError(f"{who}: face indices span {f.min()}..{f.max()}, valid 0..{len(v) - 1}")
    degenerate = np.flatnonzero(_degenerate_mask(v, f))
    if len(degenerate):
        raise GarmentError(f"{who}: {len(degenerate)} degenerate face(s), first {degenerate[0]}")
    if len(_first_unique_faces(f, len(v))) != len(f):
        raise GarmentError(f"{who}: duplicate faces (same three vertices)")
    for label, idx in g.labels.items():
        idx = np.asarray(idx)
        if len(idx) and (idx.min() < 0 or idx.max() >= len(v)):
            raise GarmentError(f"{who}: label {label!r} indexes outside 0..{len(v) - 1}")
    if g.split in _SPLITS:
        g.require_labels(*LANDMARKS)
