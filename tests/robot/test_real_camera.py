"""The real robot's overhead camera: a folder of rendered images feeds the same perception as
the simulator's render (tracer, routed check, bimanual grasp refinement)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

from craft_ui.annotate import render_overhead, write_rendering
from craft_ui.annotate.shapes import connector_exit_m
from craft_ui.board import Board, load_board
from craft_ui.planner.plan import Action, Pose, Step
from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.real import FakeYuMiController, FolderImageSource, OverheadView
from craft_ui.robot.real.camera import CameraError
from craft_ui.robot.runner import camera_perception, overhead_grasp_refiner

PEG = 1  # the default board's F1, a peg; the default route passes it counter-clockwise (-1)


@pytest.fixture(scope="module")
def board() -> Board:
    return load_board(None)


def _wrapped_cable(board: Board, sign: int) -> npt.NDArray[np.float64]:
    """A centreline from F0 that wraps the peg half a turn, counter-clockwise for sign -1."""
    exit_m, exit_u = connector_exit_m(board)
    f = board.fixtures.by_id(PEG)
    c = np.asarray(board.grid.xy_of_hole(f.hole), dtype=float)
    # Clear of the tracer's fixture mask, within the check's contact tolerance.
    radius = board.fixture_geometry[f.type].radius_m + board.cable.radius_m + 0.007
    p1 = exit_m + 0.04 * exit_u
    d = (c - p1) / np.linalg.norm(c - p1)
    n = np.array([-d[1], d[0]])
    side = 1.0 if sign < 0 else -1.0  # counter-clockwise passes with the peg on the left
    start = c - side * n * radius
    a0 = math.atan2(-side * n[1], -side * n[0])
    pts = [exit_m + t * 0.04 * exit_u for t in np.linspace(0.0, 1.0, 10)[:-1]]
    pts += [p1 + t * (start - p1) for t in np.linspace(0.0, 1.0, 40)]
    for a in np.linspace(0.0, math.pi, 50)[1:]:
        ang = a0 + (a if sign < 0 else -a)
        pts.append(c + radius * np.array([math.cos(ang), math.sin(ang)]))
    tangent = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
    pts += [pts[-1] + tangent * t for t in np.linspace(0.003, 0.10, 30)]
    return np.array(pts)


def _folder(tmp_path: Path, board: Board, *lines: npt.NDArray[np.float64] | None) -> Path:
    for k, line in enumerate(lines):
        r = render_overhead(board, centreline_board_m=line, draw_cable=line is not None)
        write_rendering(r, tmp_path / f"{k:03d}.png")
    return tmp_path


@pytest.mark.parametrize(("sign", "routed"), [(-1, True), (1, False)])
def test_the_routed_check_is_judged_on_the_traced_image(
    tmp_path: Path, board: Board, sign: int, routed: bool
) -> None:
    view = OverheadView(
        board, FolderImageSource(_folder(tmp_path, board, _wrapped_cable(board, sign)), board)
    )
    assert view.routed(PEG, -1) is routed
    sighting = view.last_sighting()
    assert sighting is not None
    assert np.linalg.norm(sighting.cable_xyz_m[0, :2] - board.xy_of(0)) < 0.05
    assert view.latest() is sighting.image


def test_nothing_to_see_leaves_the_item_unchecked(tmp_path: Path, board: Board) -> None:
    view = OverheadView(board, FolderImageSource(_folder(tmp_path, board, None), board))
    assert view.routed(PEG, -1) is None


def test_the_real_backend_reports_routed_from_its_camera_after_an_items_last_step(
    tmp_path: Path, board: Board
) -> None:
    view = OverheadView(
        board, FolderImageSource(_folder(tmp_path, board, _wrapped_cable(board, -1)), board)
    )
    with FakeYuMiController(initial_q_rad=yk.READY_RAD, grippers_calibrated=True) as fake:
        # The look after the item traces in this process, beside the fake's EGM sender:
        # on a loaded 2-core machine the fake once went 551 ms without a packet and the
        # 0.5 s watchdog stopped the run. A real controller sends from its own machine.
        robot = fake.backend(board, view=view, rws_timeout_s=0.5, watchdog_s=2.0)
        robot.connect()
        try:
            assert robot.state().cable_xyz_m is None  # nothing seen yet
            step = Step(
                0,
                "right",
                "lead",
                "unimanual",
                PEG,
                1,
                "G3",
                "move",
                Pose(0.25, 0.12, 0.08, 0.0),
                0.15,
                completes_item=True,
                sign=-1,
            )
            r = robot.execute(step)
            assert r.ok and r.routed is True
            cable = robot.state().cable_xyz_m
            assert cable is not None and cable.shape[1] == 3
            # A step that completes no item does not look.
            r = robot.execute(dataclasses.replace(step, index=1, completes_item=False))
            assert r.ok and r.routed is None
        finally:
            robot.close()


def test_the_follower_grasp_is_refined_on_the_camera_image(tmp_path: Path, board: Board) -> None:
    r = render_overhead(board)
    write_rendering(r, tmp_path / "000.png")
    perception = camera_perception(OverheadView(board, FolderImageSource(tmp_path, board)))
    assert perception.capture is not None and perception.cable is not None
    line = r.truth.centreline_board_m
    k = len(line) // 2
    tangent = line[k + 1] - line[k - 1]
    normal = np.array([-tangent[1], tangent[0]]) / np.linalg.norm(tangent)
    x, y = (float(v) for v in line[k] + 0.012 * normal)  # the plan's guess, beside the cable
    phases: list[tuple[Action, float]] = [("move", 0.05), ("move", 0.02), ("grip", 0.02)]
    steps = [
        Step(i, "right", "follow", "bimanual", 3, 3, "Gt3", act, Pose(x, y, z, 0.0), 0.1)
        for i, (act, z) in enumerate(phases)
    ]
    out = list(overhead_grasp_refiner(board, perception.capture)(steps))
    xy = np.array([out[0].pose.x_m, out[0].pose.y_m])
    assert np.min(np.linalg.norm(line - xy, axis=1)) < 0.003
    assert np.linalg.norm(perception.cable()[0, :2] - board.xy_of(0)) < 0.05


def test_a_folder_source_gives_its_images_in_order_then_repeats_the_last(
    tmp_path: Path, board: Board
) -> None:
    source = FolderImageSource(_folder(tmp_path, board, None, _wrapped_cable(board, -1)), board)
    origins = [Path(source.capture().origin).name for _ in range(3)]
    assert origins == ["000.png", "001.png", "001.png"]


def test_a_missing_or_empty_image_folder_is_a_one_line_error(tmp_path: Path, board: Board) -> None:
    with pytest.raises(CameraError, match="does not exist"):
        FolderImageSource(tmp_path / "nope", board)
    with pytest.raises(CameraError, match="holds no"):
        FolderImageSource(tmp_path, board)
