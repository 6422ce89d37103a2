"""Joint angles of both arms along a plan, for posing the YuMi on the preview's timeline.

Each step moves its own arm to the step's target (tool pointing down, the step's yaw),
solved by the IK of the backend that will run it (:func:`preview_solver`: the simulator's
mink IK for a simulated run, the numpy IK the real backend plans with otherwise), seeded
from that arm's previous solution; the other arm holds still. A step whose target the IK cannot reach is flagged, so the operator sees
reach problems before running anything.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable

import numpy as np

from craft_ui.board import Board
from craft_ui.planner import Plan
from craft_ui.robot.yumi.model import READY_RAD, ToolDownSolver

REACH_TOL_M = 0.002
"""A target counts as reached when the IK's TCP is within this distance of it."""


@dataclasses.dataclass(frozen=True)
class ArmPose:
    """Both arms' joints (physical order, radians) after one step, and how well the step's
    arm reached its target."""

    q_left_rad: tuple[float, ...]
    q_right_rad: tuple[float, ...]
    reached: bool
    position_error_m: float


@dataclasses.dataclass(frozen=True, eq=False)
class ArmTrajectory:
    """One :class:`ArmPose` per plan step, for the plan it was computed for."""

    plan: Plan
    poses: tuple[ArmPose, ...]

    @property
    def unreached(self) -> tuple[int, ...]:
        """Indices of the steps whose target is out of reach."""
        return tuple(k for k, p in enumerate(self.poses) if not p.reached)


def preview_solver(backend: str) -> ToolDownSolver:
    """The IK that the backend named ``backend`` (``sim``, ``real`` or ``none``) moves with:
    the simulator's for ``sim``, the numpy one (the real backend's) otherwise."""
    if backend == "sim":
        from craft_ui.robot.sim.ik import MinkToolDownSolver

        return MinkToolDownSolver()
    from craft_ui.robot.yumi_kinematics import NumpyToolDownSolver

    return NumpyToolDownSolver()


def arm_trajectory(board: Board, plan: Plan, backend: str = "real") -> ArmTrajectory:
    """Solve the IK of every step in order (about 3 ms a step, longer where it retries)."""
    return ArmTrajectory(plan, arm_poses(board, plan, backend))


def arm_poses(board: Board, plan: Plan, backend: str = "real") -> tuple[ArmPose, ...]:
    """The poses of :func:`arm_trajectory` (a plain, picklable result, so the work can run
    in another process), solved by :func:`preview_solver` of ``backend``."""
    solver = preview_solver(backend)
    q: dict[str, np.ndarray] = {arm: READY_RAD[arm].copy() for arm in ("left", "right")}
    yaw0 = math.radians(board.placement.yaw_deg)
    poses: list[ArmPose] = []
    for s in plan.steps:
        xyz = board.placement.robot_from_board(s.pose.xyz)
        r = solver.solve_tool_down(s.arm, xyz, s.pose.yaw_rad + yaw0, q[s.arm])
        q[s.arm] = np.asarray(r.q_rad, float)
        reached = bool(r.position_error_m <= REACH_TOL_M)
        poses.append(
            ArmPose(
                tuple(float(v) for v in q["left"]),
                tuple(float(v) for v in q["right"]),
                reached,
                float(r.position_error_m),
            )
        )
    return tuple(poses)


def preview_arms(backend: str) -> Callable[[Board, Plan], tuple[ArmPose, ...]]:
    """:func:`arm_poses` for ``backend``, picklable (it runs in a worker process)."""
    return functools.partial(arm_poses, backend=backend)
