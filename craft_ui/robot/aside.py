"""Moving an open arm out of the overhead camera's view before a look.

The follower's look for a clip grasp (the paper's IV-B.2 (c)) searches the image from the
plan's predicted grasp P̃_l. Right after G_F's release at M the follower's own arm stands
over the span between M and F1, where P̃_l lies, so the look sees no cable there and the
plan's grasp, made before the release moved the cable, closes on nothing. An arm moved
aside uncovers the board where it stood; the look is taken again from there, and the arm
comes back before the grasp: the plan's moves after it start from where the plan left the
arm (the simulator's yaw and joint-branch choices depend on where an arm starts; an arm
left aside changed a tier-1 rehearsal's grasp and its leader later dropped the cable).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from craft_ui.board import Board
from craft_ui.planner.plan import Pose, Step

ASIDE_ROBOT_M: tuple[tuple[float, float], ...] = ((0.0, 0.15), (0.0, 0.10), (-0.12, 0.0))
"""Where an arm goes to clear the camera's view, from where it is (robot frame, metres):
out to its own side (+y for the left arm, −y for the right), less far, or back toward the
robot's body; the first that stays in the workspace box."""


def aside_moves(board: Board, step: Step, tcp: Pose) -> tuple[Step, Step] | None:
    """A move of ``step``'s arm, open at ``tcp`` (board frame), out of the camera's view at
    the same height and yaw (:data:`ASIDE_ROBOT_M`), and the move back to ``tcp``; None
    where none stays in the workspace. Both carry ``step``'s index, item and primitive, as
    the moves they make way for."""
    side = 1.0 if step.arm == "left" else -1.0
    here_robot = board.placement.robot_from_board(np.array(tcp.xyz))
    for dx, dy in ASIDE_ROBOT_M:
        there_robot = here_robot + np.array([dx, side * dy, 0.0])
        there = board.placement.board_from_robot(there_robot)
        if board.in_reach(there):
            away = dataclasses.replace(
                step,
                phase="aside",
                action="move",
                pose=Pose(float(there[0]), float(there[1]), tcp.z_m, tcp.yaw_rad),
                completes_item=False,
                hold_turn_rad=None,
                hold_turn_at_m=None,
                hold_poses=None,
                from_end_m=None,
            )
            return away, dataclasses.replace(away, pose=tcp)
    return None
