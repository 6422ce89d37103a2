"""The follower's grasp refined from an overhead image keeps the half turn of the jaws the
plan chose: the image gives the cable's direction only modulo π."""

from __future__ import annotations

import math

import pytest

from craft_ui.annotate import render_overhead
from craft_ui.board import load_board
from craft_ui.planner.plan import Action, Pose, Step
from craft_ui.robot.runner import overhead_grasp_refiner


@pytest.mark.parametrize("turns", [-1.0, -0.5, 0.0, 0.5, 1.0, 1.5])
def test_the_refined_yaw_stays_on_the_planned_branch(turns: float) -> None:
    board = load_board(None)
    r = render_overhead(board)
    line = r.truth.centreline_board_m
    k = len(line) // 2
    tangent = line[k + 1] - line[k - 1]
    cable_yaw = math.atan2(tangent[1], tangent[0])
    # The plan's yaw: 4° off the cable, on the branch ``turns`` whole/half turns round.
    planned = cable_yaw + math.radians(4.0) + turns * 2.0 * math.pi
    x, y = (float(v) for v in line[k])
    phases: list[tuple[Action, float]] = [("move", 0.05), ("move", 0.02), ("grip", 0.02)]
    steps = [
        Step(i, "right", "follow", "bimanual", 3, 3, "Gt3", act, Pose(x, y, z, planned), 0.1)
        for i, (act, z) in enumerate(phases)
    ]
    out = list(overhead_grasp_refiner(board, lambda: (r.image_rgb, r.truth.camera))(steps))
    for s in out:
        # Onto the imaged cable's direction (a few degrees), not half a turn away.
        assert abs(s.pose.yaw_rad - planned) < math.radians(10.0)
        assert abs(math.remainder(s.pose.yaw_rad - cable_yaw, math.pi)) < math.radians(3.0)
