"""The oracle annotator: the scripted stand-in for the paper's human annotators.

It reads privileged simulator state (vertex positions, landmark labels, the flat pattern,
current coverage) and chooses what a skilled person would:

* **Fling** by two well-separated visible points while the garment is badly crumpled: the
  shoulders when both are visible, else the hem corners, else the sleeve cuffs, else the two
  visible vertices farthest apart in the flat pattern;
* **PickPlace** once it is mostly flat and a part is folded over: among the visible vertices
  far from where the flat pattern (rigidly aligned to the current state) puts them, and whose
  place there is bare table, the farthest is picked and placed there;
* **Drag** when it is mostly flat with nothing folded over but still short of flat: both visible
  hem corners (or shoulders) are dragged outwards; with ``drag_below`` set, also whenever
  coverage lies in ``[fling_below, drag_below)``, folded flaps or not (a half-open garment);
* **Done** once coverage reaches ``done_coverage``.

Its labels are annotations (``source="annotated"`` downstream), so the paper's "human" loss
weights apply to them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from fcbv.config import check_ranges
from fcbv.policy.base import PrivilegedPolicy
from fcbv.sim.camera import Observation
from fcbv.sim.env import GarmentEnv
from fcbv.vocabulary import Action, Primitive

#: Landmark pairs the oracle flings by, in order of preference.
FLING_PAIRS: tuple[tuple[str, str], ...] = (
    ("left_shoulder", "right_shoulder"),
    ("left_hem", "right_hem"),
    ("left_cuff", "right_cuff"),
)
#: Landmark pairs it drags outwards, in order of preference.
DRAG_PAIRS: tuple[tuple[str, str], ...] = (("left_hem", "right_hem"), ("left_shoulder", "right_shoulder"))
#: Every landmark the oracle reads (its first action on a crumpled start, a fling, checks them
#: all): a garment without one of them (a loaded mesh whose openings the loader cannot read them
#: off) is refused, naming the missing ones.
NEEDED_LANDMARKS: tuple[str, ...] = tuple(sorted({name for pair in FLING_PAIRS + DRAG_PAIRS for name in pair}))


@dataclass
class OracleConfig:
    """Decision thresholds of the oracle; all our choices (the paper's annotators were people)."""

    fling_below: float = 0.75  # coverage under which the garment counts as badly crumpled
    drag_below: float = 0.0  # coverage under which a garment past fling_below is dragged open before any flap is laid back (0: never)
    done_coverage: float = 0.92  # coverage at which the oracle says Done (configurable threshold)
    misplaced_distance: float = 0.06  # m: a vertex this far from its aligned flat position is folded over
    visible_tolerance: float = 0.015  # m: a vertex is visible when the camera ray of its pixel hits within this
    alignment_rounds: int = 3  # re-fits of the rigid alignment on the vertices that are in place
    landmark_reach: float = 0.0  # m in the flat pattern: a hidden landmark is stood in for by the nearest visible vertex within this (0: only its own vertices)

    def __post_init__(self) -> None:
        check_ranges(self, fling_below="0..1", drag_below="0..1", done_coverage="0..1", misplaced_distance=">0",
                     visible_tolerance=">0", alignment_rounds=">=0", landmark_reach=">=0")


class Oracle:
    """Privileged annotator over a :class:`~fcbv.sim.env.GarmentEnv` (all its environments).

    Args:
        env: The environment whose simulator state the oracle reads (after ``reset``).
        config: Decision thresholds.
    """

    def __init__(self, env: GarmentEnv, config: OracleConfig | None = None) -> None:
        self.env = env
        self.config = config or OracleConfig()

    def act(self) -> list[Action]:
        """One action per environment of the current state."""
        env = self.env
        if env.sim is None:
            raise RuntimeError("the oracle reads the simulator: call env.reset(...) first")
        positions = env.sim.positions()
        visible = self.visible_vertices(positions)
        masks = env.render().mask  # the observation's scene: built once per state
        actions = []
        for b, garment in enumerate(env.batch.garments):
            q = positions[env.batch.env_slice(b)]
            actions.append(self._decide(garment, q, visible[b], masks[b], float(env.coverage[b])))
        return actions

    # ------------------------------------------------------------------ decisions
    def _decide(self, garment, q: np.ndarray, visible: np.ndarray, mask: np.ndarray, coverage: float) -> Action:
        cfg = self.config
        if coverage >= cfg.done_coverage:
            return Action("done")
        if coverage < cfg.fling_below:
            return Action("fling", *self._pixels(q[list(self._fling_vertices(garment, q, visible))]))
        if coverage < cfg.drag_below:
            return self._drag(garment, q, visible)
        target, residual = self.aligned_flat_positions(garment, q)
        # a folded-over flap: visible, far from where it belongs, and where it belongs is bare
        # table, so laying it there opens the garment up
        target_uv = self.env.camera.project(np.column_stack([target, np.zeros(len(target))]))
        folded = visible & (residual > cfg.misplaced_distance) & ~_covered(mask, target_uv)
        if folded.any():
            pick = int(np.argmax(np.where(folded, residual, -np.inf)))
            place = np.array([target[pick, 0], target[pick, 1], 0.0])
            p1, p2 = self._pixels(np.stack([q[pick], place]))
            return Action("pick_place", p1, self._clip_pixel(p2))
        return self._drag(garment, q, visible)

    def _drag(self, garment, q: np.ndarray, visible: np.ndarray) -> Action:
        pair = self._landmark_pair(garment, q, visible, DRAG_PAIRS)
        if pair is None:
            pair = self._farthest_visible_pair(garment, visible)
        return Action("drag", *self._pixels(q[list(pair)]))

    def _fling_vertices(self, garment, q: np.ndarray, visible: np.ndarray) -> tuple[int, int]:
        pair = self._landmark_pair(garment, q, visible, FLING_PAIRS)
        return pair if pair is not None else self._farthest_visible_pair(garment, visible)

    def _landmark_pair(self, garment, q, visible, pairs) -> tuple[int, int] | None:
        """The first landmark pair whose two landmarks both have a visible vertex (the highest
        visible one of each, or the stand-in of :meth:`_landmark_vertex`)."""
        names = sorted({name for pair in pairs for name in pair})
        garment.require_labels(*names, needed_by="the oracle (it flings and drags by them)")
        for first, second in pairs:
            chosen = []
            for name in (first, second):
                vertex = self._landmark_vertex(garment, q, visible, name)
                if vertex is None:
                    break
                chosen.append(vertex)
            if len(chosen) == 2:
                return chosen[0], chosen[1]
        return None

    def _landmark_vertex(self, garment, q, visible, name: str) -> int | None:
        """The highest visible vertex of landmark ``name``; when none is visible, the visible
        vertex nearest to the landmark in the flat pattern, if it lies within
        ``landmark_reach`` (where a person would take hold of a hidden shoulder: the cloth next
        to it); else ``None``."""
        idx = garment.labels[name]
        seen = idx[visible[idx]]
        if len(seen):
            return int(seen[np.argmax(q[seen, 2])])
        reach = self.config.landmark_reach
        candidates = np.nonzero(visible)[0]
        if reach <= 0 or len(candidates) == 0:
            return None
        rest = garment.vertices
        distance = np.linalg.norm(rest[candidates, None, :] - rest[None, idx, :], axis=-1).min(axis=1)
        nearest = int(np.argmin(distance))
        return int(candidates[nearest]) if distance[nearest] <= reach else None

    def _farthest_visible_pair(self, garment, visible: np.ndarray) -> tuple[int, int]:
        """Two visible vertices far apart in the flat pattern (a greedy farthest-point pair)."""
        idx = np.nonzero(visible)[0]
        if len(idx) < 2:
            raise RuntimeError(f"garment {garment.name!r} shows fewer than two vertices to the camera")
        rest = garment.vertices[idx, :2]
        a = int(np.argmax(np.linalg.norm(rest - rest.mean(axis=0), axis=1)))
        b = int(np.argmax(np.linalg.norm(rest - rest[a], axis=1)))
        return int(idx[a]), int(idx[b])

    # ------------------------------------------------------------------- geometry
    def visible_vertices(self, positions: np.ndarray) -> list[np.ndarray]:
        """Per environment, which vertices the camera sees: the ray through a vertex's pixel hits
        within ``visible_tolerance`` of it. Returns B boolean arrays ``(V_b,)``."""
        env = self.env
        size = env.config.camera.image_size
        counts = np.diff(env.batch.vertex_start)
        pixels = np.full((env.num_envs, int(counts.max()), 2), 0.5 * size)
        for b in range(env.num_envs):
            pixels[b, : counts[b]] = env.camera.project(positions[env.batch.env_slice(b)])
        inside = np.all((pixels >= 0.0) & (pixels < size), axis=2)
        hits, hit = env.raycast(np.where(inside[..., None], pixels, 0.5 * size))
        visible = []
        for b in range(env.num_envs):
            n = counts[b]
            gap = np.linalg.norm(hits[b, :n] - positions[env.batch.env_slice(b)], axis=1)
            visible.append(inside[b, :n] & hit[b, :n] & (gap <= self.config.visible_tolerance))
        return visible

    def aligned_flat_positions(self, garment, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where the flat pattern puts every vertex, rigidly aligned in xy to the current state
        (a Procrustes fit, re-fitted on the vertices that are in place; mirrored as well, since
        a flung garment may land back side up), and each vertex's distance from there.
        Returns ``(targets (V, 2), residual (V,))`` of the better of the two fits."""
        rest, now = garment.vertices[:, :2].astype(np.float64), q[:, :2].astype(np.float64)
        best = None
        for mirrored in (False, True):
            keep = np.ones(len(rest), dtype=bool)
            for _ in range(self.config.alignment_rounds):
                rotation, translation = _rigid_fit_2d(rest[keep], now[keep], mirrored)
                target = rest @ rotation.T + translation
                residual = np.linalg.norm(target - now, axis=1)
                keep = residual <= max(np.median(residual), 1e-6) * 2.0
            if best is None or np.median(residual) < np.median(best[1]):
                best = (target, residual)
        return best

    def _pixels(self, points: np.ndarray) -> tuple[tuple[float, float], ...]:
        uv = self.env.camera.project(np.asarray(points, dtype=np.float64))
        return tuple(self._clip_pixel(p) for p in uv)

    def _clip_pixel(self, uv: Sequence[float]) -> tuple[float, float]:
        """Keep a pixel inside the image (a place target may fall just outside the view)."""
        limit = self.env.config.camera.image_size - 1e-3
        return float(np.clip(uv[0], 0.0, limit)), float(np.clip(uv[1], 0.0, limit))


def _covered(mask: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Whether pixels ``(N, 2)`` fall on the garment mask ``(H, W)`` (outside the image: no)."""
    h, w = mask.shape
    col, row = np.floor(uv[:, 0]).astype(int), np.floor(uv[:, 1]).astype(int)
    inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
    out = np.zeros(len(uv), dtype=bool)
    out[inside] = mask[row[inside], col[inside]]
    return out


def _rigid_fit_2d(source: np.ndarray, target: np.ndarray, mirrored: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (or, ``mirrored``, reflection) ``(2, 2)`` and translation ``(2,)`` minimising
    |R s + t - target|² (Kabsch)."""
    cs, ct = source.mean(axis=0), target.mean(axis=0)
    u, _, vt = np.linalg.svd((source - cs).T @ (target - ct))
    proper = np.sign(np.linalg.det(vt.T @ u.T))
    rotation = vt.T @ np.diag([1.0, -proper if mirrored else proper]) @ u.T
    return rotation, ct - rotation @ cs


class OraclePolicy(PrivilegedPolicy):
    """The oracle's actions in the environment of :meth:`reset` (privileged: it reads that
    environment's simulator state). With ``place`` (a rule of :data:`fcbv.policy.select.PLACE_RULES`)
    a PickPlace's place is first moved to the observed garment point nearest to it on the image,
    all that a place head scoring the cloud's points can choose, and then laid by that rule
    (:func:`fcbv.policy.select.place_pixel`): the oracle confined to a learned policy's action
    space, which bounds what that policy can reach. ``None``: where the flap belongs."""

    name = "oracle"
    source = "annotated"

    def __init__(self, config: OracleConfig | None = None, place: str | None = None) -> None:
        from fcbv.policy.select import PLACE_RULES

        if place is not None and place not in PLACE_RULES:
            raise ValueError(f"oracle place must be None or one of {', '.join(map(repr, PLACE_RULES))}, got {place!r}")
        self.config, self.place = config or OracleConfig(), place

    def act(self, observations: Sequence[Observation]) -> list[Action]:
        actions = Oracle(self.env, self.config).act()
        if self.place is None:
            return actions
        from fcbv.policy.select import nearest_indices, place_pixel

        out = []
        for action, obs in zip(actions, observations):
            if action.primitive is Primitive.PICK_PLACE and len(obs.pixels):
                on_garment = obs.pixels[nearest_indices(np.asarray([action.p2]), obs.pixels)[0]]
                action = Action(action.primitive, action.p1, place_pixel(action.p1, on_garment, self.place, obs.mask.shape[-1]))
            out.append(action)
        return out
