"""The CRAFT planner (the paper's §IV-B): :func:`build_plan`, the run along the route.

This module writes the route's steps: the initial stage, the unimanual primitive's steps, the
bimanual primitive and the hand swaps. The wrap's geometry (overshoot, arc, lift windows) is
:mod:`~craft_ui.planner.wrap`'s; a final connector's free end is
:mod:`~craft_ui.planner.free_end`'s.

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
  pulls out :data:`~craft_ui.planner.wrap.LAST_PULL_M` from the fixture before it lets go.
* A connector as the last item (unimanual, unsigned) takes the cable's free end, which the
  paper leaves open (see :meth:`~craft_ui.planner.free_end.FreeEnd.insert_end`).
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

import numpy as np
import numpy.typing as npt

from craft_ui.board import Z0_M, Board, FixtureType, Route
from craft_ui.errors import PlanError
from craft_ui.geometry import Grasp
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
from craft_ui.planner.footprints import FootprintGrid, board_footprints
from craft_ui.planner.free_end import FreeEnd
from craft_ui.planner.grasp import GraspSelector, segment_grasp
from craft_ui.planner.hold import MAX_HOLD_TURN_RAD, current_grasp, turns_from
from craft_ui.planner.params import PlannerParams
from craft_ui.planner.plan import Action, Plan, PlanInputs
from craft_ui.planner.swap import hand_swaps, side_arm
from craft_ui.planner.wrap import Wrap, overshoot_waypoints

LAST_WRAP_RAD = math.pi / 4.0
"""The turn about a route's last peg or C-clip, which has no P_{i+2} to turn towards."""

SWAP_RETREAT_M = 0.05
"""How far above the travel height a leader that has handed the cable over waits."""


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
        _xy_tuple(cable), params, tuple(_xy_tuple(v) for v in views), craft.free_end.next_look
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
        self.free_end = FreeEnd(params, writer, cable, views)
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
                self.free_end.insert_end(stop)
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
        wrap = Wrap(P_i, P_i1, d, e, a, s, r, z1, omega_rot, last=nxt is None)
        for wp in overshoot_waypoints(self.p, w, self.footprints, self.cable_r, wrap, skip):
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
        # (d) G̃4 by eq. 6 with the opposite sign.
        Gt4 = along(P_i1, e_phi, -sign_g * p.gamma_m)
        if w.holding[follow]:
            # DEVIATION (F1's clip, G_F still holding at M): the paper's G_F lets go and the
            # follower takes the cable again at G̃3, eq. 7's P̃_l on the straight cable from
            # M to G2. Where F1 is close to F0, G_F's grasp lies further along the cable
            # than M is from F0 (its 4.5 cm minimum), and the cable between them is held
            # in a bow. Let go, that bow springs and sweeps the stretch from M to G2 aside,
            # up to 5 cm off the straight line, often under the leader's arm, where the look
            # cannot see it (random tier-4 boards, seeds 2144, 2165, 2183 and 2185: the grasp
            # at P̃_l closed on nothing at step 13; on 2165 the cable, straight from M to G2
            # before the release, lay 22 mm from P̃_l and 7 mm above it after). G_F holds
            # the cable, pulled straight from M to the leader's G2; it loosens to a cage in
            # place and slides along it to G̃4 and grips there, with nothing to let go of
            # or look for, and no cable carried along as it goes.
            w.working_on(stop, "initial")  # G_F's loosening, as its release would have been
            w.act(follow, "GF", "cage")
            w.working_on(stop, "bimanual")
            w.add(follow, "Gt4", "slide", *Gt4, z2, phi, p.speed_m_s, holds_yaw=True)
            w.add(follow, "Gt4", "grip", *Gt4, z2, phi, p.speed_m_s)
        else:
            # (c) eq. 7: P̃_l = P_i + τ(G2 − P_i), the follower's grasp G̃3 near it.
            self._follower_grasp(P_i, z_i, G2, z2, "Gt3")
            w.add(follow, "Gt4", "move", *Gt4, z2, phi, p.speed_m_s, holds_yaw=True)
        # Both descend ω·h into the clip.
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
        # The open jaws rise from the cable just seated as slowly as they came down: at
        # the approach speed they dragged it up out of the slot (dev t4 s2165: seated 3 mm
        # deep at the release, 23 mm up, over the walls, once the follower had risen).
        w.release(follow, "Gt4", rise_m_s=p.insert_speed_m_s)

    def _follower_grasp(
        self,
        a: XY,
        z_a: float,
        b: XY,
        z_b: float,
        phase: str,
        action: Action = "grip",
    ) -> Grasp:
        """The follower takes the cable near P̃_l = a + τ(b − a) (eq. 7), the cable assumed
        straight from a (height z_a) to b (z_b); its height is read off that segment, which
        the grasp's steps carry as their look line (:class:`Step`)."""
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
        line = ((a[0], a[1], z_a), (b[0], b[1], z_b))
        z = z_a + t * (z_b - z_a)
        w.grasp(w.follow, phase, (gx, gy), z, grasp.cable_yaw_rad, action, look_line_m=line)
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
