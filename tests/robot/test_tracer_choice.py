"""``--tracer`` in the runner's looks: ``craft-ui sim --look image`` and ``craft-ui run`` (the
simulator's camera with ``--look image``, the real one with ``--camera``) trace with the
tracer named, and refuse it where nothing is traced."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from craft_ui.annotate import TraceResult
from craft_ui.board import Board, Camera, load_board
from craft_ui.cli import main
from craft_ui.errors import CraftError
from craft_ui.robot.real.camera import OverheadImage, OverheadView

CAMERA = Camera(
    H_pixel_from_board=((1000.0, 0.0, 10.0), (0.0, 1000.0, 10.0), (0.0, 0.0, 1.0)),
    image_size_px=(64, 48),
)
IMAGE = np.full((48, 64, 3), 200, np.uint8)


@pytest.fixture(scope="module")
def board() -> Board:
    return load_board("tier1_clip")


def _trace(board: Board) -> TraceResult:
    xy = np.column_stack([np.linspace(0.0, 0.3, 31), np.zeros(31)])
    return TraceResult(
        status="complete",
        points_px=CAMERA.pixel_from_board(xy),
        points_board_m=xy,
        length_m=0.3,
        expected_length_m=0.3,
        lost_at_m=None,
        ambiguous_at_m=(),
        gaps_bridged=0,
        grasp_follow=None,
        grasp_lead=None,
        mask=np.zeros((48, 64), np.uint8),
    )


class _Tracer:
    def __init__(self, board: Board) -> None:
        self.result = _trace(board)
        self.images: list[npt.NDArray[np.uint8]] = []

    def __call__(
        self, image: npt.NDArray[np.uint8], b: Board, camera: Camera, *, hidden: object = None
    ) -> TraceResult:
        self.images.append(image)
        return self.result


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["sim", "tier1_clip", "--look", "truth", "--tracer", "classical"],
            "not with --look truth",
        ),
        (["run", "tier1_clip", "--backend", "real", "--tracer", "auto"], "give --camera too"),
        (
            ["run", "tier1_clip", "--backend", "sim", "--look", "truth", "--tracer", "auto"],
            "give --look image too",
        ),
    ],
)
def test_a_tracer_where_nothing_is_traced_is_bad_input(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_sim_image_looks_get_the_tracer_named(monkeypatch: pytest.MonkeyPatch) -> None:
    from craft_ui.robot.sim import cli as sim_cli

    got: dict[str, Any] = {}

    def fake_simulate(board: Board, route: str | None, **kwargs: Any) -> Any:
        got.update(kwargs)
        raise CraftError("stop before simulating")

    monkeypatch.setattr(sim_cli, "simulate", fake_simulate)
    for tracer, want in (("classical", "classical"), (None, None)):
        got.clear()
        options = sim_cli.SimOptions(board="tier1_clip", look="image", tracer=tracer)
        with pytest.raises(CraftError, match="stop before"):
            sim_cli.run_sim(options, print_json=print)
        assert got["look"] == "image"
        name = None if got["tracer"] is None else got["tracer"].__self__.name
        assert name == want


def test_run_on_the_sim_gives_its_image_looks_the_tracer_named(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from craft_ui.robot.sim import harness

    got: dict[str, Any] = {}

    def fake_setup(board: Board, route: str | None, **kwargs: Any) -> Any:
        got.update(kwargs)
        raise CraftError("stop before simulating")

    monkeypatch.setattr(harness, "sim_run_setup", fake_setup)
    args = ["run", "tier1_clip", "--backend", "sim", "--look", "image", "--tracer", "classical"]
    assert main(args) == 2 and "stop before simulating" in capsys.readouterr().err
    assert got["look"] == "image" and got["tracer"].__self__.name == "classical"


class _Source:
    def capture(self) -> OverheadImage:
        return OverheadImage(rgb=IMAGE, camera=CAMERA, time_s=0.0, origin="test")

    def close(self) -> None:
        pass


def test_the_real_camera_traces_with_the_tracer_given(board: Board) -> None:
    tracer = _Tracer(board)
    sighting = OverheadView(board, _Source(), tracer=tracer).look()
    assert len(tracer.images) == 1
    assert np.allclose(sighting.cable_xyz_m[:, :2], tracer.result.points_board_m)


def test_the_camera_named_on_the_command_line_traces_with_the_tracer_given(
    board: Board, tmp_path: Path
) -> None:
    from craft_ui.annotate import render_overhead, write_rendering
    from craft_ui.robot.real.camera import open_overhead_view

    write_rendering(render_overhead(board), tmp_path / "000.png")
    tracer = _Tracer(board)
    sighting = open_overhead_view(board, str(tmp_path), tracer=tracer).look()
    assert len(tracer.images) == 1 and tracer.images[0] is sighting.image.rgb
