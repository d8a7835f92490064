"""Rendering helpers for the CLI: captioned frames, side-by-side strips, GIFs, atomic writes.

>>> frame = caption(obs.rgb, "crumpled  cov 0.42", action)   # (H, W, 3) uint8 with text
>>> save_image(strip([frame, frame2]), "out/strip.png")      # written atomically
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from fcbv.io import atomic_write_bytes
from fcbv.vocabulary import Action, Primitive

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


def save_gif(frames: Sequence[np.ndarray], path: str | Path, seconds_per_frame: float = 0.8) -> Path:
    """Write an animated GIF of ``frames`` atomically; it loops forever."""
    if not frames:
        raise ValueError("save_gif needs at least one frame")
    images = [Image.fromarray(np.ascontiguousarray(f, dtype=np.uint8)) for f in frames]
    duration = int(round(1000 * seconds_per_frame))
    return atomic_write(
        Path(path),
        lambda f: images[0].save(f, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0),
    )
