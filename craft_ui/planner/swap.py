"""When CRAFT hands the cable from one gripper to the other (the paper's IV-B 2.3).

The paper names two triggers:

1. *"… G_L continues the routing process until the routing path changes direction (i.e.,
   the turning angle is greater than 90 degrees)"*, after F1 has been routed. Here: after an
   item k ≥ 2 whose turning θ_r (eq. 8: the wrap angle in the item's direction for pegs and
   C-clips, the absolute turn for clips) exceeds ``params.swap_turn_deg``. The turn at F1
   itself belongs to the two-gripper initial stage and does not trigger.
2. *"… a 360-degree routing loop, which causes joint limit error with unimanual routing …
   hand swapping is triggered after G_L has completed half of the loop."* Our reading
   (decided here, documented in the report): a loop is the leader's accumulated yaw, i.e.
   the path's **signed** turning summed over consecutive items from F1 on (a '+' item turns
   −θ_r, a '-' item +θ_r, a clip its signed turn of at most 180°). One wrap cannot reach 360°
   (θ_r < 360° by eq. 8's definition), so loops come from sequences of items; a revisit that
   closes a loop around a group of fixtures is exactly such a sequence. When the sum, counted
   from the end of the previous loop, reaches ±360°, that stretch is a loop and exactly one
   swap goes at the first item boundary where it had reached ±180° (its half). If the turning
   falls back below ±180° first, the half is forgotten; a loop that the route does not finish
   triggers nothing.

Both triggers give item boundaries; a boundary that both name gets one swap. The swap runs
after the item's primitive and before the next one, so there is always a next item.

A third rule is ours, not the paper's: each YuMi arm reaches only some 0.12–0.24 m past the
robot's mid-plane with the tool pointing down (the simulator's IK refuses the rest), so the
planner keeps the cable with the arm on the next fixture's side once that fixture lies more
than ``side_band_m`` across the mid-plane (:func:`side_arm`): it adds a swap where the
leader is on the wrong side, and skips a turn or loop swap that would hand the cable to the
arm on the wrong side (joint limits are a risk, an unreachable fixture a certain failure).
"""

from __future__ import annotations

import dataclasses
import math

from craft_ui.planner._steps import Reach, Stop
from craft_ui.planner.plan import Arm

_EPS_DEG = 1e-9
"""Turning angles come from atan2 in degrees; a square corner may read 90.00000000000001."""


@dataclasses.dataclass(frozen=True)
class SwapTrigger:
    """A hand swap after route item ``after_item``, and why."""

    after_item: int
    reason: str


def signed_turn_deg(prev: Stop, stop: Stop, nxt: Stop) -> float:
    """The path's turning at ``stop``, counter-clockwise positive, degrees.

    Signed items turn in their wrap direction by θ_r ('+' clockwise: −θ_r). Unsigned items
    turn by their absolute angle θ_r with the sign of the geometric turn (a U-turn, whose
    direction is undefined, counts as counter-clockwise).
    """
    if stop.sign:
        return -stop.sign * stop.turn_deg
    ax, ay = stop.xy[0] - prev.xy[0], stop.xy[1] - prev.xy[1]
    bx, by = nxt.xy[0] - stop.xy[0], nxt.xy[1] - stop.xy[1]
    return -stop.turn_deg if ax * by - ay * bx < 0.0 else stop.turn_deg


def hand_swaps(stops: list[Stop], swap_turn_deg: float) -> list[SwapTrigger]:
    """Every hand swap of a route, in route order (at most one per item boundary)."""
    found: dict[int, str] = {}
    # Trigger 1: a sharp turn after F1.
    for stop in stops[2:-1]:
        if stop.turn_deg > swap_turn_deg + _EPS_DEG:
            found[stop.k] = (
                f"hand swap after item {stop.k} (fixture {stop.fixture.id}): the path turns "
                f"{stop.turn_deg:.0f}° there, more than {swap_turn_deg:g}°"
            )
    # Trigger 2: half of every 360° loop.
    ref = 0.0
    total = 0.0
    half_at: int | None = None
    half_dir = 0.0
    loop_start = 1
    for k in range(1, len(stops) - 1):
        total += signed_turn_deg(stops[k - 1], stops[k], stops[k + 1])
        swept = total - ref
        if half_at is None:
            if abs(swept) >= 180.0 - _EPS_DEG:
                half_at, half_dir = k, math.copysign(1.0, swept)
        elif half_dir * swept < 180.0 - _EPS_DEG:
            half_at = None  # turned back: not half of a loop after all
        if half_at is not None and half_dir * swept >= 360.0 - _EPS_DEG:
            reason = (
                f"hand swap after item {half_at} (fixture {stops[half_at].fixture.id}): half of "
                f"the 360° loop over items {loop_start}–{k}"
            )
            found[half_at] = f"{found[half_at]}; also {reason}" if half_at in found else reason
            ref += half_dir * 360.0
            half_at = None
            loop_start = k + 1
    return [SwapTrigger(k, found[k]) for k in sorted(found)]


def side_arm(reach: Reach, stop: Stop, band_m: float) -> Arm | None:
    """The arm that must lead at ``stop``: the right arm when its fixture lies more than
    ``band_m`` on the robot's −y side, the left arm beyond ``band_m`` on the +y side, None
    (either) in the band around the mid-plane."""
    y = reach.robot_y(*stop.xy)
    if y < -band_m:
        return "right"
    if y > band_m:
        return "left"
    return None
