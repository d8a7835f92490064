"""Several garments concatenated into one particle array, the layout shared by every Warp kernel.

Environment ``b`` owns particles ``vertex_start[b]:vertex_start[b + 1]`` and triangles
``face_start[b]:face_start[b + 1]``; ``faces`` holds global particle indices.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from fcbv.sim.garments import Garment


@dataclass(frozen=True, eq=False)
class GarmentBatch:
    """B garments laid out back to back.

    Attributes:
        garments: The B garments, in environment order.
        vertex_start: Particle offsets, shape ``(B + 1,)``, int64.
        face_start: Triangle offsets, shape ``(B + 1,)``, int64.
        faces: Triangles with global particle indices, shape ``(sum F, 3)``, int32.
        vertex_env: Environment of each particle, shape ``(P,)``, int32.
        face_env: Environment of each triangle, shape ``(sum F,)``, int32.
        rest_positions: Flat rest state of every particle, shape ``(P, 3)``, float32.
        canonical: Canonical coordinates of every particle, shape ``(P, 3)``, float32.
    """

    garments: tuple[Garment, ...]
    vertex_start: np.ndarray
    face_start: np.ndarray
    faces: np.ndarray
    vertex_env: np.ndarray
    face_env: np.ndarray
    rest_positions: np.ndarray
    canonical: np.ndarray

    @classmethod
    def from_garments(cls, garments: Sequence[Garment]) -> "GarmentBatch":
        if len(garments) == 0:
            raise ValueError("a GarmentBatch needs at least one garment")
        nv = np.array([g.num_vertices for g in garments], dtype=np.int64)
        nf = np.array([g.num_faces for g in garments], dtype=np.int64)
        vertex_start = np.concatenate([[0], np.cumsum(nv)])
        face_start = np.concatenate([[0], np.cumsum(nf)])
        faces = np.concatenate(
            [g.faces.astype(np.int64) + vertex_start[b] for b, g in enumerate(garments)]
        ).astype(np.int32)
        return cls(
            garments=tuple(garments),
            vertex_start=vertex_start,
            face_start=face_start,
            faces=faces,
            vertex_env=np.repeat(np.arange(len(garments), dtype=np.int32), nv),
            face_env=np.repeat(np.arange(len(garments), dtype=np.int32), nf),
            rest_positions=np.concatenate([g.vertices for g in garments]).astype(np.float32),
            canonical=np.concatenate([g.canonical for g in garments]).astype(np.float32),
        )

    @property
    def num_envs(self) -> int:
        return len(self.garments)

    @property
    def num_particles(self) -> int:
        return int(self.vertex_start[-1])

    def env_slice(self, env: int) -> slice:
        return slice(int(self.vertex_start[env]), int(self.vertex_start[env + 1]))

    def split(self, per_particle: np.ndarray) -> list[np.ndarray]:
        """Cut a per-particle array of shape ``(P, ...)`` into B per-environment arrays."""
        return [per_particle[self.env_slice(b)] for b in range(self.num_envs)]
