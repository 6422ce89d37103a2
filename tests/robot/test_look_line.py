"""The look line of a follower's grasp (craft_ui.robot.look_line): where the CRAFT plan
puts it, the points a look may take instead of P̃_l, and the grasp steps taking what it saw."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from craft_ui.board import load_board
from craft_ui.geometry import Grasp
from craft_ui.planner import build_plan_for_board
from craft_ui.planner.plan import Pose, Step
from craft_ui.robot.look_line import (
    LINE_TAU_RANGE,
    grasp_steps,
    line_candidates,
    line_height_m,
)


@pytest.mark.parametrize("name", ["tier1_clip", "tier2_zigzag", "tier4_long"])
def test_every_run_time_follower_grasp_carries_eq_7s_line_through_its_point(name: str) -> None:
    board = load_board(name)
    plan = build_plan_for_board(board, board.route(None))
    grasps = [s for s in plan.steps if s.phase == "Gt3"]
    assert any(s.look_line_m is not None for s in grasps)
    for s in grasps:
        if s.item == 1 and s.primitive == "bimanual":
            # F1's clip: G_F has just let the cable drop at M, P_i of the line.
            assert s.look_line_m is None
            continue
        assert s.look_line_m is not None
        a, b = (np.array(p) for p in s.look_line_m)
        ab = b[:2] - a[:2]
        t = float((np.array([s.pose.x_m, s.pose.y_m]) - a[:2]) @ ab / (ab @ ab))
        # On the line (the selector's point is its foot within a cable width) at eq. 7's τ.
        foot = a[:2] + t * ab
        assert math.dist(foot, (s.pose.x_m, s.pose.y_m)) < 0.01
        if s.action != "move" or s.pose.z_m < 0.05:
            assert s.pose.z_m == pytest.approx(line_height_m(s, (s.pose.x_m, s.pose.y_m)))
    assert Step.from_json(grasps[0].to_json()).look_line_m == grasps[0].look_line_m


def _grasp(
    line: tuple[tuple[float, float, float], tuple[float, float, float]], tau: float
) -> list[Step]:
    (ax, ay, az), (bx, by, bz) = line
    x, y, z = ax + tau * (bx - ax), ay + tau * (by - ay), az + tau * (bz - az)
    poses = [Pose(x, y, 0.05, 0.3), Pose(x, y, z, 0.3), Pose(x, y, z, 0.3)]
    return [
        Step(k, "left", "follow", "bimanual", 2, 2, "Gt3", a, p, 0.1, look_line_m=line)
        for k, (a, p) in enumerate(zip(("move", "move", "grip"), poses, strict=True))
    ]


def test_the_line_is_tried_nearest_the_planned_tau_first_within_its_range() -> None:
    line = ((0.0, 0.0, 0.0), (0.1, 0.0, 0.03))
    taus = [c.tau for c in line_candidates(_grasp(line, 0.6))]
    assert taus[0] == pytest.approx(0.55) or taus[0] == pytest.approx(0.65)
    assert all(abs(t - 0.6) > 0.02 for t in taus)
    assert min(taus) == pytest.approx(LINE_TAU_RANGE[0]) and max(taus) == pytest.approx(
        LINE_TAU_RANGE[1]
    )
    gaps = [abs(t - 0.6) for t in taus]
    assert gaps == sorted(gaps)
    assert (
        line_candidates([dataclasses.replace(s, look_line_m=None) for s in _grasp(line, 0.6)]) == []
    )


def test_a_grasp_taken_elsewhere_on_the_line_goes_to_the_lines_height_there() -> None:
    line = ((0.0, 0.0, 0.0), (0.1, 0.0, 0.03))
    steps = _grasp(line, 0.6)
    g = Grasp((0.03, 0.001), -0.3 + math.pi)  # the cable's direction, modulo π
    out = grasp_steps(steps, g, z_m=line_height_m(steps[0], g.xy_board_m))
    assert [s.pose.z_m for s in out] == pytest.approx([0.05, 0.009, 0.009])
    assert all((s.pose.x_m, s.pose.y_m) == (0.03, 0.001) for s in out)
    # The half turn each step's plan chose (near 0.3 rad), not the image's π − 0.3.
    assert all(s.pose.yaw_rad == pytest.approx(-0.3) for s in out)
    assert [s.pose.z_m for s in grasp_steps(steps, g)] == [s.pose.z_m for s in steps]
