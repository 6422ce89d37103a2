"""The wrist's room over a hold: how near the YuMi's joint 6 (the chain's last) comes to its
limits while the jaws of a grasp turn with the cable they hold.

With the tool pointing down, joint 6 turns the jaws about the TCP in lock step, so an arm that
grasps with one of the jaws' two half-turn-symmetric yaws may wind it into a limit halfway
round a wrap that the other yaw makes with room to spare. Both backends choose a grasp's yaw
by this room; each finds joint 6 with its own kinematics (the simulator's MuJoCo chain, the
real arm's numpy one), passed in as the TCP rotation at given joints, and the rule is here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable

import numpy as np
import numpy.typing as npt

from craft_ui.geometry import wrap_pi
from craft_ui.robot.yumi.model import JOINT_LOWER_RAD, JOINT_UPPER_RAD, tool_yaw_rad

Array = npt.NDArray[np.float64]

ToolRotation = Callable[[Array], Array]
"""The TCP's rotation (3×3, in a frame with z up) at joint angles (physical order), by a
backend's forward kinematics."""

JOINT6 = 6
"""Joint 6's index in a joint vector (physical order: it is the chain's last)."""

JOINT6_LOWER_RAD = float(JOINT_LOWER_RAD[JOINT6])
JOINT6_UPPER_RAD = float(JOINT_UPPER_RAD[JOINT6])
"""Joint 6's limits (±229°, more than a whole turn: an IK answers one of its windings)."""

HOLD_MARGIN_RAD = math.radians(20.0)
"""The room a grasp's yaw keeps joint 6 to each limit over the turn the hold ahead makes
(``Step.hold_turn_rad``): the IK at the hold's extremes does not know the path between them,
and a held tunnel follows the cable up to 60° off the plan's yaw."""

_PROBE_RAD = 1e-3
_MIN_YAW_RATE = 0.5
"""Below this the tool is too far from pointing down for joint 6 to turn its yaw."""


def joint6_yaw_rate(tool_rotation: ToolRotation, q_rad: Array) -> float | None:
    """How fast the tool's yaw turns per radian of joint 6 at ``q_rad`` (about ±1 with the
    tool pointing down); None where joint 6 is not about the tool axis (no prediction can be
    made from it)."""
    q_probe = np.array(q_rad, dtype=float)
    q_probe[JOINT6] += _PROBE_RAD
    yaw0 = tool_yaw_rad(tool_rotation(np.asarray(q_rad, dtype=float)))
    yaw1 = tool_yaw_rad(tool_rotation(q_probe))
    rate = wrap_pi(yaw1 - yaw0) / _PROBE_RAD
    return None if abs(rate) < _MIN_YAW_RATE else rate


def joint6_room_rad(q6_rad: Iterable[float]) -> float:
    """The least room (radians, negative past a limit) joint 6 keeps to its limits at the
    angles ``q6_rad``."""
    return min(min(q - JOINT6_LOWER_RAD, JOINT6_UPPER_RAD - q) for q in q6_rad)


def hold_joint6_rad(
    tool_rotation: ToolRotation,
    q_rad: Array,
    turn_rad: tuple[float, float],
    q6_at_turn_rad: tuple[float | None, float | None] = (None, None),
) -> list[float]:
    """Where joint 6 is at a grasp at ``q_rad`` and, through a hold that turns the jaws by
    ``turn_rad`` (least, most), where it may be at the hold's least and most turn
    (radians, on the winding the turn reaches; past a limit where the hold would go there).

    Joint 6 at the hold's least and most turn is predicted from the turn alone, by its yaw
    rate at ``q_rad`` (where that rate says nothing only the grasp's own joint 6 counts),
    and is also ``q6_at_turn_rad`` where the backend's IK knows it there (the rest of the
    arm turns the tool too as it moves across the board): both count. The IK's answer at
    a place is on whichever branch is nearest its seed, which may be one the arm following
    the hold never reaches (a tier-4 board: the IK's arm took 165° of a 168° turn, the arm
    that followed the wrap 28°, and joint 6 ran into its limit), while the turn alone puts
    it all on joint 6."""
    q6 = float(q_rad[JOINT6])
    rate = joint6_yaw_rate(tool_rotation, q_rad)
    ends = [q6]
    for turn, known in zip(turn_rad, q6_at_turn_rad, strict=True):
        if known is not None:
            ends.append(known)
        if rate is not None:
            ends.append(q6 + turn / rate)
    return ends


def hold_room_rad(
    tool_rotation: ToolRotation,
    q_rad: Array,
    turn_rad: tuple[float, float],
    q6_at_turn_rad: tuple[float | None, float | None] = (None, None),
) -> float:
    """The least room (radians, negative past a limit) joint 6 keeps to its limits from a
    grasp at ``q_rad`` through a hold that turns the jaws by ``turn_rad`` (least, most);
    see :func:`hold_joint6_rad`."""
    return joint6_room_rad(hold_joint6_rad(tool_rotation, q_rad, turn_rad, q6_at_turn_rad))


def centred_joint6_rad(q6_rad: float, hold_q6_rad: Iterable[float]) -> float:
    """Where joint 6 should be at a grasp for the span it sweeps over the hold
    (``hold_q6_rad``, as from a grasp with it at ``q6_rad``) to lie midway between its
    limits, the most room either side.

    Of a grasp's two yaws and its windings, a hold of more than a turn may find none that
    fits as the IK first answers it (a tier-3 loop's 369° hold: joint 6 out of room by 20°
    on the one winding, 16° past its limit already at the grasp on the other), while the
    arm's self-motion at the grasp (the elbow's swing) moves joint 6 by tens of degrees:
    a backend that can swing the elbow aims joint 6 here."""
    qs = list(hold_q6_rad)
    return q6_rad + 0.5 * (JOINT6_LOWER_RAD + JOINT6_UPPER_RAD) - 0.5 * (min(qs) + max(qs))
