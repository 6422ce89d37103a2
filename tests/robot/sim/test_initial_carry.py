"""G_F's initial pinch and its carry to M when F1 is close to F0 (a board drawn with
``python -m craft_ui.bench.boards --tier 3 --seed 3106``: F1 9 cm from F0, its exit
facing F1)."""

from __future__ import annotations

import numpy as np
import pytest

from craft_ui.board import Arrangement, Board, CableSpec, Fixture, FixtureType, Grid
from craft_ui.planner import build_plan_for_board
from craft_ui.robot.sim import SimBackend
from craft_ui.robot.sim.scene import PINCH_TOLERANCE_M, pinch_vertex


def _straight_cable(segment_m: float = 0.02, n: int = 20) -> np.ndarray:
    x = segment_m * np.arange(n)
    return np.stack([x, np.zeros(n), np.full(n, 0.0025)], axis=1)


def test_a_pinch_holds_the_vertex_at_or_past_the_jaws_not_the_nearest() -> None:
    cable = _straight_cable()
    # Jaws at 45 mm: the nearest vertex is at 40 mm, 5 mm of G_F's cable short.
    assert pinch_vertex(cable, np.array([0.045, 0.003, 0.003])) == 3
    assert pinch_vertex(cable, np.array([0.06, 0.0, 0.003])) == 3
    assert pinch_vertex(cable, np.array([0.06 + 0.5 * PINCH_TOLERANCE_M, 0.0, 0.003])) == 3
    assert pinch_vertex(cable, np.array([0.035, -0.002, 0.003])) == 2
    assert pinch_vertex(cable, np.array([10.0, 0.0, 0.0])) == len(cable) - 1


def _close_f1_board() -> Board:
    return Board(
        name="close-f1",
        grid=Grid(30, 40, 0.0125),
        cable=CableSpec(length_m=2.1, radius_m=0.0025),
        fixtures=Arrangement(
            (
                Fixture(0, FixtureType.CONNECTOR, (8, 1), 135.0),
                Fixture(1, FixtureType.U_CLIP, (4, 7), 75.0),
                Fixture(2, FixtureType.U_CLIP, (16, 11), 75.0),
            )
        ),
        routes={"default": "0, 1, 2"},
    )


@pytest.mark.slow
def test_g_f_keeps_the_cable_in_its_carry_to_m_with_f1_close_to_f0() -> None:
    board = _close_f1_board()
    b = SimBackend(board, seed=0)
    b.connect()
    try:
        plan = build_plan_for_board(
            board, board.route(None), initial_cable=b.cable_xyz()[:, :2], planner="craft"
        )
        # Through G_F's release at M: the carry, then the leader's slide over F1.
        last = next(
            s.index
            for s in plan.steps
            if s.primitive == "initial" and s.role == "follow" and s.action == "release"
        )
        for step in plan.steps[: last + 1]:
            res = b.execute(step)
            assert res.ok, res.failure
    finally:
        b.close()
