"""The baseline planner: a MOTORCYCLE-1.0-like single-gripper slide, for comparisons.

What it is: one leader takes the cable where CRAFT's G_L would (d(F0,F1) + d(F1,F2)/2 along
the traced cable) and drags it through the route at one constant low height, half the lowest
routed fixture's height, so the cable catches on each fixture. It circles each peg and
C-clip on the route's side at twice its radius (entering on the side n = s·(ẑ × ê) of
the incoming direction, sweeping the wrap angle θ_r in the wrap direction, waypoints ≤ 45°
apart), runs along the slot axis of each U/Y-clip (length/2 + γ either side of the centre)
and ends over a final connector. There is no lift (ωh), no overshoot (αβ), no rotation
factor m and no hand swap; the follower only grips the slack near F0, at d(F0,F1)/2, while
F1 is passed, then lets go. Without the lift and the vertical insertion, it is expected to
fail where CRAFT's primitives matter: U/Y-clips and large wraps.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy.typing as npt

from craft_ui.board import Z0_M, Board, FixtureType, Route
from craft_ui.planner._steps import (
    StepWriter,
    Stop,
    along,
    as_polyline,
    heading,
    initial_grasps,
    route_stops,
    unit_from,
)
from craft_ui.planner.difficulty import difficulty
from craft_ui.planner.params import PlannerParams
from craft_ui.planner.plan import Plan

ARC_STEP_RAD = math.pi / 4.0

WRAP_RADIUS_FACTOR = 2.0
"""The baseline circles a peg or C-clip at this multiple of its radius. It is the reference
the CRAFT planner is compared against, so it is fixed here instead of following CRAFT's
tuned μ (2 was μ's default when the baseline was defined; at μ = 3 in simulation the
baseline lost both tier-1 boards and gained on demo_tier2 and tier3_mixed)."""


def build_baseline_plan(
    board: Board,
    route: Route,
    initial_cable: npt.ArrayLike,
    params: PlannerParams = PlannerParams(),  # noqa: B008 (frozen, validated once)
) -> Plan:
    """The baseline plan (see the module docstring). Pure and deterministic.

    Uses γ (slot overshoot) and the speeds from ``params``; its wrap radius is
    :data:`WRAP_RADIUS_FACTOR` times the fixture's, whatever ``params.mu``.

    Raises:
        PlanError: a route of F0 alone, a cable too short for the grasps, or a waypoint
            outside the reach envelope (the message names the fixture).
    """
    diff = difficulty(board, route)
    stops = route_stops(board, route, diff)
    cable = as_polyline(initial_cable)
    # The baseline is the paper's comparison: one shared reach box, as it was measured;
    # a waypoint its arm cannot take fails in execution as unreachable.
    w = StepWriter(board, params, stops, per_arm=False)
    grasp_f, grasp_l = initial_grasps(stops, cable, w.graspable)
    z_b = Z0_M + 0.5 * min(s.geometry.height_m for s in stops[1:])
    v = params.speed_m_s
    f1 = stops[1]
    w.working_on(f1, "initial")
    gf = w.follow
    w.grasp(gf, "GF", grasp_f.xy_board_m, Z0_M, grasp_f.cable_yaw_rad, "grip")
    w.grasp(w.lead, "G0", grasp_l.xy_board_m, Z0_M, grasp_l.cable_yaw_rad, "cage")
    for k in range(1, len(stops)):
        stop = stops[k]
        w.working_on(stop, "baseline")
        for q in _waypoints(stops, k, params):
            w.add(w.lead, q.phase, "slide", q.x_m, q.y_m, z_b, q.yaw_rad, v)
        if k == 1:
            w.working_on(f1, "initial")
            w.release(gf, "GF")
    w.working_on(stops[-1], "baseline")
    w.release(w.lead, "release")
    return w.plan(route, "baseline", diff)


class _Slide(NamedTuple):
    """One leader waypoint of the baseline, at the slide height (board frame)."""

    phase: str
    x_m: float
    y_m: float
    yaw_rad: float


def _waypoints(stops: list[Stop], k: int, params: PlannerParams) -> list[_Slide]:
    """The leader's waypoints around or through route item ``k``."""
    stop, prev = stops[k], stops[k - 1]
    nxt = stops[k + 1] if k + 1 < len(stops) else None
    P = stop.xy
    e_in = unit_from(prev.xy, P)
    if stop.sign:
        s = stop.sign
        rho = WRAP_RADIUS_FACTOR * stop.geometry.radius_m
        start = heading((-s * e_in[1], s * e_in[0]))  # the n side of the incoming direction
        sweep = -s * math.radians(stop.turn_deg) if nxt is not None else 0.0
        n = math.ceil(abs(sweep) / ARC_STEP_RAD - 1e-9)
        out = []
        for q in range(n + 1):
            ang = start + sweep * q / n if n else start
            # The gripper circles clockwise for '+': its travel direction is ang − s·90°.
            out.append(
                _Slide(
                    "wrap",
                    P[0] + rho * math.cos(ang),
                    P[1] + rho * math.sin(ang),
                    ang - s * math.pi / 2,
                )
            )
        return out
    if stop.fixture.type.bimanual:
        phi = stop.fixture.yaw_rad
        e = (math.cos(phi), math.sin(phi))
        if e[0] * e_in[0] + e[1] * e_in[1] < 0.0:
            e = (-e[0], -e[1])
        half = stop.geometry.length_m / 2.0 + params.gamma_m
        a, b = along(P, e, -half), along(P, e, half)
        return [_Slide("slot", a[0], a[1], phi), _Slide("slot", b[0], b[1], phi)]
    assert stop.fixture.type is FixtureType.CONNECTOR
    return [_Slide("place", P[0], P[1], heading(e_in))]
