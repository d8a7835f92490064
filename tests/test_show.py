"""Figures of the CLI: a head's Q over a frame, grids of frames, GIF timing, the rollout video."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from fcbv.sim import show
from fcbv.vocabulary import Action


def test_q_overlay_colours_the_locations_by_their_q_and_dims_the_rest() -> None:
    from matplotlib import colormaps

    rgb = np.full((48, 48, 3), 200, np.uint8)
    pixels = np.array([[10.5, 30.5], [30.5, 30.5], [20.5, 40.5]])
    q = np.array([-3.0, 2.0, 0.0])
    out = show.q_overlay(rgb, pixels, q, text="Q")
    top, bottom = (np.round(255 * np.asarray(colormaps["inferno"](x)[:3])) for x in (1.0, 0.0))
    np.testing.assert_allclose(out[32, 32], top, atol=1)      # (row v, column u) near the best location: the top colour
    np.testing.assert_allclose(out[28, 12], bottom, atol=1)   # near the worst: its bottom colour
    assert (out[20:, 40:] == round(200 * show.HEAT_BACKGROUND)).all()  # no location near: the frame dimmed
    marked = show.q_overlay(rgb, pixels, q, Action("fling", (10.5, 30.5), (30.5, 30.5)), text="Q")
    assert tuple(marked[30, 30]) == show.P2_COLOR and tuple(marked[30, 10]) == show.P1_COLOR  # the chosen pair drawn
    with pytest.raises(ValueError, match="one Q per pixel"):
        show.q_overlay(rgb, pixels, q[:2])


def test_grid_stacks_rows_and_pads_a_short_one() -> None:
    a, b = np.full((4, 5, 3), 10, np.uint8), np.full((4, 5, 3), 20, np.uint8)
    out = show.grid([[a, b], [b]])
    assert out.shape == (8, 10, 3) and (out[4:, 5:] == 0).all() and (out[4:, :5] == 20).all()
    assert show.grid([[a], []]).shape == (4, 5, 3)


def test_a_video_shows_moving_frames_at_simulated_speed_between_the_decisions(tmp_path) -> None:
    frame = np.zeros((8, 8, 3), np.uint8)
    shades = iter(range(20, 250, 20))  # a different image each render (a GIF merges repeated frames)
    env = SimpleNamespace(render=lambda: SimpleNamespace(rgb=np.full((1, 8, 8, 3), next(shades), np.uint8)))
    video = show.VideoRecorder(every=3, frame_dt=1 / 60)
    video.still(frame)
    hook = video.frame_hook("1: fling")
    for _ in range(9):
        hook(env)
    video.still(frame)
    path = video.save(tmp_path / "v.gif")
    with Image.open(path) as gif:
        durations = []
        for i in range(gif.n_frames):
            gif.seek(i)
            durations.append(gif.info["duration"])
    assert durations == [800, 50, 50, 50, 800]   # 3 frames of 1/60 s each; GIF keeps centiseconds
    assert show.VideoRecorder(every=0, frame_dt=1 / 60).frame_hook("x") is None
    with pytest.raises(ValueError, match="one duration per frame"):
        show.save_gif([frame, frame], tmp_path / "bad.gif", [0.1])
