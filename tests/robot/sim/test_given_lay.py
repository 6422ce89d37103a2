"""The simulated cable laid where a plan's traced cable lies (a rehearsal's start), instead
of the seeded lay."""

from __future__ import annotations

import numpy as np
import pytest

from craft_ui.board import load_board
from craft_ui.geometry import arc_lengths, polyline_length, random_cable_lay
from craft_ui.robot.sim import SimBackend
from craft_ui.robot.sim.lay import given_lay
from craft_ui.robot.sim.world import f0_exit


def _median_gap_m(a: np.ndarray, b: np.ndarray) -> float:
    """Median distance from each point of ``a`` to the polyline ``b`` (sampled every mm)."""
    s = arc_lengths(b[:, :2])
    t = np.arange(0.0, s[-1], 0.001)
    dense = np.stack([np.interp(t, s, b[:, 0]), np.interp(t, s, b[:, 1])], axis=1)
    return float(np.median(np.min(np.linalg.norm(a[:, None, :2] - dense[None], axis=2), axis=1)))


def test_a_short_trace_is_laid_from_f0_s_exit_and_carried_on_to_the_cable_s_length() -> None:
    board = load_board("tier1_clip")
    full = random_cable_lay(board, 3)
    exit_xy, yaw = f0_exit(board)
    # A trace that starts inside the connector and loses the cable half-way.
    inside = exit_xy - 0.01 * np.array([np.cos(yaw), np.sin(yaw)])
    trace = np.vstack([inside, full[: len(full) // 2]])
    lay = given_lay(board, trace)
    assert lay[0] == pytest.approx(exit_xy)
    assert polyline_length(lay) == pytest.approx(board.cable.length_m, abs=1e-6)
    np.testing.assert_allclose(lay[1 : len(full) // 2], full[1 : len(full) // 2])


@pytest.mark.slow  # builds and settles two scenes
def test_the_simulated_cable_starts_where_the_given_lay_puts_it() -> None:
    board = load_board("tier1_clip")
    lay = random_cable_lay(board, 3)
    with SimBackend(board, seed=0, lay_xy_m=lay) as given, SimBackend(board, seed=0) as seeded:
        on_lay = given.cable_xyz()
        own = seeded.cable_xyz()
    assert _median_gap_m(on_lay, lay) < 0.005
    # The seeded lay is somewhere else: the test tells the two apart.
    assert _median_gap_m(own, lay) > 0.02
