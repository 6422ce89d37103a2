"""The yaw rules of the simulated tunnels: which way a cage's tunnel points while it moves.

A tunnel is symmetric, so a free tunnel's yaw counts modulo π; holding the cable's free end,
which end of the tunnel it sticks out of matters, so the yaw counts modulo 2π. A held tunnel
turns with the cable (a U-turn inside a fixed tunnel would pull the cable through a peg;
notes/caging.md §2b), aimed from :data:`FOLLOW_BACK_M` back toward F0, but no further than
:data:`FOLLOW_PLAN_LIMIT_RAD` from the plan's yaw.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from craft_ui.geometry import arc_lengths, point_at_arc, wrap_pi
from craft_ui.planner.hold import half_turn_delta
from craft_ui.planner.plan import HoldPose
from craft_ui.robot.sim.ik import ArmIk
from craft_ui.robot.yumi.model import tool_down_rotation, tool_yaw_rad
from craft_ui.robot.yumi.wrist import (
    JOINT6,
    ToolRotation,
    centred_joint6_rad,
    hold_joint6_rad,
    joint6_room_rad,
    joint6_yaw_rate,
)

Array = npt.NDArray[np.float64]

FOLLOW_BACK_M = 0.06
"""How far back toward F0 along the cable the held tunnel's yaw is aimed from."""

FOLLOW_PLAN_LIMIT_RAD = math.radians(60.0)
"""A held tunnel follows the cable, but no further than this from the plan's yaw for the
move: where the cable leaves the cage arched or slack, its direction 6 cm back says little,
and following it turned a wrist into its limit (tier3_loop after the hand swap at F2)."""


def nearest_equivalent_yaw(yaw: float, reference: float) -> float:
    """``yaw`` or ``yaw + π`` (the tunnel is symmetric), whichever is nearest ``reference``,
    unwrapped to lie within π/2 of it."""
    return reference + half_turn_delta(yaw, reference)


def within_of(yaw: float, reference: float, limit: float) -> float:
    """``yaw``, moved to within ``limit`` of ``reference`` modulo π (the tunnel is
    symmetric) if it is further."""
    ref = nearest_equivalent_yaw(reference, yaw)
    return ref + min(max(yaw - ref, -limit), limit)


def follow_yaw(cable_xyz: Array, p_cage: Array, current: float) -> float:
    """The yaw that aligns a held tunnel at ``p_cage`` with the cable arriving from F0's side
    (``current`` where the cable there is too short to tell)."""
    s = arc_lengths(cable_xyz)
    k = int(np.argmin(np.linalg.norm(cable_xyz - p_cage, axis=1)))
    back, _ = point_at_arc(cable_xyz, max(float(s[k]) - FOLLOW_BACK_M, 0.0))
    v = p_cage[:2] - back[:2]
    if float(np.linalg.norm(v)) < 0.01:
        return current
    return nearest_equivalent_yaw(math.atan2(v[1], v[0]), current)


def held_yaw_goal(pose_yaw: float, end_side: float | None) -> float:
    """The tunnel yaw a ``holds_yaw`` step asks for: the pose's, or, holding the free end
    out of the tunnel's −x (``end_side`` −1), the one that points the end along the pose's
    yaw."""
    if end_side is None or end_side > 0:
        return pose_yaw
    return pose_yaw + math.pi


def toward(yaw_goal: float, reference: float, *, holding_end: bool) -> float:
    """``yaw_goal`` unwrapped next to ``reference``: modulo π for a symmetric tunnel, but
    modulo 2π while the arm holds the free end (which end of the tunnel it sticks out of
    matters)."""
    if holding_end:
        return reference + wrap_pi(yaw_goal - reference)
    return nearest_equivalent_yaw(yaw_goal, reference)


def _tool_rotation(ik: ArmIk) -> ToolRotation:
    """The TCP's rotation at given joints by the simulator's chain."""
    return lambda q: ik.fk(q)[1]


class HoldAhead(NamedTuple):
    """The turn a grasp's hold will make (``Step.hold_turn_rad``), where the arm will be
    at its least and its most (``Step.hold_turn_at_m``, board frame; None: unknown) and
    at each of its steps (``Step.hold_poses``; empty: unknown)."""

    turn_rad: tuple[float, float]
    at_m: tuple[tuple[float, float, float], tuple[float, float, float]] | None
    poses: tuple[HoldPose, ...] = ()


def hold_poses_unreached(
    ik: ArmIk, q: Array, yaw: float, hold: HoldAhead, lowest_z_m: float
) -> int:
    """How many of ``hold.poses`` the arm cannot reach with the jaws turned from a grasp
    taken at ``q`` with tunnel yaw ``yaw``, each pose's IK starting from the last one
    reached (a pose below ``lowest_z_m``, the cage's capture height, is taken there, as
    the moves do).

    The jaws' two half-turn-symmetric grasp yaws stay half a turn apart all through the
    hold, and near the edge of the reach one reaches a pose that the other does not (a
    hand swap's pull on a tier-4 board: 14 mm short on the grasp's first yaw, reached on
    the other)."""
    q_at = q
    missed = 0
    for pose in hold.poses:
        target = np.array(pose.xyz_m, dtype=np.float64)
        target[2] = max(target[2], lowest_z_m)
        res = ik.solve(target, tool_down_rotation(yaw + pose.turn_rad), q_at, max_iters=200)
        if res.ok:
            q_at = np.asarray(res.q_rad)
        else:
            missed += 1
    return missed


def _last_joint_as_turned(ik: ArmIk, q0: Array, yaw0: float, q1: Array, yaw1: float) -> float:
    """Where the wrist's last joint ends when the tunnel turns continuously from ``yaw0``
    (joints ``q0``) to ``yaw1`` with the arm ending at ``q1`` (an IK solution for ``yaw1``,
    on whichever winding): the last joint's share of the turn is what is left once the
    other joints' share, under half a turn between two tool-down poses, is taken out."""
    rate = joint6_yaw_rate(_tool_rotation(ik), q0)
    if rate is None:
        return float(q1[-1])
    _, R0 = ik.fk(q0)
    _, R1 = ik.fk(q1)
    rest0 = tool_yaw_rad(R0) - rate * float(q0[-1])
    rest1 = tool_yaw_rad(R1) - rate * float(q1[-1])
    return float(q0[-1]) + ((yaw1 - yaw0) - wrap_pi(rest1 - rest0)) / rate


def winding_as_turned(ik: ArmIk, q0: Array, yaw0: float, q1: Array, yaw1: float) -> Array:
    """``q1`` (an IK solution for tunnel yaw ``yaw1``) with its last joint on the winding
    that turning the tunnel continuously from ``yaw0`` (at joints ``q0``) to ``yaw1``
    reaches, whether or not that is within the joint's limits.

    The IK answers one of the last joint's windings (a full turn apart: its range is more
    than one), whichever is nearest its seed; an arm turned half a turn one way or the
    other ends on different ones."""
    q_last = _last_joint_as_turned(ik, q0, yaw0, q1, yaw1)
    out = q1.copy()
    out[-1] += 2.0 * math.pi * round((q_last - float(q1[-1])) / (2.0 * math.pi))
    return out


def within_limits(ik: ArmIk, q: Array) -> bool:
    """Whether every joint of ``q`` is within the arm's limits."""
    return bool(np.all(q >= ik.lower) and np.all(q <= ik.upper))


def hold_wrist_margin_rad(ik: ArmIk, q: Array, yaw: float, hold: HoldAhead) -> float:
    """The least room (radians, negative past a limit) the wrist's last joint keeps to its
    limits while a grasp taken at ``q`` with tunnel yaw ``yaw`` turns the tunnel through
    ``hold.turn_rad`` (least, most) from there (:func:`hold_wrist_rad`)."""
    return joint6_room_rad(hold_wrist_rad(ik, q, yaw, hold))


def swung_for_hold(ik: ArmIk, q: Array, yaw: float, hold: HoldAhead, margin_rad: Array) -> Array:
    """``q`` (a grasp's joints, tunnel yaw ``yaw``) with the elbow swung along the arm's
    self-motion (:meth:`~craft_ui.robot.sim.ik.ArmIk.swivel`) toward where the wrist's last
    joint has the most room over ``hold`` (:func:`~craft_ui.robot.yumi.wrist.centred_joint6_rad`),
    the other joints kept ``margin_rad`` from their limits. The hold's ends are found again
    from the swung arm: the IK there starts from it."""
    goal = centred_joint6_rad(float(q[JOINT6]), hold_wrist_rad(ik, q, yaw, hold))
    return ik.swivel(q, JOINT6, goal, margin_rad)


def hold_wrist_rad(ik: ArmIk, q: Array, yaw: float, hold: HoldAhead) -> list[float]:
    """Where the wrist's last joint is at a grasp taken at ``q`` with tunnel yaw ``yaw``
    and at the least and most turn of ``hold`` from there
    (:func:`~craft_ui.robot.yumi.wrist.hold_joint6_rad`).

    Of the jaws' two half-turn-symmetric grasp yaws, one may leave room for a wrap that
    the other winds into the limit (tier-3 boards: a right arm's wrist at its limit
    halfway round a 270° wrap). At the hold's least and most turn the last joint is where
    the IK puts the arm at ``hold.at_m`` with the yaw turned so far, on the winding the turn
    reaches, and where the turn alone takes it: both count."""
    known: list[float | None] = []
    for k, turn in enumerate(hold.turn_rad):
        end = None
        if hold.at_m is not None:
            res = ik.solve(np.array(hold.at_m[k]), tool_down_rotation(yaw + turn), q, max_iters=200)
            if res.ok:
                end = _last_joint_as_turned(ik, q, yaw, np.asarray(res.q_rad), yaw + turn)
        known.append(end)
    return hold_joint6_rad(_tool_rotation(ik), q, hold.turn_rad, (known[0], known[1]))


def unwound_goal(
    ik: ArmIk, q: Array, yaw_goal: float, yaw0: float, *, holding_end: bool
) -> float | None:
    """Where turning a held tunnel the short way toward ``yaw_goal`` would wind the wrist's
    last joint past its limit, the equivalent goal the other way round that does not
    (None where the short way is fine, or no way is).

    With the tool pointing down, the last joint turns the tunnel about the TCP with the
    rest of the arm still, so the tunnel's yaw and that joint move in lock step: the joint
    after the turn is predicted from the turn alone. A held tunnel has no other way to
    unwind (a free move can flip half a turn; holding the free end, the pinch cannot
    even do that), and a wrist wound on by a long route (a wrap of several pegs) could
    otherwise not turn toward the plan's yaw at all (tier4_long: the tool at −419°).

    Args:
        ik: the arm's IK (its forward kinematics and limits).
        q: the arm's commanded joints (physical order).
        yaw_goal: the yaw the step asks for.
        yaw0: the tunnel's yaw now.
        holding_end: the arm holds the cable's free end.
    """
    near = toward(yaw_goal, yaw0, holding_end=holding_end)
    period = 2.0 * math.pi if holding_end else math.pi
    rate = joint6_yaw_rate(_tool_rotation(ik), q)
    if rate is None:
        return None

    def fits(goal: float) -> bool:
        last = float(q[-1]) + (goal - yaw0) / rate
        return bool(ik.lower[-1] < last < ik.upper[-1])

    if fits(near):
        return None
    for goal in sorted((near - period, near + period), key=lambda g: abs(g - yaw0)):
        if fits(goal):
            return goal
    return None
