"""The paper's augmentation: one similarity transform of the image plane, applied consistently to
points, per-point pixels, action pixels and images.

The overhead camera looks straight down at the world origin, so scaling world x and y by ``s``,
turning them about the z axis and mirroring them (z unchanged) moves every pixel by exactly the
same 2D similarity about the image centre: pixel' = c + M (pixel - c). The heatmap targets are
computed after the transform, from the moved action pixels, so they move with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F


@dataclass
class AugmentConfig:
    """Paper: scale U(0.8, 1.2), rotation U(-pi, pi), horizontal and vertical flips p = 0.5."""

    scale: tuple[float, float] = (0.8, 1.2)
    rotation: tuple[float, float] = (-np.pi, np.pi)
    flip_probability: float = 0.5


def sample_pixel_transform(rng: np.random.Generator, config: AugmentConfig) -> np.ndarray:
    """A random 2x2 matrix ``M`` acting on pixel offsets from the image centre."""
    s = rng.uniform(*config.scale)
    a = rng.uniform(*config.rotation)
    rotation = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    flip = np.diag(
        [
            -1.0 if rng.random() < config.flip_probability else 1.0,  # horizontal: u -> -u
            -1.0 if rng.random() < config.flip_probability else 1.0,  # vertical: v -> -v
        ]
    )
    return s * rotation @ flip


def world_matrix(pixel_matrix: np.ndarray) -> np.ndarray:
    """The same transform on world (x, y): u runs along +x, v along -y."""
    axes = np.diag([1.0, -1.0])
    return axes @ pixel_matrix @ axes


def transform_pixels(pixels: np.ndarray, matrix: np.ndarray, image_size: int) -> np.ndarray:
    """``pixels`` ``(..., 2)`` -> ``c + M (pixels - c)``."""
    centre = 0.5 * image_size
    return ((np.asarray(pixels, np.float64) - centre) @ matrix.T + centre).astype(np.float32)


def transform_points(points: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """World points ``(N, 3)``: x and y by the world version of the pixel matrix, z unchanged."""
    out = np.array(points, dtype=np.float32, copy=True)
    out[:, :2] = (points[:, :2].astype(np.float64) @ world_matrix(matrix).T).astype(np.float32)
    return out


def transform_image(image: torch.Tensor, matrix: np.ndarray, mode: str = "bilinear") -> torch.Tensor:
    """Warp ``(C, H, W)`` images by the pixel transform (each output pixel samples the input at
    ``c + M^-1 (p - c)``); outside the input reads zeros."""
    inverse = torch.as_tensor(np.linalg.inv(matrix), dtype=torch.float32)
    theta = torch.zeros(1, 2, 3)
    theta[0, :, :2] = inverse  # normalised coordinates share the centre and (square) scale
    grid = F.affine_grid(theta, [1, *image.shape], align_corners=False)
    return F.grid_sample(image[None].float(), grid, mode=mode, padding_mode="zeros", align_corners=False)[0]
