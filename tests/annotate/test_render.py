"""The synthetic overhead renderer: truth file, camera consistency, options, errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from craft_ui.annotate import (
    RenderError,
    Rendering,
    RenderOptions,
    default_camera,
    render_overhead,
    write_rendering,
)
from craft_ui.annotate.render import read_truth_camera, render_camera, truth_path_for
from craft_ui.annotate.segment import load_image
from craft_ui.board import Board
from craft_ui.geometry import random_cable_lay

from .conftest import H, W, distance_to


def test_truth_matches_image_and_lay(board: Board, clean: Rendering, tmp_path: Path) -> None:
    png, truth_file = write_rendering(clean, tmp_path / "overhead.png")
    assert truth_file == truth_path_for(png) == tmp_path / "overhead.truth.json"
    img = load_image(png)
    assert img.shape == (H, W, 3)
    assert np.array_equal(img, clean.image_rgb)  # PNG is lossless
    d = json.loads(truth_file.read_text())
    assert (
        d["schema"] == "craft_ui.render_truth/1" and d["seed"] == 1 and d["image_size_px"] == [W, H]
    )
    cam = read_truth_camera(png)
    assert cam is not None and np.allclose(cam.H, clean.truth.camera.H)
    line = np.asarray(d["centreline_board_m"])
    assert np.allclose(cam.pixel_from_board(line), np.asarray(d["centreline_px"]), atol=1e-2)
    # The drawn cable is the seeded lay (smoothed), starting at F0's exit.
    lay = random_cable_lay(board, 1)
    assert np.allclose(line[0], lay[0])
    assert distance_to(lay, line).max() < 0.002
    # The cable is dark where the truth says it is, the plate light beside it.
    gray = img.mean(axis=2)
    uv = np.round(clean.truth.centreline_px[10:-10:25]).astype(int)
    assert np.median(gray[uv[:, 1], uv[:, 0]]) < 80
    assert np.median(gray) > 120


def test_same_seed_same_image(board: Board, clean: Rendering) -> None:
    again = render_overhead(board, RenderOptions(seed=1, width_px=W, height_px=H))
    assert np.array_equal(again.image_rgb, clean.image_rgb)


def test_board_camera_is_used_and_scaled(board: Board) -> None:
    cam = default_camera(board, 1280, 720, tilt_deg=10.0)
    b = board.with_(camera=cam)
    assert np.allclose(render_camera(b, RenderOptions(width_px=1280, height_px=720)).H, cam.H)
    half = render_camera(b, RenderOptions(width_px=640, height_px=360))
    xy = board.grid.holes_xy()[::50]
    assert np.allclose(
        half.pixel_from_board(xy), (cam.pixel_from_board(xy) + 0.5) / 2.0 - 0.5, atol=1e-6
    )
    with pytest.raises(RenderError, match="tilt"):
        render_camera(b, RenderOptions(tilt_deg=10.0))


def test_default_camera_frames_the_whole_plate(board: Board, hard: Rendering) -> None:
    from craft_ui.annotate.shapes import plate_rect_m

    lo, hi = plate_rect_m(board)
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    uv = hard.truth.camera.pixel_from_board(corners)
    assert np.all(uv >= -0.5) and np.all(uv[:, 0] <= W - 0.5) and np.all(uv[:, 1] <= H - 0.5)
    assert hard.truth.camera.K is not None and hard.truth.camera.T_cam_board is not None
    assert hard.truth.distractor_board_m is not None


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lighting": 1.5}, "lighting"),
        ({"tilt_deg": 75.0}, "tilt"),
        ({"width_px": 10}, "image size"),
        ({"noise": -1.0}, "noise"),
        ({"blur_px": 50.0}, "blur"),
    ],
)
def test_bad_options(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(RenderError, match=match):
        RenderOptions(**kwargs)  # type: ignore[arg-type]


def test_bad_output_path(clean: Rendering, tmp_path: Path) -> None:
    with pytest.raises(RenderError, match="does not exist"):
        write_rendering(clean, tmp_path / "missing" / "x.png")
    with pytest.raises(RenderError, match=r"\.png"):
        write_rendering(clean, tmp_path / "x.jpg")
