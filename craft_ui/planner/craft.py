"""The CRAFT planner (the paper's §IV-B): :func:`build_plan`.

A plan is built item by item along the route:

* **Initial stage (IV-B.1).** G_F grips the traced cable at arc length d(F0,F1)/2, G_L cages
  it at d(F0,F1) + d(F1,F2)/2, both across the cable; G_F carries its point to the midpoint
  M of F0–F1 while G_L routes F1 with F1's primitive; then G_F releases (within F1's arc
  where a wrap of 180° or more comes round to the stretch G_F holds, see
  :meth:`_Craft.unimanual`).
* **Unimanual primitive (2.1, eqs. 1–5)** for pegs and C-clips, with the four fixes of
  notes/primitive.md, each marked ``DEVIATION`` where it is made.
* **Step (f)**: the next item's primitive starts where this one ended, G0 := G5 (and
  P_i := P_{i+1}); that *is* the repetition "starting with a move to the new position G′1".
* **Bimanual primitive (2.2, eqs. 6–7)** for U- and Y-clips: the follower's grasp comes from
  a :data:`~craft_ui.planner.grasp.GraspSelector`.
* **Hand swap (2.3)** at the boundaries :func:`~craft_ui.planner.swap.hand_swaps` finds, and
  where the next fixture lies on the other arm's side (:func:`~craft_ui.planner.swap.side_arm`).

Readings the paper leaves open, decided here:

* P_i of F1's primitive is M, not F0: G_F pins the cable there, so the cable from M on
  behaves as if anchored at M; with P_i = F0, eq. 1 (λ = 0.5) would put G1 on top of G_F.
  M is held at the connector's height h(F0).
* h in eqs. 1 and 6 is the current fixture's height (``board.geometry_of``), r its radius.
* A last item has no P_{i+2}: the cable wraps the fixture by ``LAST_WRAP_RAD`` in its routed
  direction (eq. 8's θ_r = 0 there would leave it touching at a tangent), and the leader
  pulls out ``LAST_PULL_M`` from the fixture before it lets go.
* A connector as the last item (unimanual, unsigned) takes the cable's free end, which the
  paper leaves open (see :meth:`_Craft.insert_end`).
* U/Y-clip yaw φ is a slot axis, defined modulo 180°: of φ and φ + 180° we use the one for
  which eq. 6 puts the leader on the far side of the clip from P_i (otherwise the cable would
  double back through the slot). The grippers' yaw in the primitive is the fixture's φ.
* The two grippers' final ω·h descent into a U/Y-clip alternates between them in
  ``insert_stages`` stages (leader, follower, leader, …): a Step is one arm's command, and
  alternating short stages keeps the span over the slot level, as a joint descent would.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from craft_ui.board import Z0_M, Board, FixtureType, Route
from craft_ui.errors import PlanError
from craft_ui.geometry import Grasp, arc_lengths, point_at_arc, points_at_arcs
from craft_ui.planner._steps import (
    XY,
    StepWriter,
    Stop,
    along,
    as_polyline,
    dist,
    gripper_sign,
    heading,
    heading_from,
    initial_grasps,
    initial_midpoint,
    route_stops,
    unit_from,
)
from craft_ui.planner.difficulty import difficulty
from craft_ui.planner.footprints import Footprint, FootprintGrid, board_footprints
from craft_ui.planner.grasp import GraspSelector, segment_grasp
from craft_ui.planner.hold import MAX_HOLD_TURN_RAD, current_grasp, turns_from
from craft_ui.planner.params import PlannerParams
from craft_ui.planner.plan import Action, Arm, Plan, PlanInputs
from craft_ui.planner.swap import hand_swaps, side_arm

ARC_STEP_RAD = math.pi / 4.0
"""Largest angle between consecutive G4→G5 arc waypoints (fix 4 asks ≤ 90°; we use 45°)."""

CROSS_LIFT_M = 0.02
"""Height of the gripper over the cable's own incoming stretch in a wrap of 180° or more: a
5 mm cable on the board and the closed jaws reaching 8 mm below the TCP, with room to spare."""

CROSS_CLEAR_M = 0.015
"""Half the jaws' length along the arc (10 mm) and 5 mm more, each side of that stretch."""

LAST_WRAP_RAD = math.pi / 4.0
"""The turn about a route's last peg or C-clip, which has no P_{i+2} to turn towards."""

LAST_PULL_M = 0.03
"""How far the leader pulls out from a route's last peg or C-clip before it lets go."""

SHORTEN_STEPS = 8
"""Overshoot shortening tries R4 at 8/8, 7/8, … 0/8 of the way from its floor to nominal."""

MAX_FETCHES = 3
"""How many times the free end is fetched closer (each time seen again) before it is taken
wherever the last look expects it."""

SWEEP_CLEAR_M = 0.008
"""Clearance of the cable over a fixture the arc sweeps it across: above the fixture's top,
and around its footprint (bounding circle) in the angle the lift lasts."""


class _Wrap(NamedTuple):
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


class _Waypoint(NamedTuple):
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


class _FetchPoint(NamedTuple):
    """Where an arm takes the cable to fetch its free end (board frame)."""

    xy: XY
    from_end_m: float
    """How far from the free end along the cable."""
    tangent: npt.NDArray[np.float64]
    """The cable's unit direction there, shape (2,)."""


SWAP_RETREAT_M = 0.05
"""How far above the travel height a leader that has handed the cable over waits."""

END_GRIP_M = 0.025
"""How far from its free end the leader pinches the cable to put the end into a socket."""

FETCH_MARGIN_M = 0.04
"""A traced cable point is taken as in reach when this much around it is."""

FETCH_FROM_END_M = 0.08
"""Before a final connector, the cable is fetched toward the socket by the point this far
from its free end (or further, where the trace saw that out of reach)."""


def build_plan(
    board: Board,
    route: Route,
    initial_cable: npt.ArrayLike,
    params: PlannerParams = PlannerParams(),  # noqa: B008 (frozen, validated once)
    grasp_selector: GraspSelector | None = None,
    free_end_views: Sequence[npt.ArrayLike] = (),
) -> Plan:
    """The CRAFT plan for ``route`` on ``board``. Pure and deterministic.

    Args:
        board: the board (fixtures, placement, reach envelope, fixture sizes).
        route: the route C, parsed against ``board``.
        initial_cable: the traced cable, an (N, 2) board-frame polyline starting at F0.
        params: Table I and motion settings.
        grasp_selector: the follower's grasp for the bimanual step (c) and the hand swap,
            from P̃_l; None predicts it on the straight segment (:func:`segment_grasp`).
        free_end_views: for a final connector, the cable as seen (each (N, 2) board frame
            from F0) when the route reached it, then after each fetch of the free end that
            the views before asked for: where the end really lies, which the route's motions
            have moved from where ``initial_cable`` saw it. View k shapes only the steps
            after the k-th look (``Plan.inputs.next_look_step`` is where the next look is
            wanted, if one is); none: those steps are planned from ``initial_cable``, as a
            guess.

    Raises:
        PlanError: a route of F0 alone, a cable too short for the initial grasps, or a
            waypoint outside the reach envelope that shortening cannot fix (the message
            names the fixture).
    """
    diff = difficulty(board, route)
    stops = route_stops(board, route, diff)
    cable = as_polyline(initial_cable)
    w = StepWriter(board, params, stops)
    grasp_f, grasp_l = initial_grasps(stops, cable, w.graspable)
    views = [as_polyline(v) for v in free_end_views]
    craft = _Craft(board, params, w, stops, grasp_selector, cable, views)
    craft.run(grasp_f, grasp_l)
    plan = w.plan(route, "craft", diff)
    if grasp_selector is not None:
        return plan  # planned from a selector's grasps, which its inputs do not record
    inputs = PlanInputs(
        _xy_tuple(cable), params, tuple(_xy_tuple(v) for v in views), craft.next_look
    )
    return dataclasses.replace(plan, inputs=inputs)


def _xy_tuple(p: npt.NDArray[np.float64]) -> tuple[tuple[float, float], ...]:
    return tuple((float(x), float(y)) for x, y in p)


class _Craft:
    """One planning run: the route's stops and the writer, the leader's cable state."""

    def __init__(
        self,
        board: Board,
        params: PlannerParams,
        writer: StepWriter,
        stops: list[Stop],
        grasp_selector: GraspSelector | None,
        cable: npt.NDArray[np.float64],
        views: list[npt.NDArray[np.float64]],
    ) -> None:
        self.p = params
        self.w = writer
        self.stops = stops
        self.selector = grasp_selector
        self.cable_r = board.cable.radius_m
        self.cable = cable  # as traced before the run: where the free end is expected
        self.views = views  # as seen before a final connector and after its fetches
        self.next_look: int | None = None
        self.footprints = FootprintGrid(board_footprints(board))
        self.w.notes.append(
            f"{writer.lead} arm leads: F1 is on its side of the robot "
            f"(the right arm works the robot's -y half)"
        )

    # -- the route -------------------------------------------------------------------

    def run(self, grasp_f: Grasp, grasp_l: Grasp) -> None:
        w, stops = self.w, self.stops
        swaps = {t.after_item: t.reason for t in hand_swaps(stops, self.p.swap_turn_deg)}
        f1 = stops[1]
        # Initial stage (IV-B.1): both grippers take the cable, G_F pins it at M.
        w.working_on(f1, "initial")
        gf = w.follow
        w.grasp(gf, "GF", grasp_f.xy_board_m, Z0_M, grasp_f.cable_yaw_rad, "grip")
        w.grasp(w.lead, "G0", grasp_l.xy_board_m, Z0_M, grasp_l.cable_yaw_rad, "cage")
        m_xy, m_z = initial_midpoint(stops)
        w.add(gf, "GF", "move", *m_xy, m_z, heading_from(stops[0].xy, f1.xy), self.p.speed_m_s)
        # P_i of F1 is M (see the module docstring), held at h(F0).
        p_i, z_i = m_xy, m_z
        for k in range(1, len(stops)):
            stop = stops[k]
            nxt = stops[k + 1] if k + 1 < len(stops) else None
            if stop.fixture.type.bimanual:
                self.bimanual(p_i, z_i, stop)
            elif stop.fixture.type is FixtureType.CONNECTOR:
                self.insert_end(stop)
            else:
                self.unimanual(p_i, stop, nxt)
            if k == 1 and w.holding[gf]:
                w.working_on(f1, "initial")
                w.release(gf, "GF")  # "Then, G_F releases the cable"
            if nxt is None:
                w.release(w.lead, "release")  # the end of the route
            else:
                self.maybe_swap(stop, nxt, swaps.get(k))
            p_i, z_i = stop.xy, Z0_M

    def maybe_swap(self, done: Stop, nxt: Stop, reason: str | None) -> None:
        """A hand swap before ``nxt`` where a trigger of the paper asks for one, unless it
        would give the cable to the arm on the wrong side of ``nxt``; and one where the
        leader is on the wrong side (see :mod:`craft_ui.planner.swap`)."""
        w = self.w
        want = side_arm(w.reach, nxt, self.p.side_band_m)
        wrist = self._wrist_turn(done, nxt)
        if wrist is not None and want == w.lead:
            # The other hand cannot take it there: it holds the cable while the leader lets
            # go and takes it afresh (two hand swaps), so the leader's wrist starts again.
            w.notes.append(f"{wrist}: the {w.lead} arm regrasps (two hand swaps)")
            self.hand_swap(done, nxt)
            self.hand_swap(done, nxt)
            return
        reason = reason or wrist
        if reason is not None and want == w.lead:
            w.notes.append(
                f"{reason}: skipped, fixture {nxt.fixture.id} (item {nxt.k}) lies beyond the "
                f"mid-plane band on the {w.lead} arm's side"
            )
        elif reason is not None or (want is not None and want != w.lead):
            w.notes.append(
                reason
                or f"hand swap after item {done.k} (fixture {done.fixture.id}): fixture "
                f"{nxt.fixture.id} (item {nxt.k}) lies on the {want} arm's side of the robot"
            )
            self.hand_swap(done, nxt)

    def _wrist_turn(self, done: Stop, nxt: Stop) -> str | None:
        """Why the leader must let go of the cable before ``nxt`` for its wrist, or None.

        Ours, not the paper's: the leader's jaws turn with every wrap since its grasp, and
        no grasp yaw lets one hold turn by more than
        :data:`~craft_ui.planner.hold.MAX_HOLD_TURN_RAD` (the wrist's last joint turns
        them); where ``nxt``'s wrap (eq. 5's rotation, −s·θ_r) would take the hold past that,
        the arm would run into the joint's limit in the arc (a tier-3 board: a left arm's
        hold turned 491°, failing at −385° in G5). A fresh grasp starts the turn again.
        """
        if nxt.fixture.type.bimanual or nxt.fixture.type is FixtureType.CONNECTOR:
            return None
        w = self.w
        grasp = current_grasp(w.steps, w.lead)
        if grasp is None:
            return None
        turns = turns_from(w.steps, grasp)
        ahead = turns[-1] - nxt.sign * math.radians(nxt.turn_deg)
        span = max(*turns, ahead) - min(*turns, ahead)
        if span <= MAX_HOLD_TURN_RAD:
            return None
        return (
            f"hand swap after item {done.k} (fixture {done.fixture.id}): with {nxt.where}'s "
            f"wrap the {w.lead} arm's jaws would turn {math.degrees(span):.0f}° in one hold, "
            f"more than its wrist can ({math.degrees(MAX_HOLD_TURN_RAD):.0f}°)"
        )

    def _leader_xy(self) -> XY:
        pose = self.w.pose[self.w.lead]
        assert pose is not None
        return (pose.x_m, pose.y_m)

    # -- eq. 1 ---------------------------------------------------------------------------

    def g1(self, p_i: XY, stop: Stop) -> tuple[XY, float]:
        """(a) G1 = P_i + λ d(P_i, P_{i+1}) unit(G0 − P_i), at z0 + ωh (eq. 1)."""
        d = dist(p_i, stop.xy)
        g0 = self._leader_xy()
        G1 = along(p_i, unit_from(p_i, g0, fallback=unit_from(p_i, stop.xy)), self.p.lam * d)
        return G1, Z0_M + self.p.omega * stop.geometry.height_m

    # -- 2.1 unimanual -----------------------------------------------------------------

    def unimanual(self, P_i: XY, stop: Stop, nxt: Stop | None) -> None:
        """Eqs. 1–5 around a peg or C-clip ``stop`` = P_{i+1}, towards ``nxt`` = P_{i+2}."""
        w, p = self.w, self.p
        w.working_on(stop, "unimanual")
        lead = w.lead
        P_i1 = stop.xy
        s = stop.sign
        r = stop.geometry.radius_m
        d = dist(P_i, P_i1)
        e = unit_from(P_i, P_i1)  # ê = unit(P_{i+1} − P_i)
        # (a) eq. 1: slide towards P_i, lifting the cable over the fixtures.
        G1, z1 = self.g1(P_i, stop)
        w.add(lead, "G1", "slide", *G1, z1, heading_from(P_i, G1), p.speed_m_s)
        # (b) eq. 2. DEVIATION (fix 1): the paper leaves the side of n_{r+1} open. The cable
        # must pass on the side opposite the peg: n_{r+1} = s·(ẑ × ê), the left normal of
        # P_i→P_{i+1} for '+' (clockwise, peg on the traveller's right), the right for '-'.
        n_r1 = (-s * e[1], s * e[0])
        P_r1 = along(P_i1, n_r1, p.mu * r)
        a = unit_from(P_i, P_r1)
        G2 = along(P_i, a, p.sigma * dist(P_i, G1))
        w.add(lead, "G2", "move", *G2, z1, heading(a), p.speed_m_s)
        # (e) eq. 5. DEVIATIONS (fixes 2 and 3): the printed θ = atan2(u×v, u·v) is the angle
        # from u to v, which turns the gripper away from P_{i+2}; we rotate by the angle from
        # v to u instead, unwrapped in the wrap direction (atan2 takes the short way, wrong
        # for turns ≥ 180°): omega_rot = −s·ψ with ψ = θ_r, the required wrap, from the route.
        # v = G4 − P_{i+1} ∥ ê, so ψ is simply the planned turn at P_{i+1}. DEVIATION (last
        # item): with no P_{i+2}, the paper's cable would continue straight and leave the
        # fixture touching it at a tangent, which the slack tail undoes once the leader lets go
        # (tier1_pegs, tier3_loop: 16–23 mm off); it turns LAST_WRAP_RAD round it instead.
        psi = math.radians(stop.turn_deg) if nxt is not None else LAST_WRAP_RAD
        omega_rot = -s * psi / p.m
        # (c), (d) and the arc: eqs. 3–5, shortened if the overshoot leaves the reach envelope.
        # The arc aims the cable at P_{i+2}: that one is the next primitive's to route.
        skip = {stop.fixture.id} | ({nxt.fixture.id} if nxt is not None else set())
        wrap = _Wrap(P_i, P_i1, d, e, a, s, r, z1, omega_rot, last=nxt is None)
        for wp in self._overshoot_waypoints(wrap, skip):
            if wp.crosses and w.holding[w.follow]:
                # DEVIATION (initial loop): on F1 the incoming stretch does not lie on the
                # board: G_F holds it up at M, h(F0) high, its gripper standing on the ray
                # the arc crosses, d(M, F1) − R4 from the crossing (14 mm on a tier-3
                # board, random_t3_s4113). Flown over at CROSS_LIFT_M, the leader's cage ran
                # into G_F's and pushed its jaw open ("the other gripper dropped the cable"
                # in G5); flown over G_F's gripper, the stretch to the leader rose over the
                # peg's top and the wrap slipped off. The paper's "then G_F releases" comes
                # here instead, the cable wrapped more than 100° round F1 by then: released, the
                # stretch from F0 falls to the board and G_F rises out of the way.
                w.working_on(stop, "initial")
                w.release(w.follow, "GF")
                w.working_on(stop, "unimanual")
            w.add(lead, wp.phase, wp.action, wp.x_m, wp.y_m, wp.z_m, wp.yaw_rad, p.speed_m_s)

    def _obstacles(self, around: XY, reach_m: float, skip: set[int]) -> list[Footprint]:
        """The fixtures other than ``skip`` whose footprints come within ``reach_m`` of
        ``around`` (and some beyond it), in the board's order."""
        near = self.footprints.near(around, reach_m + self.footprints.max_radius_m)
        return [f for f in near if f.fixture_id not in skip]

    def _overshoot_waypoints(self, wrap: _Wrap, skip: set[int]) -> list[_Waypoint]:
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
        p, w = self.p, self.w
        P_i, P_i1, d, e, a, s, r, z3, omega_rot, last = wrap
        R4_paper = (p.alpha * p.beta - 1.0) * d
        R4_nom = max(R4_paper, p.mu * r)
        R4_min = min(R4_paper, p.mu * r)
        wrap_r = r + self.cable_r
        # R4 ≤ R4_nom: the fixtures the nominal orbit's sweep can reach are all there are.
        obstacles = self._obstacles(P_i1, R4_nom + SWEEP_CLEAR_M, skip)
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
            out = [_Waypoint("G3", "slide", G3[0], G3[1], z3, heading(a))]
            if not last:
                out.append(_Waypoint("G4", "move", G3[0], G3[1], Z0_M, heading(a)))
            base = heading(e)
            windows, sweep_notes = self._sweep_lifts(wrap, obstacles, base, R4)
            z4 = _lift_at(0.0, windows)
            out.append(
                _Waypoint("G4", "move", G4[0], G4[1], z4, self._tangent_yaw(base, R4, s, wrap_r))
            )
            # (e) eq. 5, G5 = P_{i+1} + R(omega_rot)(G4 − P_{i+1}). DEVIATION (fix 4): the
            # straight chord G4→G5 cuts through the peg once the rotation is ≳ 160°; the
            # gripper moves on the arc of radius R4 about P_{i+1}, waypoints ≤ 45° apart.
            cross_rad = _crossing_rad(R4)
            for turn, z in self._arc_samples(omega_rot, R4, p.mu * r, windows):
                ang = base + turn
                G = (P_i1[0] + R4 * math.cos(ang), P_i1[1] + R4 * math.sin(ang))
                yaw = self._tangent_yaw(ang, R4, s, wrap_r)
                crosses = abs(turn) >= cross_rad - 1e-9
                out.append(_Waypoint("G5", "move", G[0], G[1], z, yaw, crosses))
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
                out.append(_Waypoint("pull", "grip", g5.x_m, g5.y_m, g5.z_m, g5.yaw_rad))
                out.append(_Waypoint("pull", "move", G[0], G[1], g5.z_m, g5.yaw_rad))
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
        self, wrap: _Wrap, obstacles: list[Footprint], base: float, R4: float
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
        h_wrap = self.w.stop.geometry.height_m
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

    @staticmethod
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

    @staticmethod
    def _tangent_yaw(ang: float, R: float, s: int, wrap_r: float) -> float:
        """Cable direction at a gripper R from the peg at polar angle ``ang``: the cable leaves
        the peg (wrapped at ``wrap_r``) tangentially, with the peg on its right for '+'."""
        return ang - s * math.asin(min(1.0, wrap_r / R)) if R > 0.0 else ang

    def insert_end(self, stop: Stop) -> None:
        """A connector as the last item: the cable's free end goes into its socket.

        DEVIATION: the paper names the connector an end point routed unimanually but gives
        no motion for it, and the leader's cage is wherever the last primitive left it along
        the cable, often tens of centimetres short of the free end (sliding the cage on
        along the cable does not help: the cable slides through the low-friction cage
        rather than being dragged straight across the board, and the cage runs off the
        end). So the leader lets go; the end is fetched toward the socket (:meth:`_fetch_end`)
        and taken :data:`END_GRIP_M` from its end (a grasp with ``from_end_m``: the backend
        finds the end), carried over the socket pointing in (along −yaw of the connector,
        whose socket opens along +yaw) and lowered into the slot, the end at the socket's
        centre. The arm on the connector's side of the robot does it, if either must.

        The route's motions move the tail from where the first trace saw it, so these steps
        are meant to be planned again from views of the cable (``self.views``): the first
        before the leader lets go, the next after each fetch (:meth:`_seen_end`); in the
        band about the mid-plane the first view picks the arm that reaches nearer the end.
        ``self.next_look`` is the step the next view is wanted before.
        """
        w, p = self.w, self.p
        w.working_on(stop, "unimanual")
        views = self.views
        if not views:
            self.next_look = len(w.steps)  # look at the cable before anything moves
        w.release(w.lead, "end")
        arm = side_arm(w.reach, stop, p.side_band_m)
        why = f"{stop.where} lies on its side of the robot"
        if arm is None and views:
            # Either arm can plug it in: the one that can take the cable nearest its end.
            other: Arm = "left" if w.lead == "right" else "right"
            arm = min((w.lead, other), key=lambda a: self._fetch_point(a, views[0]).from_end_m)
            why = "it reaches the cable nearer its free end"
        arm = arm or w.lead
        if arm != w.lead:
            w.notes.append(f"the {arm} arm takes the free end: {why}")
            w.lead = arm
        phi = stop.fixture.yaw_rad
        a = (math.cos(phi), math.sin(phi))
        S = along(stop.xy, a, END_GRIP_M)
        guess = self._seen_end(arm, S) if views else self._fetch_end(arm, S, self.cable, None)
        w.grasp(arm, "end", guess, Z0_M, heading_from(S, guess), "grip", from_end_m=END_GRIP_M)
        yaw_in = phi + math.pi  # the end points into the socket
        v = p.approach_speed_m_s
        w.add(arm, "end", "move", *guess, w.z_travel, yaw_in, v, holds_yaw=True)
        w.add(arm, "G2", "move", *S, w.z_travel, yaw_in, v, holds_yaw=True)
        z_over = Z0_M + stop.geometry.height_m + 0.01
        w.add(arm, "G2", "move", *S, z_over, yaw_in, v, holds_yaw=True)
        w.add(arm, "insert", "move", *S, Z0_M, yaw_in, p.insert_speed_m_s, holds_yaw=True)

    def _seen_end(self, arm: Arm, toward: XY) -> XY:
        """Where ``arm`` will take the free end, as the views of the cable show it: where it
        lies, once a view shows it in ``arm``'s comfortable reach; until then each view
        fetches it closer (:meth:`_fetch_end`), and the next look is wanted after the last
        fetch, up to :data:`MAX_FETCHES` of them (a fetch that took the cable far from its
        end leaves the end anywhere that far around the drop)."""
        guess = toward  # (there is always a view: the loop sets it)
        for k, view in enumerate(self.views):
            pt, back, _ = self._fetch_point(arm, view)
            if back <= END_GRIP_M:
                self.w.notes.append(
                    f"the free end lies in the {arm} arm's reach: taken where it lies"
                )
                return pt
            guess = self._fetch_end(arm, toward, view, arm)
            if k == len(self.views) - 1 and k + 1 < MAX_FETCHES:
                self.next_look = len(self.w.steps)
        return guess

    def _comfortable(self, pt: XY, arm: Arm | None = None) -> bool:
        """In reach at the board with :data:`FETCH_MARGIN_M` to spare all around (a traced
        point is only where the cable was); of ``arm`` alone where it is given."""
        m = FETCH_MARGIN_M
        reach = self.w.reach
        return all(
            (
                reach.contains(pt[0] + dx, pt[1] + dy, Z0_M)
                if arm is None
                else reach.arm_contains(arm, pt[0] + dx, pt[1] + dy, Z0_M)
            )
            for dx, dy in ((0, 0), (m, 0), (-m, 0), (0, m), (0, -m))
        )

    def _fetch_point(
        self, arm: Arm | None, cable: npt.NDArray[np.float64], from_end_m: float = END_GRIP_M
    ) -> _FetchPoint:
        """The point of ``cable`` nearest its free end, ``from_end_m`` or further from it, in
        comfortable reach (of ``arm``, or of either arm where None): (point, its distance
        from the end along the cable, the cable's direction there); the cable's start where
        no point is."""
        cum = arc_lengths(cable)
        length = float(cum[-1])
        backs = [min(from_end_m, length)]
        while backs[-1] < length:
            backs.append(min(backs[-1] + 0.01, length))
        # Every candidate at once (a few hundred along a 1.5 m cable), then the first that
        # is in reach; only that one's tangent is needed.
        candidates = points_at_arcs(cable, [length - b for b in backs], cum_m=cum)
        back = backs[-1]
        for b, (x, y) in zip(backs, candidates.tolist(), strict=True):
            if self._comfortable((x, y), arm):
                back = b
                break
        pt_a, tan = point_at_arc(cable, length - back, cum_m=cum)
        return _FetchPoint((float(pt_a[0]), float(pt_a[1])), back, tan)

    def _fetch_end(
        self, arm: Arm, toward: XY, cable: npt.NDArray[np.float64], by: Arm | None
    ) -> XY:
        """Bring the free end near ``toward`` and say where to look for it.

        The route's motions drag the tail about, so the end is seldom where the trace saw
        it, and may lie out of reach. ``arm`` takes the cable :data:`FETCH_FROM_END_M` from
        its end, or further where the trace saw that out of reach (the nearest point that
        was comfortably in reach; a grasp with ``from_end_m``, so it is found wherever it
        lies now), carries it at the travel height toward ``toward`` by as much cable as lies
        beyond it and 5 cm (at most all the way), the end pointing back the way it came, and
        lets go; the tail then lies behind it. ``cable`` is where it looks (the trace, or
        the cable as seen); ``by``, whose reach counts (either arm's where None: a trace
        says little of where the cable lies by now)."""
        w, p = self.w, self.p
        pt, back, tan = self._fetch_point(by, cable, FETCH_FROM_END_M)
        yaw = math.atan2(float(tan[1]), float(tan[0]))
        if not self._comfortable(pt, by) or not self._takes(arm, pt, toward, yaw):
            pt = self._into_reach(pt, toward, arm, yaw)
        d = min(back + 0.05, dist(pt, toward))
        drop = along(pt, unit_from(pt, toward), d)
        w.grasp(arm, "fetch", pt, Z0_M, yaw, "grip", from_end_m=back)
        v = p.approach_speed_m_s
        # The end trails straight behind: turned with the cable instead, the tunnel swung the
        # tail round past the socket, out of reach.
        trail = heading_from(drop, pt)
        w.add(arm, "fetch", "move", *pt, w.z_travel, trail, v, holds_yaw=True)
        w.add(arm, "fetch", "move", *drop, w.z_travel, trail, v, holds_yaw=True)
        w.add(arm, "fetch", "move", *drop, Z0_M, trail, v, holds_yaw=True)
        w.release(arm, "fetch")
        return self._into_reach(along(drop, unit_from(drop, pt), min(back, d)), toward, arm)

    def _takes(self, arm: Arm, c: XY, toward: XY, yaw: float | None = None) -> bool:
        """Whether ``arm`` takes the cable at ``c`` and carries it off toward ``toward``:
        on the board and at the travel height, with its jaws along that way (and at
        ``yaw``, the cable's there, if given)."""
        w = self.w
        yaws = [heading_from(c, toward)] + ([] if yaw is None else [yaw])
        return w.in_reach(c[0], c[1], w.z_travel) and all(
            w.reaches(arm, c[0], c[1], z, y) for z in (Z0_M, w.z_travel) for y in yaws
        )

    def _into_reach(self, pt: XY, toward: XY, arm: Arm, yaw: float | None = None) -> XY:
        """``pt``, or the point nearest it on the way to ``toward`` that ``arm`` takes the
        cable at (a waypoint must be in its reach; :meth:`_takes`)."""
        d = dist(pt, toward)
        n = max(1, math.ceil(d / 0.01))
        for q in range(n + 1):
            c = along(pt, unit_from(pt, toward), d * q / n)
            if self._takes(arm, c, toward, yaw):
                return c
        return toward

    # -- 2.2 bimanual ----------------------------------------------------------------

    def bimanual(self, P_i: XY, z_i: float, stop: Stop) -> None:
        """Eqs. 6–7 for a U- or Y-clip ``stop`` = P_{i+1} with orientation φ."""
        w, p = self.w, self.p
        w.working_on(stop, "bimanual")
        lead, follow = w.lead, w.follow
        P_i1 = stop.xy
        h = stop.geometry.height_m
        phi = stop.fixture.yaw_rad
        # (a) as in the unimanual primitive.
        G1, z1 = self.g1(P_i, stop)
        w.add(lead, "G1", "slide", *G1, z1, heading_from(P_i, G1), p.speed_m_s)
        # (b) eq. 6: G2 = P_{i+1} + sign(gripper)·γ·(cos φ, sin φ), at z0 + ωh.
        sign_g = gripper_sign(lead)
        e_phi = (math.cos(phi), math.sin(phi))
        # DEVIATION: φ is a slot axis (mod 180°); take the representative that puts the
        # leader on the far side of the clip from P_i.
        if sign_g * (e_phi[0] * (P_i1[0] - P_i[0]) + e_phi[1] * (P_i1[1] - P_i[1])) < 0.0:
            e_phi = (-e_phi[0], -e_phi[1])
        G2 = along(P_i1, e_phi, sign_g * p.gamma_m)
        z2 = Z0_M + p.omega * h
        w.add(lead, "G2", "move", *G2, z2, phi, p.speed_m_s, holds_yaw=True)
        # (c) eq. 7: P̃_l = P_i + τ(G2 − P_i), then the follower's grasp G̃3 near it.
        pinned = w.holding[follow]
        if pinned:  # G_F still pins the cable at M (F1 is a clip): the initial
            w.working_on(stop, "initial")  # stage's release, before its grasp G̃3 (which a
            w.release(follow, "GF")  # run-time refiner finds as the follower's first phase)
            w.working_on(stop, "bimanual")
        # (d) G̃4 by eq. 6 with the opposite sign, then both descend ω·h into the clip.
        Gt4 = along(P_i1, e_phi, -sign_g * p.gamma_m)
        # DEVIATION (F1's short span): eq. 7 puts P̃_l τ(d + γ) from P_i, past G̃4 (d − γ
        # from it, the slot along the span) wherever d = d(P_i, P_{i+1}) < γ(1 + τ)/(1 − τ),
        # 16 cm by default: nearly always for F1, whose P_i is M, half of d(F0, F1) away.
        # Gripping there, the follower carried its grasp back to G̃4 by (1 + τ)γ − (1 − τ)d,
        # 4 cm with F1 6 cm from M, pushing that much cable into the span behind it, which
        # for F1 hangs from F0's raised exit where G_F (this arm) had just let it go: it
        # stood up in a loop behind the follower's jaws and came out of the slot with them
        # as they rose from the released cable (a random tier-2 board, seed 4308). Taking
        # the cable nearer P_i instead looks for it where G_F has just let it drop (a
        # seed-4321 tier-3 board: the look found another stretch). So for F1, where G̃4 lies
        # behind P̃_l, the follower cages the cable at P̃_l, slides back along it to G̃4
        # (feeding none back) and grips there. A later clip's span behind lies on the board
        # from the previous fixture, where a few centimetres fed back lie flat: eq. 7 as
        # printed there.
        back = pinned and _foot_fraction(P_i, G2, Gt4) < p.tau
        self._follower_grasp(P_i, z_i, G2, z2, "Gt3", action="cage" if back else "grip")
        w.add(
            follow, "Gt4", "slide" if back else "move", *Gt4, z2, phi, p.speed_m_s, holds_yaw=True
        )
        if back:
            w.add(follow, "Gt4", "grip", *Gt4, z2, phi, p.speed_m_s)
        # DEVIATION (simultaneous descent): the paper lowers both grippers together; a Step
        # is one arm's command, so the ω·h descent alternates leader and follower in
        # ``insert_stages`` equal stages. The cable over the slot then never tilts by more
        # than ω·h / insert_stages, and stays over the slot instead of being dragged across
        # a wall by the gripper that went down first.
        n = int(p.insert_stages)
        for q in range(1, n + 1):
            z = Z0_M + p.omega * h * (n - q) / n  # exactly z0 at the last stage
            w.add(lead, "insert", "move", *G2, z, phi, p.insert_speed_m_s, holds_yaw=True)
            w.add(follow, "insert", "move", *Gt4, z, phi, p.insert_speed_m_s, holds_yaw=True)
        w.release(follow, "Gt4")

    def _follower_grasp(
        self, a: XY, z_a: float, b: XY, z_b: float, phase: str, action: Action = "grip"
    ) -> Grasp:
        """The follower takes the cable near P̃_l = a + τ(b − a) (eq. 7), the cable assumed
        straight from a (height z_a) to b (z_b); its height is read off that segment."""
        w, p = self.w, self.p
        P_l = (a[0] + p.tau * (b[0] - a[0]), a[1] + p.tau * (b[1] - a[1]))
        if self.selector is None:
            grasp = segment_grasp(P_l, a, b)
        else:
            grasp = self.selector(np.array(P_l, dtype=np.float64))
        gx, gy = float(grasp.xy_board_m[0]), float(grasp.xy_board_m[1])
        if not (math.isfinite(gx) and math.isfinite(gy) and math.isfinite(grasp.cable_yaw_rad)):
            raise PlanError(f"{w.stop.where}: the grasp selector returned a non-finite grasp")
        t = _foot_fraction(a, b, (gx, gy))
        w.grasp(w.follow, phase, (gx, gy), z_a + t * (z_b - z_a), grasp.cable_yaw_rad, action)
        return grasp

    # -- 2.3 hand swap ---------------------------------------------------------------

    def _departure(self, stop: Stop, to: XY) -> XY:
        """Where the cable towards ``to`` leaves ``stop``: for a wrapped peg or C-clip the
        tangent point of the wrap circle (r + cable radius) from ``to``, with the fixture on
        the cable's right for '+' (left for '-'); the fixture itself otherwise."""
        C = stop.xy
        rho = stop.geometry.radius_m + self.cable_r
        D = dist(C, to)
        if not stop.sign or D <= rho:
            return C
        b = heading_from(C, to) + stop.sign * math.acos(rho / D)
        return (C[0] + rho * math.cos(b), C[1] + rho * math.sin(b))

    def hand_swap(self, done: Stop, nxt: Stop) -> None:
        """The leader pulls the cable out by ``swap_pull_m`` away from the fixture it just
        routed, the follower takes it as in step (c), the leader lets go; roles swap.

        The pull runs along the cable as it leaves the fixture (from the wrap's tangent point
        through the leader), so the cable slides straight through the leader's cage. Pulled
        radially from the fixture's centre instead, the cage dragged the departing cable
        sideways and lost it in simulation (tier3_loop after F2's 266° wrap, tier2_zigzag).

        DEVIATION (reach): a pull that would leave the envelope is shortened (to 3/4, 1/2,
        1/4 of it, or none at all).
        """
        w, p = self.w, self.p
        w.working_on(nxt, "hand_swap")
        lead = w.lead
        pose = w.pose[lead]
        assert pose is not None
        L = (pose.x_m, pose.y_m)
        out = unit_from(self._departure(done, L), L)
        for frac in (1.0, 0.75, 0.5, 0.25, 0.0):  # at 0 it is L, already in reach
            L2 = along(L, out, frac * p.swap_pull_m)
            if w.reaches(lead, L2[0], L2[1], pose.z_m, heading(out)):
                break
        if frac < 1.0:
            w.notes.append(
                f"{done.where}: hand-swap pull shortened from {p.swap_pull_m:.3f} to "
                f"{frac * p.swap_pull_m:.3f} m to stay in reach"
            )
        w.add(lead, "pull", "move", *L2, pose.z_m, heading(out), p.speed_m_s)
        # Eq. 7 on the cable's straight run: from where it leaves the fixture (the tangent
        # point of a wrapped peg, on the side its sign gives) to the leader. From the peg's
        # centre, the predicted grasp would miss the cable by up to (1 − τ)(r + cable radius).
        A = self._departure(done, L2)
        self._follower_grasp(A, Z0_M, L2, pose.z_m, "Gt3", action="cage")
        # The new leader lifts the cable to the travel height right beside the old one
        # (G1): an open gripper waiting there would take the cable back between its fingers.
        w.release(lead, "release", above_m=SWAP_RETREAT_M)
        w.lead = w.follow


def _foot_fraction(a: XY, b: XY, q: XY) -> float:
    """Where the foot of ``q`` on the segment a→b lies, as a fraction of it in [0, 1]."""
    L2 = (b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2
    if L2 <= 0.0:
        return 0.0
    t = ((q[0] - a[0]) * (b[0] - a[0]) + (q[1] - a[1]) * (b[1] - a[1])) / L2
    return min(max(t, 0.0), 1.0)


def _crossing_rad(R4: float) -> float:
    """The turn from G4 at which an arc of radius ``R4`` comes within ``CROSS_CLEAR_M`` of
    the cable's incoming stretch (the ray from the fixture back towards P_i)."""
    return math.pi - math.asin(min(1.0, CROSS_CLEAR_M / R4))


def _lift_at(turn_rad: float, windows: list[_LiftWindow]) -> float:
    """z of the arc ``turn_rad`` from G4: the highest window over it, else the board."""
    return max((wdw.z_m for wdw in windows if wdw.lo_rad <= turn_rad <= wdw.hi_rad), default=Z0_M)
