"""The MJCF of the ABB YuMi (IRB 14000), generated from the one model of
:mod:`craft_ui.robot.yumi.model`.

No meshes are used: every link is a capsule from its origin to the next joint origin, the
torso is two boxes, and the grippers are box fingers. The arm geometry is visual only (it
collides with nothing); the cable is handled by the caging gripper bodies of
:mod:`craft_ui.robot.sim.gripper`, which follow the arm's TCP.

Each arm has a TCP site ``tcp_<arm>``: the model's TCP with the caging gripper
(:data:`~craft_ui.robot.yumi.model.R_GRIPPER_TCP_CAGE`), its z axis out of the tool and its x
axis along the cage's tunnel (the cable direction).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from craft_ui.planner.plan import Arm
from craft_ui.robot.yumi.model import (
    ARM_BASE,
    BASE_LINK_Z_M,
    CHAIN,
    FLANGE_TO_GRIPPER,
    JOINT_LOWER_RAD,
    JOINT_NUMBERS,
    JOINT_UPPER_RAD,
    TCP_OFFSET_M,
)

ARM_SUFFIX: dict[Arm, str] = {"right": "r", "left": "l"}

SERVO_KP = 3000.0
"""Position gain of every arm joint's servo, N·m/rad."""

SERVO_KV = 120.0
"""Damping gain of every arm joint's servo, N·m·s/rad."""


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
    return f"yumi_joint_{JOINT_NUMBERS[k]}_{ARM_SUFFIX[arm]}"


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
        depth = 0
        # Next joint origins, so each link's capsule runs from its origin to the next joint.
        next_origins = [o.xyz for o in CHAIN] + [(0.0, 0.0, FLANGE_TO_GRIPPER.xyz[2])]
        body_xyz, body_rpy = ARM_BASE[arm].xyz, ARM_BASE[arm].rpy
        for k in range(7):
            name = joint_name(arm, k)
            out.append(
                f'<body name="yumi_link_{k + 1}_{sfx}" pos="{_fmt(body_xyz)}" '
                f'quat="{_fmt(quat_wxyz_from_rpy(body_rpy))}" gravcomp="1">'
            )
            depth += 1
            lo, hi = float(JOINT_LOWER_RAD[k]), float(JOINT_UPPER_RAD[k])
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
                body_xyz, body_rpy = CHAIN[k].xyz, CHAIN[k].rpy
        # Gripper base and TCP.
        gxyz, grpy = FLANGE_TO_GRIPPER.xyz, FLANGE_TO_GRIPPER.rpy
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
