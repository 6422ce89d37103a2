"""The simulated cable's initial lay: found wherever a board meets the assumptions, and the
lays that fitted before kept as they were."""

from __future__ import annotations

import numpy as np
import pytest

from craft_ui.board import Board
from craft_ui.geometry import polyline_length, random_cable_lay
from craft_ui.robot.sim.lay import seeded_lay
from craft_ui.robot.sim.world import f0_exit
from tests.boards import make_board


def blocked_board(kind: str) -> Board:
    """F0 on the board's left edge facing +x, and a fixture 5 holes (the least spacing the
    assumptions allow) straight ahead of it: no gradual bend gets round it."""
    yaw = None if kind == "peg" else 90.0
    return make_board(
        [(0, "connector", (1, 20), 0.0), (1, kind, (6, 20), yaw), (2, "peg", (20, 30), None)]
    )


@pytest.mark.parametrize("kind", ["peg", "c_clip", "u_clip", "connector"])
def test_a_fixture_straight_ahead_of_f0_still_gets_a_lay(kind: str) -> None:
    board = blocked_board(kind)
    with pytest.raises(ValueError, match="no untangled lay"):
        for margin in (0.06, 0.12, 0.2):
            random_cable_lay(board, 0, margin_m=margin)
    lay = seeded_lay(board, 0)
    exit_xy, _ = f0_exit(board)
    assert lay[0] == pytest.approx(exit_xy)
    assert polyline_length(lay) == pytest.approx(board.cable.length_m, abs=0.011)
    # It may lie against a fixture, never through one.
    r_cable = board.cable.radius_m
    for f in board.fixtures:
        if f.id == 0:
            continue
        c = board.grid.xy_of_hole(f.hole)
        r = board.fixture_geometry[f.type].radius_m
        assert np.min(np.linalg.norm(lay - c, axis=1)) >= r + r_cable - 1e-9
    # Untangled: no two points further than a few apart along it come closer than 4 radii.
    d = np.linalg.norm(lay[:, None, :] - lay[None, :, :], axis=2)
    far_along = np.abs(np.arange(len(lay))[:, None] - np.arange(len(lay))[None, :]) > 4
    assert np.min(d[far_along]) >= 4.0 * r_cable - 1e-9


def test_a_lay_that_fitted_before_is_unchanged() -> None:
    board = make_board([(0, "connector", (1, 20), 0.0), (1, "peg", (12, 20), None)])
    assert np.array_equal(seeded_lay(board, 3), random_cable_lay(board, 3))
