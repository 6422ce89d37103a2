"""An MJCF model of the ABB YuMi (IRB 14000) built from its public kinematics.

The joint frames, axes and limits are those of the OrebroUniversity/yumi URDF (BSD-2-Clause)
as tabulated in notes/mujoco.md §2.3; no meshes are used: every link is a capsule from its
origin to the next joint origin, the torso is two boxes, and the grippers are box fingers.
The arm geometry is visual only (it collides with nothing); the cable is handled by the
caging gripper bodies of :mod:`craft_ui.robot.sim.gripper`, which follow the arm's TCP.

Frames: the robot frame is ABB's base frame at the robot's foot (x forward, z up); the
URDF's ``yumi_base_link`` sits 0.1 m above it. Each arm has a TCP site ``tcp_<arm>`` 0.13 m
out of the gripper flange, its z axis pointing out of the tool and its x axis along the
tunnel of the caging gripper (the cable direction).

Joint order everywhere is ABB's physical order along the chain: 1, 2, 7, 3, 4, 5, 6.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from craft_ui.planner.plan import Arm

ARM_SUFFIX: dict[Arm, str] = {"right": "r", "left": "l"}

JOINT_NAMES_PHYSICAL: tuple[str, ...] = ("1", "2", "7", "3", "4", "5", "6")
"""ABB joint numbers in the order they appear along the chain."""

# Joint origin (xyz, rpy) of each joint in its parent link, in physical chain order.
_CHAIN: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = (
    ((0.03, 0.0, 0.1), (math.pi / 2, 0.0, 0.0)),  # joint 2
    ((-0.03, 0.17283, 0.0), (-math.pi / 2, 0.0, 0.0)),  # joint 7
    ((-0.04188, 0.0, 0.07873), (math.pi / 2, -math.pi / 2, 0.0)),  # joint 3
    ((0.0405, 0.16461, 0.0), (-math.pi / 2, 0.0, 0.0)),  # joint 4
    ((-0.027, 0.0, 0.10039), (math.pi / 2, 0.0, 0.0)),  # joint 5
    ((0.027, 0.029, 0.0), (-math.pi / 2, 0.0, 0.0)),  # joint 6
)

_ARM_BASE: dict[Arm, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "right": ((0.05355, -0.07250, 0.41492), (-0.9795, -0.5682, -2.3155)),
    "left": ((0.05355, 0.07250, 0.41492), (0.9781, -0.5716, 2.3180)),
}

BASE_LINK_Z_M = 0.1
"""Height of the URDF's ``yumi_base_link`` (and ``yumi_body``) above the robot's foot."""

FLANGE_TO_GRIPPER = ((0.0, 0.0, 0.007), (0.0, 0.0, math.pi))
TCP_OFFSET_M = 0.13
"""TCP distance from the gripper base along its z axis (the fingertips are at 0.136 m)."""

JOINT_LIMITS_RAD: tuple[tuple[float, float], ...] = (
    (-2.9409, 2.9409),  # 1
    (-2.5045, 0.7592),  # 2
    (-2.9409, 2.9409),  # 7
    (-2.1555, 1.3963),  # 3
    (-5.0615, 5.0615),  # 4
    (-1.5359, 2.4086),  # 5
    (-3.9968, 3.9968),  # 6
)
"""Lower and upper limit of each joint, physical order."""

JOINT_VELOCITY_LIMITS_RAD_S: tuple[float, ...] = (
    3.1416,
    3.1416,
    3.1416,
    3.1416,
    6.9813,
    6.9813,
    6.9813,
)
"""Velocity limit of each joint, physical order."""

SERVO_KP = 3000.0
"""Position gain of every arm joint's servo, N·m/rad."""

SERVO_KV = 120.0
"""Damping gain of every arm joint's servo, N·m·s/rad."""

_HOME_BY_ABB_NUMBER_DEG = (0.0, -130.0, 30.0, 0.0, 40.0, 0.0)  # joints 1..6; joint 7 = ∓135


def abb_home_rad(arm: Arm) -> tuple[float, ...]:
    """ABB's calibration home pose ([0, -130, 30, 0, 40, 0, ∓135]° for joints 1…7) in physical
    order."""
    j1, j2, j3, j4, j5, j6 = _HOME_BY_ABB_NUMBER_DEG
    j7 = -135.0 if arm == "right" else 135.0
    return tuple(math.radians(v) for v in (j1, j2, j7, j3, j4, j5, j6))


def quat_wxyz_from_rpy(rpy: tuple[float, float, float]) -> npt.NDArray[np.float64]:
    """URDF roll-pitch-yaw (fixed axes x, y, z) as a MuJoCo quaternion (w, x, y, z)."""
    x, y, z, w = Rotation.from_euler("xyz", rpy).as_quat()
    return np.array([w, x, y, z])


def _fmt(v: npt.ArrayLike) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.asarray(v, dtype=float).ravel())


@dataclasses.dataclass(frozen=True)
class YumiMjcf:
    """MJCF fragments of the robot, to be spliced into a ``<mujoco>`` document.

    Attributes:
        worldbody: the robot body tree (goes inside ``<worldbody>``).
        actuator: position servos of the arm joints (inside ``<actuator>``).
        arms: the arms included.
    """

    worldbody: str
    actuator: str
    arms: tuple[Arm, ...]


def joint_name(arm: Arm, k: int) -> str:
    """MJCF name of the k-th joint (physical order, 0-based) of an arm."""
    return f"yumi_joint_{JOINT_NAMES_PHYSICAL[k]}_{ARM_SUFFIX[arm]}"


def tcp_site_name(arm: Arm) -> str:
    """MJCF name of an arm's TCP site."""
    return f"tcp_{ARM_SUFFIX[arm]}"


def yumi_mjcf(
    *,
    base_pos: npt.ArrayLike = (0.0, 0.0, 0.0),
    base_yaw_rad: float = 0.0,
    arms: tuple[Arm, ...] = ("right", "left"),
    kp: float = SERVO_KP,
    kv: float = SERVO_KV,
    prefix_torso: bool = True,
) -> YumiMjcf:
    """Build the robot's MJCF.

    Args:
        base_pos: the robot's foot in the MJCF world frame, metres.
        base_yaw_rad: the robot's yaw in the world frame.
        arms: which arms to include (an IK model holds a single arm).
        kp, kv: position servo gains of every arm joint (N·m/rad, N·m·s/rad).
        prefix_torso: include the torso geometry (visual).
    """
    c, s = math.cos(base_yaw_rad / 2.0), math.sin(base_yaw_rad / 2.0)
    pos = np.asarray(base_pos, dtype=float)
    out = [f'<body name="yumi_base" pos="{_fmt(pos)}" quat="{_fmt([c, 0.0, 0.0, s])}">']
    out.append(f'<body name="yumi_body" pos="0 0 {BASE_LINK_Z_M}">')
    if prefix_torso:
        out.append(
            '<geom name="yumi_torso" type="box" size="0.09 0.16 0.05" pos="-0.05 0 -0.05" '
            'contype="0" conaffinity="0" group="1" rgba="0.85 0.85 0.85 1"/>'
        )
        out.append(
            '<geom name="yumi_chest" type="box" size="0.08 0.12 0.17" pos="-0.06 0 0.17" '
            'contype="0" conaffinity="0" group="1" rgba="0.85 0.85 0.85 1"/>'
        )
    actuators: list[str] = []
    for arm in arms:
        sfx = ARM_SUFFIX[arm]
        xyz, rpy = _ARM_BASE[arm]
        depth = 0
        # Next joint origins, so each link's capsule runs from its origin to the next joint.
        next_origins = [o for o, _ in _CHAIN] + [(0.0, 0.0, FLANGE_TO_GRIPPER[0][2])]
        body_xyz, body_rpy = xyz, rpy
        for k in range(7):
            name = joint_name(arm, k)
            out.append(
                f'<body name="yumi_link_{k + 1}_{sfx}" pos="{_fmt(body_xyz)}" '
                f'quat="{_fmt(quat_wxyz_from_rpy(body_rpy))}" gravcomp="1">'
            )
            depth += 1
            lo, hi = JOINT_LIMITS_RAD[k]
            out.append(
                f'<inertial pos="0 0 0" mass="0.5" diaginertia="0.002 0.002 0.002"/>'
                f'<joint name="{name}" type="hinge" axis="0 0 1" range="{lo} {hi}" '
                f'limited="true" damping="1" armature="0.05"/>'
            )
            tip = np.asarray(next_origins[k], dtype=float)
            radius = 0.045 if k < 4 else 0.035
            if float(np.linalg.norm(tip)) > 1e-6:
                out.append(
                    f'<geom type="capsule" fromto="0 0 0 {_fmt(tip)}" size="{radius}" '
                    f'contype="0" conaffinity="0" group="1" rgba="0.92 0.92 0.92 1" mass="0"/>'
                )
            actuators.append(
                f'<position name="act_{name}" joint="{name}" kp="{kp}" kv="{kv}" '
                f'ctrlrange="{lo} {hi}" ctrllimited="true"/>'
            )
            if k < 6:
                body_xyz, body_rpy = _CHAIN[k]
        # Gripper base and TCP.
        gxyz, grpy = FLANGE_TO_GRIPPER
        out.append(
            f'<body name="yumi_gripper_{sfx}" pos="{_fmt(gxyz)}" '
            f'quat="{_fmt(quat_wxyz_from_rpy(grpy))}" gravcomp="1">'
        )
        out.append(
            '<inertial pos="0 0 0.04" mass="0.2" diaginertia="0.0005 0.0005 0.0005"/>'
            '<geom type="cylinder" size="0.03 0.035" pos="0 0 0.035" contype="0" '
            'conaffinity="0" group="1" rgba="0.3 0.3 0.35 1" mass="0"/>'
            '<geom type="box" size="0.008 0.004 0.025" pos="0 0.012 0.095" contype="0" '
            'conaffinity="0" group="1" rgba="0.25 0.25 0.25 1" mass="0"/>'
            '<geom type="box" size="0.008 0.004 0.025" pos="0 -0.012 0.095" contype="0" '
            'conaffinity="0" group="1" rgba="0.25 0.25 0.25 1" mass="0"/>'
        )
        # TCP frame: z out of the tool; x is the caging tunnel's axis.
        out.append(f'<site name="{tcp_site_name(arm)}" pos="0 0 {TCP_OFFSET_M}" size="0.004"/>')
        out.append("</body>")
        out.append("</body>" * depth)
    out.append("</body></body>")
    return YumiMjcf(worldbody="\n".join(out), actuator="\n".join(actuators), arms=arms)


def robot_only_xml(
    arm: Arm, *, base_pos: npt.ArrayLike = (0.0, 0.0, 0.0), base_yaw_rad: float = 0.0
) -> str:
    """A self-contained MJCF with only one arm (for IK, which must not see the cable)."""
    frag = yumi_mjcf(base_pos=base_pos, base_yaw_rad=base_yaw_rad, arms=(arm,), prefix_torso=False)
    return (
        f'<mujoco model="yumi_{arm}_ik"><compiler angle="radian"/>'
        f"<worldbody>{frag.worldbody}</worldbody></mujoco>"
    )
