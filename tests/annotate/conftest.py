"""Shared fixtures of the perception tests: a board and renders of it, made once per session."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from craft_ui.annotate import Rendering, RenderOptions, render_overhead
from craft_ui.annotate.shapes import connector_exit_m
from craft_ui.board import Board, CableSpec
from craft_ui.geometry import arc_lengths, resample
from tests.boards import make_board

# Smaller than the product's 1280×720 to keep the suite fast; the cable is still ~5 px wide.
W, H = 960, 540


@pytest.fixture(scope="session")
def board() -> Board:
    """A fixed four-fixture board (not a static board, which may be edited)."""
    return make_board(
        [
            (0, "connector", (1, 2), 90.0),
            (1, "peg", (20, 15), None),
            (2, "c_clip", (12, 29), 0.0),
            (3, "u_clip", (24, 30), 45.0),
        ],
        routes={"default": "0, -1, +2, 3"},
    )


@pytest.fixture(scope="session")
def clean(board: Board) -> Rendering:
    return render_overhead(board, RenderOptions(seed=1, width_px=W, height_px=H))


@pytest.fixture(scope="session")
def hard(board: Board) -> Rendering:
    """Tilted camera, lighting gradient, noise, blur and a distractor."""
    opt = RenderOptions(
        seed=2,
        width_px=W,
        height_px=H,
        tilt_deg=20.0,
        lighting=0.6,
        noise=6.0,
        blur_px=1.0,
        distractor=True,
    )
    return render_overhead(board, opt)


def crossing_case() -> tuple[Board, npt.NDArray[np.float64]]:
    """A board with only F0 and a cable that loops over itself (a prolate cycloid), so the
    trace must go straight through a crossing."""
    b = make_board([(0, "connector", (15, 3), -90.0)])
    t = np.linspace(0.0, 4.0 * math.pi, 2000)
    k, scale = 1.8, 0.035
    p = np.stack([t - k * np.sin(t), 1.0 - k * np.cos(t)], axis=1) * scale
    p -= p[0]
    exit_xy, u = connector_exit_m(b)
    d0 = p[5] - p[0]
    a = math.atan2(u[1], u[0]) - math.atan2(d0[1], d0[0])
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    line = resample(p @ R.T + exit_xy, 0.002)
    return b.with_(cable=CableSpec(length_m=float(arc_lengths(line)[-1]))), line


def distance_to(
    points: npt.NDArray[np.float64], line: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """Distance from each point to a polyline's vertices densified to 0.5 mm."""
    dense = resample(line, 0.0005)
    return np.min(np.linalg.norm(points[:, None, :] - dense[None, :, :], axis=2), axis=1)
