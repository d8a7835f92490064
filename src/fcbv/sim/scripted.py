"""A scripted smoothing policy that reads only the observation (mask, pixels), never sim state.

It is the demo's baseline, not the oracle annotator: it needs no landmarks, so it also runs on
loaded meshes. The rule, per call of :meth:`ScriptedPolicy.act`:

1. **Fling** for the first ``min_flings`` actions, and again whenever the mask area falls below
   ``crumpled_fraction`` of the largest area seen so far (a fling made things worse, or the
   garment was disturbed). The grasp pixels are the two mask pixels farthest apart along the
   mask's principal axis, moved ``inset_px`` towards the centroid so the grasp lands on cloth.
2. Otherwise **PickPlace**: pick the mask pixel farthest from the centroid (moved inward by
   ``inset_px``) and place it ``place_distance_px`` further outward. After a PickPlace that did
   not grow the area, the next one tries the farthest pixel a quarter turn further round.
3. **Done** once ``patience`` actions in a row grew the area by less than ``min_gain``.

>>> policy = ScriptedPolicy()
>>> action = policy.act(obs)            # obs: fcbv.sim.camera.Observation
>>> policy.reset()                      # before a new episode
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fcbv.sim.camera import Observation
from fcbv.vocabulary import Action, Primitive


@dataclass
class ScriptedPolicyConfig:
    """Every number is our choice, tuned by eye on a few unseen garments."""

    min_flings: int = 1  # always fling first: a crumpled garment gains most from a fling
    max_flings: int = 3  # flings in one episode at most; after that only PickPlace / Done
    crumpled_fraction: float = 0.85  # fling again when area < this x the largest area seen
    inset_px: float = 3.0  # move grasp pixels this far towards the centroid so they hit cloth
    place_distance_px: float = 12.0  # PickPlace carries the picked pixel this far outward
    sector_deg: float = 60.0  # half-width of the direction sector searched for a PickPlace pick
    min_gain: float = 0.01  # relative mask-area growth that counts as progress
    patience: int = 2  # Done after this many actions in a row without progress
    min_grasp_separation_px: float = 10.0  # fling grasps closer than this are spread apart


class ScriptedPolicy:
    """Observation-only baseline: fling while crumpled, pick-and-place outward, then Done."""

    def __init__(self, config: ScriptedPolicyConfig | None = None) -> None:
        self.config = config or ScriptedPolicyConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the episode (areas seen, actions taken)."""
        self.max_area = 0
        self.last_area: int | None = None
        self.last_primitive: Primitive | None = None
        self.flings = 0
        self.steps = 0
        self.stalled = 0
        self.turn = 0

    def act(self, observation: Observation) -> Action:
        """The next action for ``observation``; updates the policy's episode memory."""
        c = self.config
        mask = np.asarray(observation.mask, dtype=bool)
        area = int(mask.sum())
        if area == 0:
            return self._take(Action(Primitive.DONE), area)
        if self.last_area is not None:
            gained = area > self.last_area * (1.0 + c.min_gain)
            self.stalled = 0 if gained else self.stalled + 1
            if not gained and self.last_primitive is Primitive.PICK_PLACE:
                self.turn += 1
        self.max_area = max(self.max_area, area)
        if self.steps >= c.min_flings and self.stalled >= c.patience:
            return self._take(Action(Primitive.DONE), area)
        crumpled = self.steps < c.min_flings or area < c.crumpled_fraction * self.max_area
        if crumpled and self.flings < c.max_flings:
            p1, p2 = fling_pixels(mask, c.inset_px, c.min_grasp_separation_px)
            self.flings += 1
            return self._take(Action(Primitive.FLING, p1, p2), area)
        pick, place = pick_place_pixels(mask, c.inset_px, c.place_distance_px, self.turn * 0.5 * math.pi, c.sector_deg)
        return self._take(Action(Primitive.PICK_PLACE, pick, place), area)

    def _take(self, action: Action, area: int) -> Action:
        self.last_area = area
        self.last_primitive = action.primitive
        self.steps += 1
        return action


# ----------------------------------------------------------------------- pixel geometry
def _mask_pixels(mask: np.ndarray) -> np.ndarray:
    """Continuous ``(u, v)`` pixel centres of the mask, ``(K, 2)``."""
    rows, cols = np.nonzero(mask)
    return np.stack([cols + 0.5, rows + 0.5], axis=1).astype(np.float64)


def _onto_mask(mask: np.ndarray, pixel: np.ndarray, centroid: np.ndarray, inset: float) -> np.ndarray:
    """Move ``pixel`` ``inset`` pixels towards ``centroid``; if it then misses the mask, keep
    walking towards the centroid until it hits (the centroid of a crumpled blob usually does),
    else snap to the nearest mask pixel."""
    h, w = mask.shape
    direction = centroid - pixel
    length = float(np.linalg.norm(direction))
    unit = direction / length if length > 1e-9 else np.zeros(2)
    for step in np.arange(min(inset, length), length + 1.0, 1.0):
        p = pixel + unit * step
        col, row = int(np.clip(p[0], 0, w - 1)), int(np.clip(p[1], 0, h - 1))
        if mask[row, col]:
            return np.array([col + 0.5, row + 0.5]) if step > inset else p
    pixels = _mask_pixels(mask)
    return pixels[np.argmin(np.linalg.norm(pixels - pixel, axis=1))]


def fling_pixels(mask: np.ndarray, inset: float, min_separation: float) -> tuple[np.ndarray, np.ndarray]:
    """The two mask pixels farthest apart along the principal axis, moved inward by ``inset``."""
    pixels = _mask_pixels(mask)
    centroid = pixels.mean(axis=0)
    centred = pixels - centroid
    if len(pixels) >= 2:
        _, vectors = np.linalg.eigh(np.cov(centred.T))
        axis = vectors[:, -1]
    else:
        axis = np.array([1.0, 0.0])
    s = centred @ axis
    lo, hi = pixels[np.argmin(s)], pixels[np.argmax(s)]
    p1, p2 = _onto_mask(mask, lo, centroid, inset), _onto_mask(mask, hi, centroid, inset)
    if np.linalg.norm(p1 - p2) < min_separation:  # a tiny blob: grasp across it along the axis
        p1 = _onto_mask(mask, centroid - 0.5 * min_separation * axis, centroid, 0.0)
        p2 = _onto_mask(mask, centroid + 0.5 * min_separation * axis, centroid, 0.0)
    return p1, p2


def pick_place_pixels(
    mask: np.ndarray, inset: float, distance: float, turn: float = 0.0, sector_deg: float = 60.0
) -> tuple[np.ndarray, np.ndarray]:
    """Pick the mask pixel farthest from the centroid (within ``sector_deg`` of the farthest
    direction turned by ``turn`` radians), moved inward; place it ``distance`` pixels outward."""
    h, w = mask.shape
    pixels = _mask_pixels(mask)
    centroid = pixels.mean(axis=0)
    offsets = pixels - centroid
    radius = np.linalg.norm(offsets, axis=1)
    angles = np.arctan2(offsets[:, 1], offsets[:, 0])
    target = angles[np.argmax(radius)] + turn
    in_sector = np.abs(np.angle(np.exp(1j * (angles - target)))) <= math.radians(sector_deg)
    candidates = np.where(in_sector, radius, -1.0)
    far = pixels[int(np.argmax(candidates))]
    pick = _onto_mask(mask, far, centroid, inset)
    outward = far - centroid
    norm = float(np.linalg.norm(outward))
    outward = outward / norm if norm > 1e-9 else np.array([1.0, 0.0])
    place = far + distance * outward
    place = np.clip(place, 0.5, [w - 0.5, h - 0.5])
    return pick, place
