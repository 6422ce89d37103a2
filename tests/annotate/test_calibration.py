"""Calibration: H from clicked holes (DLT + refinement), from K and T_cam_board, errors."""

from __future__ import annotations

import numpy as np
import pytest

from craft_ui.annotate import (
    CalibrationError,
    ClickError,
    calibrate_from_holes,
    default_camera,
    fit_homography,
    hole_at_pixel,
    homography_from_pose,
)
from craft_ui.board import Board, board_from_text, board_to_json


def _clicks(board: Board, H: np.ndarray, holes: list[tuple[int, int]], sigma_px: float, seed: int):
    rng = np.random.default_rng(seed)
    xy = np.array([board.grid.xy_of_hole(h) for h in holes])
    hom = np.concatenate([xy, np.ones((len(xy), 1))], axis=1) @ H.T
    uv = hom[:, :2] / hom[:, 2:3] + rng.normal(0.0, sigma_px, (len(xy), 2))
    return [((float(u), float(v)), h) for (u, v), h in zip(uv, holes, strict=True)]


HOLES = [(1, 1), (30, 1), (30, 40), (1, 40), (15, 20), (8, 33), (22, 9), (5, 12), (26, 28), (12, 5)]


def test_recovers_known_homography_from_noisy_clicks(board: Board) -> None:
    cam = default_camera(board, 1280, 720, tilt_deg=25.0)
    cal = calibrate_from_holes(board, _clicks(board, cam.H, HOLES, sigma_px=0.5, seed=3))
    assert cal.n_points == len(HOLES)
    grid = board.grid.holes_xy()
    err = np.linalg.norm(
        cam.pixel_from_board(grid) - cal.camera((1280, 720)).pixel_from_board(grid), axis=1
    )
    assert err.max() < 1.0  # every hole of the board within a pixel
    assert 0.2 < cal.rms_px < 0.8  # the click noise, not more
    assert cal.max_px >= cal.rms_px
    assert cal.backprojection_rms_mm < 1.0  # ~0.5 px of click noise at ~1 mm/px
    assert not cal.mirrored


def test_exact_clicks_fit_exactly(board: Board) -> None:
    cam = default_camera(board, 1280, 720)
    cal = calibrate_from_holes(board, _clicks(board, cam.H, HOLES[:4], sigma_px=0.0, seed=0))
    assert cal.rms_px < 1e-6 and cal.backprojection_max_mm < 1e-6
    assert np.allclose(cal.H / cal.H[2, 2], cam.H / cam.H[2, 2], rtol=1e-6, atol=1e-6)


def test_swapped_axes_are_flagged_mirrored(board: Board) -> None:
    cam = default_camera(board, 1280, 720)
    clicks = _clicks(board, cam.H, HOLES[:6], sigma_px=0.0, seed=0)
    uv = np.array([p for p, _ in clicks])
    xy = np.array([board.grid.xy_of_hole(h) for _, h in clicks])
    assert not fit_homography(uv, xy).mirrored
    assert fit_homography(uv, xy[:, ::-1]).mirrored  # columns and rows swapped


def test_pose_homography_matches_projection(board: Board) -> None:
    cam = default_camera(board, 1280, 720, tilt_deg=30.0)
    K, T = np.asarray(cam.K), np.asarray(cam.T_cam_board)
    H = homography_from_pose(K, T)
    xy = board.grid.holes_xy()[::37]
    pc = np.concatenate([xy, np.zeros((len(xy), 1))], axis=1) @ T[:3, :3].T + T[:3, 3]
    uvw = pc @ K.T
    expect = uvw[:, :2] / uvw[:, 2:3]
    hom = np.concatenate([xy, np.ones((len(xy), 1))], axis=1) @ H.T
    assert np.allclose(hom[:, :2] / hom[:, 2:3], expect, atol=1e-6)


def test_calibration_is_stored_in_the_board_file(board: Board) -> None:
    cam = default_camera(board, 1280, 720)
    cal = calibrate_from_holes(board, _clicks(board, cam.H, HOLES, sigma_px=0.3, seed=1))
    b2 = board.with_(camera=cal.camera((1280, 720)))
    back = board_from_text(board_to_json(b2))
    assert back.camera is not None and back.camera.image_size_px == (1280, 720)
    assert np.allclose(back.camera.H, cal.H)
    assert back.camera.reprojection_error_px == pytest.approx(cal.rms_px, abs=1e-4)


@pytest.mark.parametrize(
    ("holes", "match"),
    [
        ([(1, 1), (30, 1), (30, 40)], "at least 4"),
        ([(1, 1), (5, 1), (10, 1), (20, 1), (30, 1)], "collinear"),
        ([(1, 1), (10, 10), (20, 20), (1, 40)], "three of the four"),
        ([(1, 1), (30, 1), (30, 40), (1, 1)], "same"),
        ([(1, 1), (30, 1), (30, 40), (31, 40)], "off the 30×40 grid"),
    ],
)
def test_bad_reference_points(board: Board, holes: list[tuple[int, int]], match: str) -> None:
    cam = default_camera(board, 1280, 720)
    xy_ok = [h if board.grid.contains(h) else (30, 40) for h in holes]
    clicks = [
        (uv, h) for (uv, _), h in zip(_clicks(board, cam.H, xy_ok, 0.0, 0), holes, strict=True)
    ]
    with pytest.raises(CalibrationError, match=match):
        calibrate_from_holes(board, clicks)


def test_bad_pose() -> None:
    T = np.eye(4)
    with pytest.raises(CalibrationError, match="behind the camera"):
        homography_from_pose(np.eye(3), T)
    T[2, 3] = 1.0
    T[0, 0] = 2.0
    with pytest.raises(CalibrationError, match="not a rotation"):
        homography_from_pose(np.eye(3), T)


def test_click_snaps_to_hole_and_off_board_is_an_error(board: Board) -> None:
    cam = default_camera(board, 1280, 720)
    uv = cam.pixel_from_board(board.grid.xy_of_hole((7, 12)) + np.array([0.003, -0.004]))
    assert hole_at_pixel(board, cam, uv) == (7, 12)
    with pytest.raises(ClickError, match="off the board"):
        hole_at_pixel(board, cam, cam.pixel_from_board(np.array([-0.05, 0.2])))
