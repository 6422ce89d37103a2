"""Calibration without clicks: the hole grid found in rendered photos, and ``craft-ui calibrate``."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from craft_ui.annotate import RenderOptions, render_overhead, write_rendering
from craft_ui.annotate.errors import CalibrationError
from craft_ui.annotate.grid import detect_grid
from craft_ui.board import Board, load_board, save_board
from craft_ui.cli import main
from tests.annotate.conftest import H, W


def board_error_mm(board: Board, H_fit: np.ndarray, truth_cam) -> np.ndarray:
    """Board-frame error of a fitted homography at every hole: the true pixel of each hole
    mapped back through the fit."""
    xy = board.grid.holes_xy()
    uv = truth_cam.pixel_from_board(xy)
    hom = np.c_[uv, np.ones(len(uv))] @ np.linalg.inv(H_fit).T
    return 1000.0 * np.linalg.norm(hom[:, :2] / hom[:, 2:3] - xy, axis=1)


@pytest.mark.parametrize("tilt_deg", [0.0, 25.0])
def test_grid_fit_on_a_tilted_render(board: Board, tilt_deg: float) -> None:
    opt = RenderOptions(seed=4, width_px=W, height_px=H, tilt_deg=tilt_deg, lighting=0.5, noise=4.0)
    r = render_overhead(board, opt)
    fit = detect_grid(r.image_rgb, board)
    err = board_error_mm(board, fit.H_pixel_from_board, r.truth.camera)
    assert err.max() < 0.5, err.max()
    assert fit.reprojection_error_px < 0.5
    assert len(fit.holes) > 0.7 * board.grid.nx * board.grid.ny
    assert not fit.calibration.mirrored


def test_grid_fit_knows_which_hole_is_1_1_on_a_grey_plate(board: Board) -> None:
    """The symmetric lattice is placed by the plate's extent and the fixtures."""
    opt = RenderOptions(seed=5, width_px=W, height_px=H, tilt_deg=10.0, plate_rgb=(0.55, 0.6, 0.65))
    r = render_overhead(board, opt)
    fit = detect_grid(r.image_rgb, board)
    assert board_error_mm(board, fit.H_pixel_from_board, r.truth.camera).max() < 0.5
    assert fit.runner_up_score is None or fit.runner_up_score > fit.score


def test_no_grid_in_a_blank_image(board: Board) -> None:
    with pytest.raises(CalibrationError, match="click"):
        detect_grid(np.full((H, W, 3), 128, np.uint8), board)


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_calibrate_cli_json_and_board_file(
    board: Board, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bf = save_board(board, tmp_path / "board.json")
    r = render_overhead(board, RenderOptions(seed=6, width_px=W, height_px=H, tilt_deg=15.0))
    png, _ = write_rendering(r, tmp_path / "photo.png")
    rc, out, _ = _run(["calibrate", str(bf), "--image", str(png), "--json"], capsys)
    assert rc == 0
    d = json.loads(out)
    assert np.asarray(d["H_pixel_from_board"]).shape == (3, 3)
    assert d["reprojection_error_px"] < 0.5
    assert board_error_mm(board, np.asarray(d["H_pixel_from_board"]), r.truth.camera).max() < 0.5
    rc, out, _ = _run(
        ["calibrate", str(bf), "--image", str(png), "-o", str(tmp_path / "cal.json")], capsys
    )
    assert rc == 0 and "wrote" in out
    cal = load_board(tmp_path / "cal.json")
    assert cal.camera is not None and cal.camera.image_size_px == (W, H)
    assert cal.camera.reprojection_error_px is not None


@pytest.mark.parametrize("case", ["missing", "blank", "no_dir"])
def test_calibrate_bad_input_exits_2_with_one_line(
    board: Board, tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str
) -> None:
    bf = save_board(board, tmp_path / "board.json")
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((H, W, 3), 128, np.uint8))
    argv = {
        "missing": ["calibrate", str(bf), "--image", str(tmp_path / "nope.png")],
        "blank": ["calibrate", str(bf), "--image", str(blank)],
        "no_dir": [
            "calibrate",
            str(bf),
            "--image",
            str(blank),
            "-o",
            str(tmp_path / "x" / "b.json"),
        ],
    }[case]
    rc, out, err = _run(argv, capsys)
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_trace_cli_tracer_choice(
    tmp_path: Path, board: Board, capsys: pytest.CaptureFixture[str]
) -> None:
    bf = save_board(board, tmp_path / "board.json")
    r = render_overhead(board, RenderOptions(seed=1, width_px=W, height_px=H))
    png, _ = write_rendering(r, tmp_path / "o.png")
    rc, out, _ = _run(["trace", str(bf), "--image", str(png), "--tracer", "classical"], capsys)
    assert rc == 0 and "tracer classical" in out
    with pytest.raises(SystemExit) as exc:
        main(["trace", str(bf), "--image", str(png), "--tracer", "bogus"])
    assert exc.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
