"""The yaw rules of the simulated tunnels: which way a cage's tunnel points while it moves.

A tunnel is symmetric, so a free tunnel's yaw counts modulo π; holding the cable's free end,
which end of the tunnel it sticks out of matters, so the yaw counts modulo 2π. A held tunnel
turns with the cable (a U-turn inside a fixed tunnel would pull the cable through a peg;
notes/caging.md §2b), aimed from :data:`FOLLOW_BACK_M` back toward F0, but no further than
:data:`FOLLOW_PLAN_LIMIT_RAD` from the plan's yaw.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from craft_ui.geometry import arc_lengths, point_at_arc, wrap_pi
from craft_ui.robot.sim.ik import ArmIk
from craft_ui.robot.yumi.model import tool_yaw_rad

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
    d = wrap_pi(yaw - reference)
    if d > math.pi / 2:
        d -= math.pi
    elif d < -math.pi / 2:
        d += math.pi
    return reference + d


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
    dq = 1e-3
    q_probe = q.copy()
    q_probe[-1] += dq
    _, R0 = ik.fk(q)
    _, R1 = ik.fk(q_probe)
    # The tunnel (the TCP's x axis) turned per radian of the last joint.
    rate = wrap_pi(tool_yaw_rad(R1) - tool_yaw_rad(R0)) / dq
    if abs(rate) < 0.5:
        return None  # the last joint is not about the tool axis here: no prediction

    def fits(goal: float) -> bool:
        last = float(q[-1]) + (goal - yaw0) / rate
        return bool(ik.lower[-1] < last < ik.upper[-1])

    if fits(near):
        return None
    for goal in sorted((near - period, near + period), key=lambda g: abs(g - yaw0)):
        if fits(goal):
            return goal
    return None
