"""Rendering helpers for the CLI: captioned frames, side-by-side strips, GIFs, atomic writes.

>>> frame = caption(obs.rgb, "crumpled  cov 0.42", action)   # (H, W, 3) uint8 with text
>>> heat = q_overlay(obs.rgb, decision["pixels"], decision["q"][0], action)  # a head's Q on the frame
>>> save_image(grid([[frame, frame2], [heat, heat2]]), "out/strip.png")   # written atomically
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from fcbv.io import atomic_write_bytes
from fcbv.sim.camera import CameraConfig
from fcbv.vocabulary import HEADS, PAIR_HEADS, Action, Primitive

#: Marker colours of the two grasp pixels and the place pixel (our choice: visible on every palette colour).
P1_COLOR = (255, 235, 59)
P2_COLOR = (0, 229, 255)
PLACE_COLOR = (255, 255, 255)


def _font(size: int) -> ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1 has only the fixed bitmap font
        return ImageFont.load_default()


def caption(rgb: np.ndarray, text: str, action: Action | None = None) -> np.ndarray:
    """``rgb`` (H, W, 3) uint8 with ``text`` on a dark band at the top and, if given, the
    action's pixels marked (p1 yellow, p2 cyan; a PickPlace's place point white, with an arrow)."""
    image = Image.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8))
    draw = ImageDraw.Draw(image, "RGBA")
    size = max(10, image.height // 16)
    font = _font(size)
    draw.rectangle([0, 0, image.width, size + 6], fill=(0, 0, 0, 150))
    draw.text((4, 2), text, fill=(255, 255, 255), font=font)
    if action is not None and action.primitive is not Primitive.DONE:
        r = max(2, image.height // 48)
        p1, p2 = action.p1, action.p2
        if action.primitive is Primitive.PICK_PLACE:
            draw.line([p1, p2], fill=PLACE_COLOR, width=max(1, r // 2))
            _dot(draw, p2, r, PLACE_COLOR)
            _dot(draw, p1, r, P1_COLOR)
        else:
            _dot(draw, p1, r, P1_COLOR)
            _dot(draw, p2, r, P2_COLOR)
    return np.asarray(image)


def _dot(draw: ImageDraw.ImageDraw, p: Sequence[float], r: int, color: tuple[int, int, int]) -> None:
    draw.ellipse([p[0] - r, p[1] - r, p[0] + r, p[1] + r], fill=color, outline=(0, 0, 0))


def strip(frames: Sequence[np.ndarray]) -> np.ndarray:
    """Frames of equal size side by side: ``k x (H, W, 3)`` -> ``(H, k W, 3)``."""
    if not frames:
        raise ValueError("strip needs at least one frame")
    return np.concatenate([np.asarray(f, dtype=np.uint8) for f in frames], axis=1)


def grid(rows: Sequence[Sequence[np.ndarray]]) -> np.ndarray:
    """Rows of frames, each row a :func:`strip`, stacked; a shorter row is padded with black:
    ``r x k x (H, W, 3)`` -> ``(r H, k W, 3)``."""
    strips = [strip(row) for row in rows if len(row)]
    if not strips:
        raise ValueError("grid needs at least one frame")
    width = max(s.shape[1] for s in strips)
    return np.concatenate([np.pad(s, ((0, 0), (0, width - s.shape[1]), (0, 0))) for s in strips], axis=0)


#: The table colour behind a splatted cloud: the camera's default table colour, as 8-bit RGB.
TABLE_RGB = tuple(round(255 * c) for c in CameraConfig().table_color)


def splat(pixels: np.ndarray, colors: np.ndarray, size: int, radius: int = 1) -> np.ndarray:
    """A cloud's colours ``(N, 3)`` in [0, 1] drawn at its continuous ``pixels`` ``(N, 2)`` on
    a ``size x size`` table-coloured image, each point a square of ``2 radius + 1`` pixels:
    what a cloud without a camera image looks like from the policy's camera."""
    pixels, colors = np.asarray(pixels, np.float64).reshape(-1, 2), np.asarray(colors, np.float64).reshape(-1, 3)
    image = np.empty((size, size, 3), np.uint8)
    image[:] = TABLE_RGB
    u, v = (np.floor(pixels[:, k]).astype(np.int64) for k in (0, 1))
    keep = (u >= 0) & (u < size) & (v >= 0) & (v < size)
    rgb = np.clip(np.round(255 * colors[keep]), 0, 255).astype(np.uint8)
    for du in range(-radius, radius + 1):
        for dv in range(-radius, radius + 1):
            image[np.clip(v[keep] + dv, 0, size - 1), np.clip(u[keep] + du, 0, size - 1)] = rgb
    return image


#: Our choice: how far (pixels) each location's Q spreads on a heatmap figure, so that a cloud of
#: N points over a garment's few thousand pixels reads as a surface; and how dark the frame gets
#: where no location lies.
HEAT_RADIUS = 2
HEAT_BACKGROUND = 0.35


def q_overlay(rgb: np.ndarray, pixels: np.ndarray, q: np.ndarray, action: Action | None = None,
              text: str | None = None, colormap: str = "inferno") -> np.ndarray:
    """A head's Q drawn over a frame: the logits ``q`` ``(N,)`` at continuous ``pixels`` ``(N, 2)``
    of ``rgb`` ``(H, W, 3)``, min-max scaled (the figure shows where the head prefers, not its
    absolute level), each pixel the largest of the locations within :data:`HEAT_RADIUS`; the
    rest of the frame dimmed; ``action``'s pixels and ``text`` (default: the Q range) as
    :func:`caption` draws them. Returns ``(H, W, 3)`` uint8."""
    from matplotlib import colormaps

    rgb = np.asarray(rgb, dtype=np.uint8)
    pixels, q = np.asarray(pixels, np.float64).reshape(-1, 2), np.asarray(q, np.float64).reshape(-1)
    if len(pixels) != len(q):
        raise ValueError(f"q_overlay needs one Q per pixel, got {len(q)} values for {len(pixels)} pixels")
    height, width = rgb.shape[:2]
    finite = np.isfinite(q) & np.isfinite(pixels).all(axis=1)
    u, v = (np.floor(pixels[finite, k]).astype(np.int64) for k in (0, 1))
    inside = (u >= 0) & (u < width) & (v >= 0) & (v < height)
    values = q[finite][inside]
    low, high = (float(values.min()), float(values.max())) if len(values) else (0.0, 1.0)
    scaled = (values - low) / (high - low) if high > low else np.ones_like(values)
    heat = np.full((height, width), -1.0)
    for du in range(-HEAT_RADIUS, HEAT_RADIUS + 1):
        for dv in range(-HEAT_RADIUS, HEAT_RADIUS + 1):
            uu, vv = np.clip(u[inside] + du, 0, width - 1), np.clip(v[inside] + dv, 0, height - 1)
            np.maximum.at(heat, (vv, uu), scaled)
    covered = heat >= 0
    out = rgb.astype(np.float64) * HEAT_BACKGROUND
    out[covered] = 255.0 * colormaps[colormap](heat[covered])[:, :3]
    label = text if text is not None else f"Q {low:+.2f} .. {high:+.2f}"
    return caption(out.round().astype(np.uint8), label, action)


def atomic_write(path: Path, save) -> Path:
    """Call ``save(binary_file)`` on a temporary file beside ``path``, then rename it into place
    (:func:`fcbv.io.atomic_write_bytes`); returns ``path``."""
    atomic_write_bytes(Path(path), save)
    return Path(path)


def save_image(image: np.ndarray, path: str | Path) -> Path:
    """Write ``image`` (H, W, 3) uint8 as PNG atomically (temp file in the same folder, then
    ``os.replace``)."""
    pil = Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8))
    return atomic_write(Path(path), lambda f: pil.save(f, format="PNG"))


def save_gif(frames: Sequence[np.ndarray], path: str | Path, seconds_per_frame: float | Sequence[float] = 0.8) -> Path:
    """Write an animated GIF of ``frames`` atomically, each shown ``seconds_per_frame`` (one
    number, or one per frame); it loops forever."""
    if not frames:
        raise ValueError("save_gif needs at least one frame")
    images = [Image.fromarray(np.ascontiguousarray(f, dtype=np.uint8)) for f in frames]
    if isinstance(seconds_per_frame, (int, float)):
        seconds_per_frame = [seconds_per_frame] * len(frames)
    if len(seconds_per_frame) != len(frames):
        raise ValueError(f"save_gif needs one duration per frame, got {len(seconds_per_frame)} for {len(frames)} frames")
    # GIF stores centiseconds, and viewers slow frames under 20 ms down to 100 ms
    duration = [max(20, int(round(100 * t)) * 10) for t in seconds_per_frame]
    return atomic_write(
        Path(path),
        lambda f: images[0].save(f, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0),
    )



def decision_map(rgb: np.ndarray, decision: dict, action: Action) -> np.ndarray:
    """:func:`q_overlay` of a decision (``SelectingPolicy.decide(..., maps=True)``): the Q map of
    the chosen primitive's first head on ``rgb``, the chosen pair, the head and the pair's value
    in the caption. ``action`` is the decision's; not for Done, which has no pair."""
    head = PAIR_HEADS[action.primitive.value][0]
    return q_overlay(rgb, decision["pixels"], decision["q"][head], action, f"Q {HEADS[head]}, value {decision['value']:+.2f}")

#: Our choice: how long a video shows each decision frame (the observation with its action).
STILL_SECONDS = 0.8


class VideoRecorder:
    """A rollout as it moves, for :func:`save_gif`: the decision frames (:meth:`still`, each
    :data:`STILL_SECONDS`) and, between them, every ``every``-th simulated frame rendered
    (:meth:`frame_hook` gives ``GarmentEnv.step``'s ``on_frame``), each shown for ``every *
    frame_dt`` seconds, so the cloth moves at simulated speed. ``every = 0`` records the
    decision frames only."""

    def __init__(self, every: int, frame_dt: float) -> None:
        if every < 0 or frame_dt <= 0:
            raise ValueError(f"every must be >= 0 and frame_dt > 0, got {every} and {frame_dt}")
        self.every, self.frame_dt = every, frame_dt
        self.frames: list[np.ndarray] = []
        self.seconds: list[float] = []

    def still(self, frame: np.ndarray) -> None:
        self.frames.append(np.asarray(frame, dtype=np.uint8))
        self.seconds.append(STILL_SECONDS)

    def frame_hook(self, text: str):
        """``on_frame(env)`` that renders ``env``'s first environment every ``every`` frames,
        captioned ``text``; ``None`` when ``every`` is 0."""
        if not self.every:
            return None
        count = 0

        def hook(env) -> None:
            nonlocal count
            count += 1
            if count % self.every == 0:
                self.frames.append(caption(env.render().rgb[0], text))
                self.seconds.append(self.every * self.frame_dt)

        return hook

    def save(self, path: str | Path) -> Path:
        return save_gif(self.frames, path, self.seconds)
