"""Shared fixtures of the GUI tests: boards, a photo with a known homography, services, and
the operator app with its execution panel on a viser server."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np
import pytest

from craft_ui.app.services import load_photo
from craft_ui.app.state import Services
from craft_ui.board import Board, Camera, board_from_dict, load_board, save_board
from craft_ui.planner import Plan, Pose, Step, difficulty

if TYPE_CHECKING:
    from craft_ui.app.execution import ExecutionPanel

# A camera looking straight down with the image rotated 90° against the board and
# mildly tilted: u grows with board y, v with board x, so a wrong orientation shows.
H_TEST = np.array([[0.0, 1500.0, 60.0], [1400.0, 0.0, 40.0], [0.0, 0.15, 1.0]])


def photo_of(board: Board, H: np.ndarray, size_px: tuple[int, int] = (900, 700)) -> np.ndarray:
    """An RGB photo of the board through H: grey plate, dark holes, a red disc on every
    fixture's hole, so the warped texture can be checked against the hole positions."""
    w, h = size_px
    img = np.full((h, w, 3), 30, np.uint8)
    corners = np.array([[-0.02, -0.02], [0.38, -0.02], [0.38, 0.51], [-0.02, 0.51]])
    uv = _project(H, corners)
    cv2.fillPoly(img, [np.round(uv).astype(np.int32)], (200, 200, 190))
    for xy in board.grid.holes_xy():
        u, v = _project(H, xy[None])[0]
        cv2.circle(img, (round(u), round(v)), 3, (70, 70, 70), -1)
    for f in board.fixtures:
        u, v = _project(H, board.grid.xy_of_hole(f.hole)[None])[0]
        cv2.circle(img, (round(u), round(v)), 8, (220, 30, 30), -1)
    return img


def _project(H: np.ndarray, xy: np.ndarray) -> np.ndarray:
    p = np.concatenate([xy, np.ones((len(xy), 1))], axis=1) @ H.T
    return p[:, :2] / p[:, 2:3]


TEST_BOARD = {
    "schema": "craft_ui.board/1",
    "name": "gui_test",
    "grid": {"nx": 30, "ny": 40, "pitch_m": 0.0125},
    "placement": {"xyz_m": [0.1, -0.24, 0.0], "yaw_deg": 0.0},
    "cable": {"length_m": 1.5, "radius_m": 0.0025},
    "fixtures": [
        {"id": 0, "type": "connector", "hole": [1, 2], "yaw_deg": 90},
        {"id": 1, "type": "peg", "hole": [20, 15]},
        {"id": 2, "type": "c_clip", "hole": [12, 29], "yaw_deg": 0},
        {"id": 3, "type": "u_clip", "hole": [24, 30], "yaw_deg": 45},
    ],
    "routes": {"default": "0, -1, +2, 3"},
}
"""The tests' own board (a tier-2 route), fixed here so that changes to the shipped
boards do not move the holes the tests click."""


@pytest.fixture
def board() -> Board:
    return board_from_dict(TEST_BOARD)


@pytest.fixture
def photo_board(tmp_path: Path, board: Board) -> Board:
    """demo_tier2 with a synthetic photo and its true homography, saved under tmp_path."""
    img = photo_of(board, H_TEST)
    cv2.imwrite(str(tmp_path / "overhead.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    cam = Camera(
        H_pixel_from_board=tuple(tuple(float(v) for v in r) for r in H_TEST),  # type: ignore[arg-type]
        image_size_px=(img.shape[1], img.shape[0]),
    )
    b = board.with_(image="overhead.png", camera=cam)
    path = save_board(b, tmp_path / "board.json")
    return load_board(path)


def line_plan(board: Board, route, trace) -> Plan:
    """A test double of the planner: two steps per route item, alternating arms."""
    steps = []
    for k, item in enumerate(route.items[1:], start=1):
        x, y = board.xy_of(item.fixture_id)
        for phase in ("G1", "G2"):
            steps.append(
                Step(
                    index=len(steps),
                    arm="right" if k % 2 else "left",
                    role="lead",
                    primitive="unimanual",
                    fixture=item.fixture_id,
                    item=k,
                    phase=phase,
                    action="move",
                    pose=Pose(float(x), float(y), 0.05, math.pi / 4),
                    speed_m_s=0.1,
                )
            )
    return Plan(str(route), "craft", tuple(steps), difficulty(board, route))


@pytest.fixture
def services() -> Services:
    return Services(plan=line_plan, load_photo=load_photo, trace=None)


@contextlib.contextmanager
def execution_app(
    board: Board, services: Services, *, plan_first: bool = False, **install: Any
) -> Iterator[ExecutionPanel]:
    """The operator app on ``board`` on a viser server (on a free port) with the execution
    panel installed (``install``: :func:`~craft_ui.app.execution.install_execution`'s
    arguments), the plan made first where ``plan_first``; the panel, the app and the server
    closed after."""
    import viser

    from craft_ui.app import state as st
    from craft_ui.app.app import OperatorApp
    from craft_ui.app.execution import install_execution

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    s, eff = st.initial_state(board, services, source_path=None)
    app = OperatorApp(server, s, services, initial_effects=eff)
    p = install_execution(app, **install)
    if plan_first:
        app.enqueue(st.RequestPlan())
        app.wait_idle()
    try:
        yield p
    finally:
        p.close()
        app.close()
        server.stop()
