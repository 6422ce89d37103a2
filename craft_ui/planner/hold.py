"""The turn each grasp's hold makes: how far the jaws' yaw turns while an arm holds the cable.

A wrap turns the held jaws with the cable (a peg's G4→G5 arc by the wrap's whole angle), and
successive wraps between two grasps add up. The wrist turns the jaws, so an arm that grasps
with one of the jaws' two half-turn-symmetric yaws may run its last joint into a limit
halfway round a wrap that the other yaw would have made with room to spare. Which one is
fine depends on the turn ahead, which the planner knows and a backend choosing the yaw at
the grasp does not: :func:`with_hold_turns` writes it on the grasp's steps
(``Step.hold_turn_rad``).

The turn follows the backends' yaw rules: a held tunnel turns with the cable, the short way
modulo a half turn (the tunnel is symmetric), except on a ``holds_yaw`` move while it holds
the cable's free end, where which end of the tunnel the end sticks out of matters and the
turn is the short way modulo a whole turn, and from a wrap's G1 to its G2, where the cable
sweeps past P_i (:func:`sweeps_about_p_i`).
"""

from __future__ import annotations

import dataclasses
import math

from craft_ui.geometry import wrap_pi
from craft_ui.planner.plan import ARMS, Arm, HoldPose, Step


def half_turn_delta(yaw_rad: float, from_rad: float) -> float:
    """The turn from ``from_rad`` to the nearest of ``yaw_rad`` and ``yaw_rad + π``, in
    [−π/2, π/2]."""
    d = wrap_pi(yaw_rad - from_rad)
    if d > math.pi / 2:
        d -= math.pi
    elif d < -math.pi / 2:
        d += math.pi
    return d


WRIST_RANGE_RAD = math.radians(2.0 * 229.0)
"""The range of the YuMi's last joint (joint 6, ±229°, as ``robot.yumi.wrist`` has it; this
layer may not import that), which turns the jaws' yaw in lock step with the tool down."""

WRIST_MARGIN_RAD = math.radians(20.0)
"""Room the last joint keeps to each limit over a hold (the simulator's, for its grasp yaw)."""

MAX_HOLD_TURN_RAD = WRIST_RANGE_RAD - 2.0 * WRIST_MARGIN_RAD
"""The widest turn (most minus least) one hold can make whatever yaw its grasp took: the
last joint's whole range less its margins (418°)."""


XYZ = tuple[float, float, float]


def hold_turn(steps: list[Step], grasp: int) -> tuple[float, float]:
    """The least and the most the jaws turn from ``steps[grasp]``'s yaw (a ``cage`` or
    ``grip`` of an open gripper) over that arm's following steps, until it releases."""
    return hold_extent(steps[grasp], hold_poses(steps, grasp))[0]


def hold_poses(steps: list[Step], grasp: int) -> tuple[HoldPose, ...]:
    """Where the arm is and how far its jaws have turned at each of its steps after
    ``steps[grasp]`` while it holds the cable from there."""
    turns = turns_from(steps, grasp)
    arm = steps[grasp].arm
    out: list[HoldPose] = []
    # Only as far as the hold goes: a scan to the plan's end made planning quadratic.
    for k in range(grasp + 1, len(steps)):
        if len(out) == len(turns) - 1:
            break
        if steps[k].arm == arm:
            out.append(HoldPose(steps[k].pose.xyz, turns[len(out) + 1]))
    return tuple(out)


def hold_extent(
    grasp: Step, poses: tuple[HoldPose, ...]
) -> tuple[tuple[float, float], tuple[XYZ, XYZ]]:
    """The least and the most turn of the hold from ``grasp`` along ``poses``
    (:func:`hold_poses`), and where the arm is when it reaches each (the grasp's own
    position where that is 0; the first of equal turns)."""
    at = [(grasp.pose.xyz, 0.0), *((p.xyz_m, p.turn_rad) for p in poses)]
    lo = min(range(len(at)), key=lambda k: (at[k][1], k))
    hi = max(range(len(at)), key=lambda k: (at[k][1], -k))
    return (at[lo][1], at[hi][1]), (at[lo][0], at[hi][0])


def current_grasp(steps: list[Step], arm: Arm) -> int | None:
    """The index of the grasp ``arm`` holds the cable from after ``steps`` (None where it
    holds nothing)."""
    grasp = None
    for k in range(len(steps) - 1, -1, -1):
        s = steps[k]
        if s.arm != arm:
            continue
        if s.action == "release":
            break
        if s.action in ("cage", "grip"):
            grasp = k
    return grasp


def turns_from(steps: list[Step], grasp: int) -> list[float]:
    """How far the jaws have turned from ``steps[grasp]``'s yaw at it and at each of that
    arm's following steps until it releases (unwrapped, radians)."""
    g = steps[grasp]
    holding_end = g.from_end_m is not None
    yaw = g.pose.yaw_rad
    turned = 0.0
    out = [0.0]
    prev = g
    for k in range(grasp + 1, len(steps)):
        s = steps[k]
        if s.arm != g.arm:
            continue
        if s.action == "release":
            break
        if (holding_end and s.holds_yaw) or sweeps_about_p_i(prev, s):
            d = wrap_pi(s.pose.yaw_rad - yaw)
        else:
            d = half_turn_delta(s.pose.yaw_rad, yaw)
        yaw += d
        turned += d
        out.append(turned)
        prev = s
    return out


def sweeps_about_p_i(prev: Step, s: Step) -> bool:
    """Whether the held jaws turn from ``prev`` to ``s`` by the sweep of the cable's
    heading from the fixture behind them, the short way modulo a whole turn.

    A wrap's G1 and G2 (eqs. 1–2) both point the jaws along the cable away from P_i, the
    last fixture routed, and the move between them is a straight line past P_i: the cable
    from P_i to the jaws sweeps the angle between the two headings, under a half turn
    either way, and the held tunnel follows the cable round. Modulo a half turn a sweep
    of more than a quarter turn would count the other way round, a half turn off
    (tier2_zigzag: G1→G2 sweeps −95°, counted +85°, the hold's turn 303° where the
    tunnel turned 178°; a grasp yaw chosen for it winds the wrist into its limit at G2)."""
    return prev.phase == "G1" and s.phase == "G2" and not s.holds_yaw and prev.arm == s.arm


def with_hold_turns(steps: list[Step]) -> list[Step]:
    """``steps`` with ``hold_turn_rad``, ``hold_turn_at_m`` and ``hold_poses`` set on every grasp's
    ``cage``/``grip`` and on the approach moves right before it (the arm's moves to the
    grasp's xy since it was last busy), so the yaw is chosen knowing the turn from the
    first move of the approach."""
    out = list(steps)
    for arm in ARMS:
        holding = False
        approach: list[int] = []
        for k, s in enumerate(out):
            if s.arm != arm:
                continue
            if s.action in ("cage", "grip") and not holding:
                poses = hold_poses(out, k)
                turn, at = hold_extent(s, poses)
                for j in [*approach, k]:
                    out[j] = dataclasses.replace(
                        out[j], hold_turn_rad=turn, hold_turn_at_m=at, hold_poses=poses
                    )
                holding = True
                approach = []
            elif s.action == "release":
                holding = False
                approach = []
            elif s.action == "move" and not holding:
                same_xy = (
                    not approach
                    or math.hypot(
                        s.pose.x_m - out[approach[0]].pose.x_m,
                        s.pose.y_m - out[approach[0]].pose.y_m,
                    )
                    < 1e-9
                )
                approach = [*approach, k] if same_xy else [k]
    return out
