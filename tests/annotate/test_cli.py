"""`craft-ui render` and `craft-ui trace`: files, JSON, and bad input (exit 2, one line)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from craft_ui.board import Board, save_board
from craft_ui.cli import main
from craft_ui.geometry import resample
from tests.annotate.test_trace import TRACE_JSON_KEYS


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def board_file(board: Board, tmp_path_factory: pytest.TempPathFactory) -> str:
    """The test board as a file (the static boards may be edited)."""
    return str(save_board(board, tmp_path_factory.mktemp("board") / "board.json"))


@pytest.fixture(scope="module")
def rendered(board_file: str, tmp_path_factory: pytest.TempPathFactory) -> Path:
    png = tmp_path_factory.mktemp("render") / "overhead.png"
    assert (
        main(
            [
                "render",
                board_file,
                "-o",
                str(png),
                "--seed",
                "4",
                "--width",
                "960",
                "--height",
                "540",
                "--tilt-deg",
                "10",
                "--noise",
                "3",
                "--lighting",
                "0.3",
                "--blur",
                "0.6",
                "--distractor",
            ]
        )
        == 0
    )
    return png


def test_render_json(board_file: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "o.png"
    rc, out, _ = _run(
        ["render", board_file, "-o", str(png), "--width", "640", "--height", "360", "--json"],
        capsys,
    )
    assert rc == 0
    d = json.loads(out)
    assert d["image"] == str(png) and Path(d["truth"]).is_file() and png.is_file()
    assert d["image_size_px"] == [640, 360] and d["engine"] == "opencv" and d["camera"] == "default"
    assert np.asarray(d["H_pixel_from_board"]).shape == (3, 3)
    img = cv2.imread(str(png))
    assert img is not None and img.shape == (360, 640, 3)


def test_trace_json(board_file: str, rendered: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = _run(["trace", board_file, "--image", str(rendered), "--json"], capsys)
    assert rc == 0
    d = json.loads(out)
    assert set(d) == TRACE_JSON_KEYS
    assert d["status"] == "complete" and abs(d["length_m"] - 1.5) < 0.03
    assert set(d["grasp_follow"]) == {"xy_m", "yaw_deg", "arc_m"}


def test_trace_text(board_file: str, rendered: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = _run(["trace", board_file, "--image", str(rendered)], capsys)
    assert rc == 0 and "status complete" in out and "G_F (follow)" in out


def _bad(argv: list[str], capsys: pytest.CaptureFixture[str], match: str) -> None:
    rc, out, err = _run(argv, capsys)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err and match in err, err


def test_trace_bad_inputs(
    board_file: str, rendered: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    junk = tmp_path / "junk.png"
    junk.write_text("not an image")
    _bad(["trace", board_file, "--image", str(junk)], capsys, "not a readable image")
    _bad(["trace", board_file, "--image", str(tmp_path / "missing.png")], capsys, "does not exist")
    _bad(["trace", board_file], capsys, "has no overhead image")
    bare = tmp_path / "bare.png"
    shutil.copy(rendered, bare)  # no truth file beside it, and the board has no camera
    _bad(["trace", board_file, "--image", str(bare)], capsys, "no camera calibration")
    small = tmp_path / "small.png"
    full = cv2.imread(str(rendered))
    assert full is not None
    cv2.imwrite(str(small), cv2.resize(full, (640, 360)))
    shutil.copy(rendered.with_name("overhead.truth.json"), tmp_path / "small.truth.json")
    _bad(["trace", board_file, "--image", str(small)], capsys, "calibration is for 960×540")


def test_render_bad_inputs(
    board_file: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _bad(
        ["render", board_file, "-o", str(tmp_path / "x.png"), "--lighting", "2"],
        capsys,
        "lighting",
    )
    _bad(["render", board_file, "-o", str(tmp_path / "no" / "x.png")], capsys, "does not exist")
    _bad(
        [
            "render",
            board_file,
            "-o",
            str(tmp_path / "x.png"),
            "--engine",
            "mujoco",
            "--tilt-deg",
            "5",
        ],
        capsys,
        "straight-down",
    )


def test_mujoco_engine_round_trip(
    board_file: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The simulator's own render (an independent renderer) traces too."""
    pytest.importorskip("craft_ui.robot.sim")  # selects headless EGL before MuJoCo loads
    png = tmp_path / "mj.png"
    rc, out, err = _run(
        [
            "render",
            board_file,
            "-o",
            str(png),
            "--engine",
            "mujoco",
            "--width",
            "960",
            "--height",
            "540",
            "--json",
        ],
        capsys,
    )
    if rc == 2 and "offscreen rendering failed" in err:
        pytest.skip("no offscreen OpenGL on this machine")
    assert rc == 0, err
    assert json.loads(out)["engine"] == "mujoco"
    rc, out, err = _run(["trace", board_file, "--image", str(png), "--json"], capsys)
    assert rc == 0, err
    d = json.loads(out)
    truth = json.loads(png.with_name("mj.truth.json").read_text())
    line = np.asarray(truth["centreline_board_m"])
    got = np.asarray(d["points_board_m"])
    assert len(got) > 100
    # Wherever the trace runs, it runs on the simulated cable.
    dense = resample(line, 0.001)
    dist = np.min(np.linalg.norm(got[::5, None, :] - dense[None, :, :], axis=2), axis=1)
    assert np.median(dist) < 0.002
