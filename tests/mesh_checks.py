"""Mesh checks the garment and remeshing tests share: edges and their face counts, boundary
loops, edge lengths."""

from __future__ import annotations

import numpy as np

from fcbv.sim.garments import Garment


def edge_face_counts(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique undirected edges (E, 2) and how many faces use each (E,)."""
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1).astype(np.int64)
    n = int(faces.max()) + 1
    keys, counts = np.unique(edges[:, 0] * n + edges[:, 1], return_counts=True)  # 1-D: fast
    return np.stack([keys // n, keys % n], axis=1), counts


def boundary_loop_count(faces: np.ndarray) -> int:
    """How many closed loops the mesh's boundary edges (used by one face) form: its openings."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    edges, counts = edge_face_counts(faces)
    rim = edges[counts == 1]
    n = int(faces.max()) + 1
    graph = coo_matrix((np.ones(len(rim)), (rim[:, 0], rim[:, 1])), shape=(n, n))
    _, component = connected_components(graph, directed=False)
    return len(np.unique(component[np.unique(rim)]))


def edge_lengths(g: Garment) -> np.ndarray:
    """Length (E,) of each of the garment's edges, metres."""
    e = g.edges()
    return np.linalg.norm(g.vertices[e[:, 0]] - g.vertices[e[:, 1]], axis=1)
