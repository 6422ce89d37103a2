"""The MOTORCYCLE-1.0-like baseline: one leader, constant low height, signed sides, no
lift, no overshoot, no hand swap; the follower only holds slack near F0 at the start."""

from __future__ import annotations

import math

import numpy as np
import pytest

from craft_ui.board import parse_route
from craft_ui.geometry import winding_angle
from craft_ui.planner import PlannerParams, build_baseline_plan, default_cable_lay
from tests.boards import make_board

P = PlannerParams()


def test_baseline_slides_around_on_the_signed_side() -> None:
    board = make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (10, 20), None),
            (2, "peg", (22, 20), None),
            (3, "u_clip", (22, 30), 0.0),
            (4, "peg", (12, 12), None),
        ]
    )
    # A sharp turn at F2 and a 360° loop would make CRAFT swap hands; the baseline never does.
    route = parse_route("0, +1, -2, 3, +4", board.fixtures)
    plan = build_baseline_plan(board, route, default_cable_lay(board))
    assert plan.planner == "baseline"
    assert {s.primitive for s in plan.steps} == {"initial", "baseline"}
    routing = [s for s in plan.steps if s.primitive == "baseline" and s.action == "slide"]
    # One leader, at one constant low height below every fixture's top.
    assert len({s.arm for s in routing}) == 1
    assert len({s.pose.z_m for s in routing}) == 1
    assert 0.0 < routing[0].pose.z_m < 0.022
    # The follower works only at the start: grip near F0, then let go after F1.
    follower = [s for s in plan.steps if s.arm != routing[0].arm]
    assert {s.item for s in follower} == {1} and {s.primitive for s in follower} == {"initial"}
    assert [s.action for s in follower if s.action != "move"] == ["grip", "release"]
    # Around F2 ('-'): counter-clockwise, at twice the peg's radius, whatever CRAFT's μ.
    P2 = board.xy_of(2)
    around = np.array([[s.pose.x_m, s.pose.y_m] for s in routing if s.item == 2])
    assert np.linalg.norm(around - P2, axis=1) == pytest.approx(2.0 * 0.010)
    other = build_baseline_plan(board, route, default_cable_lay(board), P.with_(mu=4.0))
    assert other.steps == plan.steps
    turn = math.radians(plan.difficulty.turning_per_item_deg[2])
    assert winding_angle(around, P2) == pytest.approx(turn)
    # F1 ('+', straight on) is passed on its left, i.e. clockwise side.
    at1 = [s for s in routing if s.item == 1]
    assert len(at1) == 1 and at1[0].pose.y_m > board.xy_of(1)[1]
    # Through the U-clip along its slot axis.
    at3 = [s for s in routing if s.item == 3]
    assert [s.pose.y_m for s in at3] == pytest.approx([board.xy_of(3)[1]] * 2)
    assert all(math.isclose(s.pose.yaw_rad, 0.0, abs_tol=1e-12) for s in at3)
