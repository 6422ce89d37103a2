"""The unimanual wrap's geometry (the paper's eqs. 3–5, with the fixes of notes/primitive.md):
:func:`overshoot_waypoints`, the leader's G3, G4 and G4→G5 arc about a peg or C-clip.

It holds :class:`Wrap` (the wrap as eqs. 1–5 see it) and :class:`Waypoint`; the orbit
widened to its floor μr and shortened to stay in reach; the arc sampled ``ARC_STEP_RAD``
apart at most; the lift windows that fly it over the cable's own incoming stretch and over
lower fixtures it sweeps the cable across; and the pull after a route's last item. The step writing around it
(eqs. 1–2, the initial stage's release) is :meth:`craft_ui.planner.craft._Craft.unimanual`'s.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from craft_ui.board import Z0_M
from craft_ui.errors import PlanError
from craft_ui.planner._steps import (
    XY,
    StepWriter,
    along,
    dist,
    heading,
    heading_from,
    unit_from,
)
from craft_ui.planner.footprints import Footprint, FootprintGrid
from craft_ui.planner.params import PlannerParams
from craft_ui.planner.plan import Action

ARC_STEP_RAD = math.pi / 4.0
"""Largest angle between consecutive G4→G5 arc waypoints (fix 4 asks ≤ 90°; we use 45°)."""

CROSS_LIFT_M = 0.02
"""Height of the gripper over the cable's own incoming stretch in a wrap of 180° or more: a
5 mm cable on the board and the closed jaws reaching 8 mm below the TCP, with room to spare."""

CROSS_CLEAR_M = 0.015
"""Half the jaws' length along the arc (10 mm) and 5 mm more, each side of that stretch."""

LAST_PULL_M = 0.03
"""How far the leader pulls out from a route's last peg or C-clip before it lets go."""

SHORTEN_STEPS = 8
"""Overshoot shortening tries R4 at 8/8, 7/8, … 0/8 of the way from its floor to nominal."""

SWEEP_CLEAR_M = 0.008
"""Clearance of the cable over a fixture the arc sweeps it across: above the fixture's top,
and around its footprint (bounding circle) in the angle the lift lasts."""


class Wrap(NamedTuple):
    """One unimanual wrap as eqs. 1–5 see it, board frame, metres and radians."""

    P_i: XY
    """Where the cable comes from (the previous fixture, or M for F1)."""
    P_i1: XY
    """The fixture wrapped, P_{i+1}."""
    d_m: float
    """d(P_i, P_{i+1})."""
    e: XY
    """ê = unit(P_{i+1} − P_i)."""
    a: XY
    """unit(P_{r+1} − P_i): the slide direction of eqs. 2 and 3."""
    sign: int
    """+1 clockwise, −1 counter-clockwise."""
    radius_m: float
    """r, the fixture's radius."""
    z_lift_m: float
    """z of G1–G3 (z0 + ωh)."""
    omega_rot_rad: float
    """Eq. 5's rotation about P_{i+1}, signed (negative for '+')."""
    last: bool
    """The route's last item (no P_{i+2})."""


class Waypoint(NamedTuple):
    """One leader waypoint of a wrap, before the step writer checks it."""

    phase: str
    action: Action
    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float
    crosses: bool = False
    """On the arc at or past where a wrap of 180° or more reaches the incoming stretch."""


class _LiftWindow(NamedTuple):
    """Part of a G4→G5 arc flown above the board: turns from G4 (unsigned, in the arc's
    direction) in [lo_rad, hi_rad], at z_m."""

    lo_rad: float
    hi_rad: float
    z_m: float


def _obstacles(
    footprints: FootprintGrid, around: XY, reach_m: float, skip: set[int]
) -> list[Footprint]:
    """The fixtures other than ``skip`` whose footprints come within ``reach_m`` of
    ``around`` (and some beyond it), in the board's order."""
    near = footprints.near(around, reach_m + footprints.max_radius_m)
    return [f for f in near if f.fixture_id not in skip]


def overshoot_waypoints(
    p: PlannerParams,
    w: StepWriter,
    footprints: FootprintGrid,
    cable_r: float,
    wrap: Wrap,
    skip: set[int],
) -> list[Waypoint]:
    """G3, G4 and the G4→G5 arc (on the route's last item G4 in one move and a pull
    after the arc), with the overshoot αβ shortened where it must be; the arc lifts over
    the fixtures not in ``skip``.

    DEVIATION (reach): where G3, G4 or the arc would leave the reach envelope, the orbit
    radius R4 = (αβ − 1)d is shortened towards min(R4, μr) (never closer to the peg than
    the routing point P_{r+1}) in ``SHORTEN_STEPS`` steps, scaling the G3 overshoot
    (α − 1)d by the same ratio (the notes: only αβ shapes the result). If even the
    shortest misses, PlanError names the fixture.

    DEVIATION (orbit floor): where (αβ − 1)d is less than μr, the orbit starts at μr
    (α − 1 and αβ − 1 scaled up by the same ratio) and is shortened from there. With
    P_i = M for F1, d is half of d(F0, F1), and F1 four to six holes from F0 gave
    orbits of 22–29 mm about a 12.5–14.5 mm wrap radius: a centimetre or so of cable
    from the fixture to the jaws, less than one of the simulated cable's 20 mm links,
    which the cage lost in the arc (random boards of seeds 3301 tier 2 and 3305 tier
    3; both route F1 at μr). The routing point P_{r+1} is μr out, so the orbit is no
    tighter than the cable's own path past the fixture.
    """
    P_i, P_i1, d, e, a, s, r, z3, omega_rot, last = wrap
    R4_paper = (p.alpha * p.beta - 1.0) * d
    R4_nom = max(R4_paper, p.mu * r)
    R4_min = min(R4_paper, p.mu * r)
    wrap_r = r + cable_r
    # R4 ≤ R4_nom: the fixtures the nominal orbit's sweep can reach are all there are.
    obstacles = _obstacles(footprints, P_i1, R4_nom + SWEEP_CLEAR_M, skip)
    for j in range(SHORTEN_STEPS, -1, -1):
        R4 = R4_min + (R4_nom - R4_min) * j / SHORTEN_STEPS
        ratio = R4 / R4_paper if R4_paper > 0.0 else 1.0
        alpha = 1.0 + ratio * (p.alpha - 1.0)
        alpha_beta = 1.0 + ratio * (p.alpha * p.beta - 1.0)
        beta = alpha_beta / alpha
        # (c) eq. 3: slide along the cable, overshooting the peg at the lifted height.
        G3 = along(P_i, a, alpha * d)
        # (d) eq. 4: down to the board on the line P_i→P_{i+1}, β‖G3 − P_i‖ from P_i.
        G4 = along(P_i, e, beta * dist(P_i, G3))
        # DEVIATION (descent): the paper goes from G3 straight to G4, down and across at
        # once; in simulation the cable then slid across the fixture's top (a C-clip's
        # ring) before it was low enough to pass beside it, and ended on the wrong side
        # or far off. Going down at G3 first lays the cable beside the fixture on the
        # routed side, and the move across to G4 then presses it against the fixture.
        # Not on the route's last item: with no arc after G4 to wrap it, the cable
        # dragged across at board level ended on the wrong side (tier1_pegs, tier3_loop).
        out = [Waypoint("G3", "slide", G3[0], G3[1], z3, heading(a))]
        if not last:
            out.append(Waypoint("G4", "move", G3[0], G3[1], Z0_M, heading(a)))
        base = heading(e)
        windows, sweep_notes = _sweep_lifts(w, wrap, obstacles, base, R4)
        z4 = _lift_at(0.0, windows)
        out.append(Waypoint("G4", "move", G4[0], G4[1], z4, _tangent_yaw(base, R4, s, wrap_r)))
        # (e) eq. 5, G5 = P_{i+1} + R(omega_rot)(G4 − P_{i+1}). DEVIATION (fix 4): the
        # straight chord G4→G5 cuts through the peg once the rotation is ≳ 160°; the
        # gripper moves on the arc of radius R4 about P_{i+1}, waypoints ≤ 45° apart.
        cross_rad = _crossing_rad(R4)
        for turn, z in _arc_samples(omega_rot, R4, p.mu * r, windows):
            ang = base + turn
            G = (P_i1[0] + R4 * math.cos(ang), P_i1[1] + R4 * math.sin(ang))
            yaw = _tangent_yaw(ang, R4, s, wrap_r)
            crosses = abs(turn) >= cross_rad - 1e-9
            out.append(Waypoint("G5", "move", G[0], G[1], z, yaw, crosses))
        if last:
            # DEVIATION (last item): the arc leaves the cable kinked at the leader's cage,
            # the stretch back to the fixture lying where G4 laid it; let go like that,
            # the kink sprang open and took the cable 2–4 cm off the fixture (tier3_loop,
            # every seed). Pulling out from the fixture first draws that stretch straight
            # and tight round it.
            g5 = out[-1]
            G = along((g5.x_m, g5.y_m), unit_from(P_i1, (g5.x_m, g5.y_m)), LAST_PULL_M)
            # The cage lets the cable slide through it: pulled through it, the slack
            # the wrap dragged along (a bow 2 cm off the fixture, the cable as it lay
            # between the fixtures) stays where it is. Gripped, the pull takes it up.
            out.append(Waypoint("pull", "grip", g5.x_m, g5.y_m, g5.z_m, g5.yaw_rad))
            out.append(Waypoint("pull", "move", G[0], G[1], g5.z_m, g5.yaw_rad))
        if all(w.reaches(w.lead, q.x_m, q.y_m, q.z_m, q.yaw_rad) for q in out):
            w.notes.extend(f"{w.stop.where}: {n}" for n in sweep_notes)
            ab_nom = 1.0 + (R4_nom / R4_paper) * (p.alpha * p.beta - 1.0)
            if R4_nom > R4_paper and j == SHORTEN_STEPS:
                w.notes.append(
                    f"{w.stop.where}: overshoot αβ widened from {p.alpha * p.beta:.3f} "
                    f"to {alpha_beta:.3f} (R4 {R4_paper:.3f} → {R4:.3f} m = μr)"
                )
            elif j < SHORTEN_STEPS:
                w.notes.append(
                    f"{w.stop.where}: overshoot αβ shortened from {ab_nom:.3f} "
                    f"to {alpha_beta:.3f} (R4 {R4_nom:.3f} → {R4:.3f} m) to stay in reach"
                )
            return out
    raise PlanError(
        f"{w.stop.where}: even the shortest overshoot (R4 = {R4_min:.3f} m) leaves the "
        f"robot's reach; move the fixture away from the edge of the reach envelope"
    )


def _sweep_lifts(
    w: StepWriter, wrap: Wrap, obstacles: list[Footprint], base: float, R4: float
) -> tuple[list[_LiftWindow], list[str]]:
    """Where the arc of radius ``R4``, starting at polar angle ``base`` about the fixture,
    must lift the cable over another fixture, and notes for the plan.

    DEVIATION (obstacles): the paper's arc sweeps the cable, a straight stretch from the
    fixture to the gripper R4 away, across everything in that sector; a fixture standing
    in it catches the cable and holds it off the one being wrapped (tier4_long, item 4:
    connector F10 5 cm past peg 4 on the overshoot line; the cable hooked on it, 16 mm
    off the peg). While the stretch passes a lower fixture the gripper flies high enough
    that the straight stretch clears that fixture's top by ``SWEEP_CLEAR_M``. One as tall
    as the fixture being wrapped cannot be cleared without lifting the cable off it: it
    is left in the way, with a note.
    """
    P_i1, omega_rot, r = wrap.P_i1, wrap.omega_rot_rad, wrap.radius_m
    sweep = abs(omega_rot)
    h_wrap = w.stop.geometry.height_m
    windows: list[_LiftWindow] = []
    notes: list[str] = []
    for f in obstacles:
        D = dist(P_i1, f.xy_board_m)
        if D - f.radius_m >= R4 + SWEEP_CLEAR_M:
            continue  # beyond the swept disk
        half = math.asin(min(1.0, (f.radius_m + SWEEP_CLEAR_M) / D))
        # The obstacle's bearing from G4's, measured in the arc's direction.
        bearing = math.copysign(1.0, omega_rot) * (heading_from(P_i1, f.xy_board_m) - base)
        at = (bearing + half) % (2.0 * math.pi) - half
        if at - half > sweep:
            continue  # outside the swept sector
        far = min(R4, D + f.radius_m)
        lift = (f.height_m + SWEEP_CLEAR_M) * (R4 - r) / (far - r)
        what = f"fixture {f.fixture_id} stands in the sector the arc sweeps the cable over"
        if f.height_m >= h_wrap:
            notes.append(f"{what}, as tall as this one: the cable may catch on it")
            continue
        windows.append(_LiftWindow(at - half, at + half, Z0_M + lift))
        notes.append(f"{what}: the gripper lifts to {lift * 1000:.0f} mm while passing it")
    return windows, notes


def _arc_samples(
    omega_rot: float, R4: float, offset_m: float, lifts: list[_LiftWindow]
) -> list[tuple[float, float]]:
    """Waypoints of the G4→G5 arc as (turn from G4 about the peg, z), ≤ ``ARC_STEP_RAD``
    apart, each edge of a lifted stretch a waypoint (``lifts`` and the crossing below).

    DEVIATION (loops): a wrap of 180° or more carries the gripper across the cable's own
    incoming stretch, which lies on the board along the ray from the peg back towards
    P_i, at most ``offset_m`` (μr, the routing point's offset) to the routed side, which
    the gripper reaches after sweeping π. At board height the closed jaws would sweep
    that stretch along and drag the wrap apart (tier3_loop, item 2: the held cable was
    lost in the pull that followed); from ``CROSS_CLEAR_M`` before that ray to
    ``CROSS_CLEAR_M`` past the offset, the arc is flown ``CROSS_LIFT_M`` above the board.

    R4 > 0: it is at least min((αβ − 1)d, μr) with α, β, μ > 1 and d > 0 (no two fixtures
    share a hole, and a route never visits one fixture twice in a row).
    """
    sweep = abs(omega_rot)
    n_arc = max(1, math.ceil(sweep / ARC_STEP_RAD - 1e-9))
    turns = [omega_rot * q / n_arc for q in range(1, n_arc + 1)]
    lo = _crossing_rad(R4)
    hi = math.pi + math.asin(min(1.0, (offset_m + CROSS_CLEAR_M) / R4))
    windows = [*lifts, _LiftWindow(lo, hi, Z0_M + CROSS_LIFT_M)]
    edges = {a for wdw in windows for a in (wdw.lo_rad, wdw.hi_rad) if 0.0 < a < sweep}
    if edges:
        turns += [math.copysign(a, omega_rot) for a in sorted(edges)]
        turns.sort(key=abs)
    return [(t, _lift_at(abs(t), windows)) for t in turns]


def _tangent_yaw(ang: float, R: float, s: int, wrap_r: float) -> float:
    """Cable direction at a gripper R from the peg at polar angle ``ang``: the cable leaves
    the peg (wrapped at ``wrap_r``) tangentially, with the peg on its right for '+'."""
    return ang - s * math.asin(min(1.0, wrap_r / R)) if R > 0.0 else ang


def _crossing_rad(R4: float) -> float:
    """The turn from G4 at which an arc of radius ``R4`` comes within ``CROSS_CLEAR_M`` of
    the cable's incoming stretch (the ray from the fixture back towards P_i)."""
    return math.pi - math.asin(min(1.0, CROSS_CLEAR_M / R4))


def _lift_at(turn_rad: float, windows: list[_LiftWindow]) -> float:
    """z of the arc ``turn_rad`` from G4: the highest window over it, else the board."""
    return max((wdw.z_m for wdw in windows if wdw.lo_rad <= turn_rad <= wdw.hi_rad), default=Z0_M)
