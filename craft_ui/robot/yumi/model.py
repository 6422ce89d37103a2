"""The ABB YuMi (IRB 14000) as one table: kinematic chain, arm bases, joint and speed limits,
the TCP, the poses it parks in, and the tool-down orientation every solver aims for.

The joint frames, axes and limits are those of the public URDF (OrebroUniversity/yumi,
BSD-2-Clause; tabulated in notes/mujoco.md §2.3). The simulator's MJCF
(:mod:`craft_ui.robot.sim.yumi`) is generated from this table and solved by mink
(:mod:`craft_ui.robot.sim.ik`); the pure-numpy solver (:mod:`craft_ui.robot.yumi_kinematics`)
that the real backend and the GUI preview use chains the same transforms.

Frames:

- **robot frame**: ABB's base frame on the mounting surface (x forward, z up); the URDF's
  ``yumi_base_link`` sits :data:`BASE_LINK_Z_M` above it.
- **gripper base**: :data:`FLANGE_TO_GRIPPER` from the last joint's flange.
- **TCP**: :data:`TCP_OFFSET_M` out along the gripper base's z axis (between the
  fingertips); its z axis points out of the tool and **its x axis lies along the cable the
  jaws hold**. A tool-down TCP with cable yaw ψ therefore has the rotation
  :func:`tool_down_rotation` (columns x = (cos ψ, sin ψ, 0), y = (sin ψ, −cos ψ, 0),
  z = (0, 0, −1)). Where the cable lies in the gripper is the gripper's: the simulator's
  caging gripper runs its tunnel along the gripper base's x, so its TCP is the gripper base
  moved out (:data:`R_GRIPPER_TCP_CAGE`); the YuMi's own fingers close along the gripper
  base's x, so the cable lies along its y and the real arm's TCP is the gripper base turned a
  quarter turn about z (:data:`R_GRIPPER_TCP_FINGERS`).

Joint vectors are always in ABB's **physical order** (1, 2, 7, 3, 4, 5, 6), radians: the
7th axis (RAPID's external axis ``eax_a``) sits between joints 2 and 3.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from craft_ui.planner.plan import Arm

Array = npt.NDArray[np.float64]

JOINT_NUMBERS: tuple[str, ...] = ("1", "2", "7", "3", "4", "5", "6")
"""ABB's joint numbers in the order they appear along the chain (physical order)."""


@dataclasses.dataclass(frozen=True)
class Origin:
    """A URDF joint origin: translation (m) and fixed-axis roll-pitch-yaw (rad) in the parent."""

    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]


_HALF_PI = math.pi / 2

CHAIN: tuple[Origin, ...] = (
    Origin((0.03, 0.0, 0.1), (_HALF_PI, 0.0, 0.0)),  # joint 2
    Origin((-0.03, 0.17283, 0.0), (-_HALF_PI, 0.0, 0.0)),  # joint 7
    Origin((-0.04188, 0.0, 0.07873), (_HALF_PI, -_HALF_PI, 0.0)),  # joint 3
    Origin((0.0405, 0.16461, 0.0), (-_HALF_PI, 0.0, 0.0)),  # joint 4
    Origin((-0.027, 0.0, 0.10039), (_HALF_PI, 0.0, 0.0)),  # joint 5
    Origin((0.027, 0.029, 0.0), (-_HALF_PI, 0.0, 0.0)),  # joint 6
)
"""Each joint's origin in its parent link after joint 1, physical order; every axis is local z."""

ARM_BASE: dict[Arm, Origin] = {
    "right": Origin((0.05355, -0.07250, 0.41492), (-0.9795, -0.5682, -2.3155)),
    "left": Origin((0.05355, 0.07250, 0.41492), (0.9781, -0.5716, 2.3180)),
}
"""Joint 1's origin of each arm in ``yumi_base_link``."""

BASE_LINK_Z_M = 0.1
"""Height of the URDF's ``yumi_base_link`` above the robot frame's origin."""

FLANGE_TO_GRIPPER = Origin((0.0, 0.0, 0.007), (0.0, 0.0, math.pi))
"""The gripper base in the last joint's frame."""

TCP_OFFSET_M = 0.13
"""TCP distance from the gripper base along its z axis (the fingertips are at 0.136 m)."""

R_GRIPPER_TCP_CAGE: Array = np.eye(3)
"""TCP axes in the gripper base of the simulator's caging gripper (its tunnel is along x)."""

R_GRIPPER_TCP_FINGERS: Array = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
"""TCP axes in the gripper base of the YuMi's fingers, which close along the base's x: the
cable lies along the base's y, the TCP's x (an exact quarter turn about z)."""

JOINT_LOWER_RAD: Array = np.array([-2.9409, -2.5045, -2.9409, -2.1555, -5.0615, -1.5359, -3.9968])
JOINT_UPPER_RAD: Array = np.array([2.9409, 0.7592, 2.9409, 1.3963, 5.0615, 2.4086, 3.9968])
JOINT_VMAX_RAD_S: Array = np.array([3.1416, 3.1416, 3.1416, 3.1416, 6.9813, 6.9813, 6.9813])
"""Joint limits and maximum joint speeds from the URDF, physical order."""

HOME_RAD: dict[Arm, Array] = {
    # ABB's calibration pose [0, -130, 30, 0, 40, 0, ∓135]° given in j1…j7 order, stored physical.
    "right": np.radians([0.0, -130.0, -135.0, 30.0, 0.0, 40.0, 0.0]),
    "left": np.radians([0.0, -130.0, 135.0, 30.0, 0.0, 40.0, 0.0]),
}
"""The calibration (home) pose per arm, physical order."""

READY_RAD: dict[Arm, Array] = {
    # Tool down 0.12 m over the board's middle, elbow out; the left arm mirrors the right
    # (j1, j7, j4, j6 change sign). The numpy IK's posture bias and its default seed.
    "right": np.radians([75.0, -61.0, -102.0, 20.0, 45.0, -46.0, -22.0]),
    "left": np.radians([-75.0, -61.0, 102.0, 20.0, -45.0, -46.0, 22.0]),
}


def tool_down_rotation(yaw_rad: float) -> Array:
    """The TCP orientation (3×3, in the frame the yaw is measured in) pointing down with the
    cable (the TCP's x axis) at ``yaw_rad``: ``Rz(yaw) · Rx(π)``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


def tool_yaw_rad(R_tcp: Array) -> float:
    """The yaw of a TCP's cable axis (its x axis) projected on the horizontal plane."""
    return math.atan2(float(R_tcp[1, 0]), float(R_tcp[0, 0]))


def tool_down_target(xyz_m: npt.ArrayLike, yaw_rad: float) -> Array:
    """``T_frame_tcp`` (4×4) for a tool-down TCP at ``xyz_m`` with cable yaw ``yaw_rad``."""
    T = np.eye(4)
    T[:3, :3] = tool_down_rotation(yaw_rad)
    T[:3, 3] = np.asarray(xyz_m, dtype=float)[:3]
    return T


@dataclasses.dataclass(frozen=True)
class IkResult:
    """The outcome of an IK solve, whichever solver ran.

    Attributes:
        q_rad: (7,) joint angles found, physical order, within the joint limits.
        ok: position and orientation errors are within the solver's tolerances.
        position_error_m: remaining TCP position error, metres.
        rotation_error_rad: remaining TCP orientation error, radians.
        iterations: solver iterations used.
        solver: which produced it: ``"mink"`` or ``"dls"`` (the simulator's mink IK and its
            fallback step), ``"numpy"`` (:mod:`craft_ui.robot.yumi_kinematics`).
    """

    q_rad: Array
    ok: bool
    position_error_m: float
    rotation_error_rad: float
    iterations: int
    solver: str


@runtime_checkable
class ToolDownSolver(Protocol):
    """An IK of both arms for tool-down targets in the robot frame: what the GUI's arm
    preview needs, answered by the solver of the backend that will run."""

    def solve_tool_down(
        self, arm: Arm, xyz_robot_m: npt.ArrayLike, yaw_robot_rad: float, q_seed_rad: Array
    ) -> IkResult:
        """Joint angles putting ``arm``'s TCP at ``xyz_robot_m``, pointing down with its cable
        axis at ``yaw_robot_rad``, starting from ``q_seed_rad``."""
        ...
