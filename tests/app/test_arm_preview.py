"""The arms' IK along a plan: each step moves only its own arm, onto the target."""

from __future__ import annotations

import numpy as np
import pytest

from craft_ui.app.arm_preview import REACH_TOL_M, arm_trajectory
from craft_ui.board import Board
from craft_ui.planner import Plan, Pose, Step, difficulty

yk = pytest.importorskip("craft_ui.robot.yumi_kinematics")


def _plan(board: Board, targets: list[tuple[str, tuple[float, float, float]]]) -> Plan:
    route = board.route()
    steps = tuple(
        Step(k, arm, "lead", "unimanual", 1, 1, "G1", "move", Pose(*xyz, 0.3), 0.1)  # type: ignore[arg-type]
        for k, (arm, xyz) in enumerate(targets)
    )
    return Plan(str(route), "craft", steps, difficulty(board, route))


def test_each_step_moves_its_arm_onto_the_target_and_the_other_holds(board: Board) -> None:
    targets = [
        ("right", (0.12, 0.10, 0.05)),
        ("left", (0.20, 0.40, 0.05)),
        ("right", (0.15, 0.15, 0.03)),
    ]
    tr = arm_trajectory(board, _plan(board, targets))
    assert len(tr.poses) == 3 and tr.unreached == ()
    for pose, (arm, xyz) in zip(tr.poses, targets, strict=True):
        q = pose.q_right_rad if arm == "right" else pose.q_left_rad
        T = yk.fk(arm, q)
        assert np.linalg.norm(T[:3, 3] - board.placement.robot_from_board(xyz)) <= REACH_TOL_M
        assert T[2, 2] < -0.99  # tool pointing down
    assert tr.poses[1].q_right_rad == tr.poses[0].q_right_rad
    assert tr.poses[2].q_left_rad == tr.poses[1].q_left_rad


def test_target_out_of_reach_is_flagged(board: Board) -> None:
    far = ("right", (2.0, -3.0, 0.05))
    tr = arm_trajectory(board, _plan(board, [far]))
    assert tr.unreached == (0,) and tr.poses[0].position_error_m > 0.5


def test_the_preview_solves_with_the_ik_of_the_backend_that_will_run(board: Board) -> None:
    pytest.importorskip("mujoco")
    from craft_ui.app.arm_preview import preview_solver
    from craft_ui.robot.sim.ik import MinkToolDownSolver

    assert isinstance(preview_solver("sim"), MinkToolDownSolver)
    assert isinstance(preview_solver("real"), yk.NumpyToolDownSolver)
    assert isinstance(preview_solver("none"), yk.NumpyToolDownSolver)
    targets = [("right", (0.12, 0.10, 0.05)), ("left", (0.20, 0.40, 0.05))]
    tr = arm_trajectory(board, _plan(board, targets), "sim")
    assert tr.unreached == ()
    for pose, (arm, xyz) in zip(tr.poses, targets, strict=True):
        q = pose.q_right_rad if arm == "right" else pose.q_left_rad
        T = yk.fk(arm, q)  # the same chain: the TCP lands on the target either way
        assert np.linalg.norm(T[:3, 3] - board.placement.robot_from_board(xyz)) <= REACH_TOL_M
