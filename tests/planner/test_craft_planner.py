"""The CRAFT planner on hand-built boards: exact geometry of eqs. 1–7 (recomputed here
independently with NumPy), wrap sides, reach, hand swaps, determinism, errors."""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Any

import numpy as np
import pytest

from craft_ui.board import Board, Workspace, parse_route
from craft_ui.errors import ParamError, PlanError
from craft_ui.geometry import Grasp, rot2, winding_angle, wrap_pi
from craft_ui.planner import (
    GraspSelector,
    Plan,
    PlannerParams,
    Step,
    build_plan,
    build_plan_for_board,
    default_cable_lay,
    free_end_step,
    replan_free_end,
)
from craft_ui.planner.craft import LAST_WRAP_RAD
from craft_ui.planner.free_end import FETCH_FROM_END_M, MAX_FETCHES
from craft_ui.planner.wrap import CROSS_CLEAR_M, CROSS_LIFT_M, LAST_PULL_M, SWEEP_CLEAR_M
from tests.boards import make_board

P = PlannerParams()
PITCH = 0.0125


def xy(hole: tuple[int, int]) -> np.ndarray:
    return np.array([(hole[0] - 1) * PITCH, (hole[1] - 1) * PITCH])


def plan_of(
    board: Board,
    route: str,
    params: PlannerParams = P,
    grasp_selector: GraspSelector | None = None,
) -> Plan:
    return build_plan(
        board, parse_route(route, board.fixtures), default_cable_lay(board), params, grasp_selector
    )


def item_steps(plan: Plan, item: int, primitive: str | None = None) -> list[Step]:
    return [
        s for s in plan.steps if s.item == item and (primitive is None or s.primitive == primitive)
    ]


def pos(s: Step) -> np.ndarray:
    return np.array([s.pose.x_m, s.pose.y_m])


def expected_g(
    P_i: np.ndarray, P1: np.ndarray, G0: np.ndarray, s: int, psi: float, h: float, r: float
) -> dict[str, Any]:
    """Eqs. 1–5 with the four fixes of notes/primitive.md and the orbit floor (R4 at least
    μr, α − 1 and αβ − 1 scaled up alike), written independently."""
    d = np.linalg.norm(P1 - P_i)
    e = (P1 - P_i) / d
    G1 = P_i + P.lam * d * (G0 - P_i) / np.linalg.norm(G0 - P_i)
    n = s * np.array([-e[1], e[0]])  # fix 1: s·(ẑ × ê)
    Pr = P1 + P.mu * r * n
    a = (Pr - P_i) / np.linalg.norm(Pr - P_i)
    G2 = P_i + P.sigma * np.linalg.norm(G1 - P_i) * a
    widen = max(1.0, P.mu * r / ((P.alpha * P.beta - 1.0) * d))
    alpha = 1.0 + widen * (P.alpha - 1.0)
    beta = (1.0 + widen * (P.alpha * P.beta - 1.0)) / alpha
    G3 = P_i + alpha * d * a
    G4 = P_i + beta * np.linalg.norm(G3 - P_i) * e
    G5 = P1 + rot2(-s * psi / P.m) @ (G4 - P1)  # fixes 2, 3: from v to u, unwrapped
    return {"G1": G1, "G2": G2, "G3": G3, "G4": G4, "G5": G5, "n": n, "z_lift": P.omega * h}


# A straight run F0 → F1 → F2, then F3 placed so that the cable turns by ψ at F2.
TURNS = {45: (8, -8), 90: (0, -10), 135: (-8, -8), 180: (-10, 0), 270: (0, 10)}
"""ψ → hole offset of F3 from F2 for a '+' (clockwise) turn; mirrored in y for '-'."""


def turn_board(psi_deg: int, s: int) -> Board:
    dx, dy = TURNS[psi_deg]
    return make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (10, 20), None),
            (2, "peg", (22, 20), None),
            (3, "peg", (22 + dx, 20 + s * dy), None),
        ]
    )


@pytest.mark.parametrize("s", [1, -1])
def test_a_loop_at_f1_lets_go_at_m_before_the_arc_crosses_the_incoming_stretch(s: int) -> None:
    # F1 wrapped 270°: the arc crosses the ray from F1 back to M, where G_F holds the cable
    # up at h(F0) with its gripper, d(M, F1) − R4 = 14 mm from the crossing. Crossed with
    # G_F still there, the leader's cage ran into G_F's and pushed its jaw open
    # (random_t3_s4113); G_F lets go and rises out of the way first.
    board = make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (9, 20), None),
            (2, "peg", (9, 20 + s * 10), None),
            (3, "peg", (20, 20 + s * 10), None),
        ]
    )
    sg = "+" if s > 0 else "-"
    plan = plan_of(board, f"0, {sg}1, {sg}2, {sg}3")
    gf_arm = plan.steps[0].arm
    carry = next(t for t in plan.steps if t.arm == gf_arm and t.phase == "GF" and t.index > 2)
    M, P1 = pos(carry), xy((9, 20))
    release = next(t for t in plan.steps if t.arm == gf_arm and t.action == "release")
    assert (release.primitive, release.item, release.phase) == ("initial", 1, "GF")
    arc = [t for t in item_steps(plan, 1, "unimanual") if t.phase == "G5"]
    before = [t for t in arc if t.index < release.index]
    after = [t for t in arc if t.index > release.index]
    assert before and after, "G_F lets go within F1's arc"
    # Until then the leader keeps off the ray from F1 to M by more than CROSS_CLEAR_M...
    back = (M - P1) / np.linalg.norm(M - P1)
    for t in before:
        v = pos(t) - P1
        across = abs(float(back[0] * v[1] - back[1] * v[0]))
        assert float(np.dot(v, back)) < 0.0 or across >= CROSS_CLEAR_M - 1e-9
    # ... and G_F is up at the travel height before the leader comes round to M's side,
    # where it passes within a cage's reach of where G_F stood.
    up = plan.steps[release.index + 1]
    assert (up.arm, up.action) == (gf_arm, "move") and up.pose.z_m > carry.pose.z_m
    assert up.index < after[0].index
    assert min(float(np.linalg.norm(pos(t) - M)) for t in after) < 0.03
    # Item 2's loop has no G_F to let go of: its arc is written whole.
    assert sum(t.action == "release" and t.arm == gf_arm for t in plan.steps if t.item == 1) == 1


@pytest.mark.parametrize("s", [1, -1])
@pytest.mark.parametrize("psi_deg", sorted(TURNS))
def test_unimanual_exact_geometry_and_side(psi_deg: int, s: int) -> None:
    board = turn_board(psi_deg, s)
    sg = "+" if s > 0 else "-"
    plan = plan_of(board, f"0, {sg}1, {sg}2, {sg}3")
    steps = item_steps(plan, 2, "unimanual")
    # G0 of item 2 is where the leader ended item 1 (step (f)).
    first = plan.steps.index(steps[0])
    G0 = pos([t for t in plan.steps[:first] if t.arm == steps[0].arm][-1])
    P_i, P1 = xy((10, 20)), xy((22, 20))
    exp = expected_g(P_i, P1, G0, s, math.radians(psi_deg), 0.035, 0.010)
    by_phase: dict[str, list[Step]] = {}
    for t in steps:
        by_phase.setdefault(t.phase, []).append(t)
    assert [t.phase for t in steps[:4]] == ["G1", "G2", "G3", "G4"]
    assert {t.phase for t in steps} == {"G1", "G2", "G3", "G4", "G5"}
    for g in ("G1", "G2", "G3"):
        assert pos(by_phase[g][0]) == pytest.approx(exp[g], abs=1e-12)
    # G4: first straight down at G3 (the cable is laid beside the peg), then across to G4.
    assert len(by_phase["G4"]) == 2
    assert pos(by_phase["G4"][0]) == pytest.approx(exp["G3"], abs=1e-12)
    assert pos(by_phase["G4"][1]) == pytest.approx(exp["G4"], abs=1e-12)
    assert pos(by_phase["G5"][-1]) == pytest.approx(exp["G5"], abs=1e-12)
    assert [t.action for t in steps[:5]] == ["slide", "move", "slide", "move", "move"]
    # Heights: G1–G3 at z0 + ωh, G4 and G5 on the board, except where a wrap of 180° or
    # more carries the gripper over the cable's incoming stretch: the ray from the peg back
    # towards P_i, within μr on the routed side (n) and CROSS_CLEAR_M either side of that.
    for t in by_phase["G1"] + by_phase["G2"] + by_phase["G3"]:
        assert t.pose.z_m == pytest.approx(exp["z_lift"])
    e = (P1 - P_i) / np.linalg.norm(P1 - P_i)
    for t in by_phase["G4"] + by_phase["G5"]:
        back, side = float(np.dot(pos(t) - P1, -e)), float(np.dot(pos(t) - P1, exp["n"]))
        over = back > 0.0 and -CROSS_CLEAR_M - 1e-9 <= side <= P.mu * 0.010 + CROSS_CLEAR_M + 1e-9
        assert t.pose.z_m == (CROSS_LIFT_M if over else 0.0)
    # The lift is flown across the whole stretch: waypoints at both edges of the band.
    sides = [float(np.dot(pos(t) - P1, exp["n"])) for t in by_phase["G5"] if t.pose.z_m > 0.0]
    if psi_deg >= 180:
        assert sides and min(sides) == pytest.approx(-CROSS_CLEAR_M, abs=1e-12)
    if psi_deg > 180:
        assert max(sides) == pytest.approx(P.mu * 0.010 + CROSS_CLEAR_M, abs=1e-12)
    if psi_deg < 180:
        assert not sides
    # G2 lies on the side n_{r+1} = s·(ẑ × ê): left of P_i→P_{i+1} for '+', right for '-'.
    assert float(np.dot(pos(by_phase["G2"][0]) - P_i, exp["n"])) > 0.0
    rel = pos(by_phase["G2"][0]) - P_i
    assert np.sign(e[0] * rel[1] - e[1] * rel[0]) == s
    # Fix 4: the arc about the peg, radius R4 = (αβ − 1)d, waypoints ≤ 45° apart.
    R4 = (P.alpha * P.beta - 1.0) * 0.15
    arc = [pos(by_phase["G4"][-1])] + [pos(t) for t in by_phase["G5"]]
    for q in arc:
        assert np.linalg.norm(q - P1) == pytest.approx(R4, abs=1e-12)
    for q0, q1 in itertools.pairwise(arc):
        a0, a1 = math.atan2(*(q0 - P1)[::-1]), math.atan2(*(q1 - P1)[::-1])
        assert abs(wrap_pi(a1 - a0)) <= math.pi / 4 + 1e-12
    # The routed side: the G-waypoints wind about the peg clockwise (negative) for '+',
    # counter-clockwise for '-', by exactly π (past the peg) + ψ/m (eq. 5).
    chain = [P_i, *(pos(t) for t in steps if t.phase in ("G2", "G3", "G4", "G5"))]
    w = winding_angle(np.array(chain), P1)
    assert np.sign(w) == -s
    assert w == pytest.approx(-s * (math.pi + math.radians(psi_deg) / P.m), abs=1e-9)


def sweep_board(obstacle: str) -> Board:
    """turn_board(90, +1) with ``obstacle`` 53 mm from peg 2, 45° into its clockwise arc."""
    return make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (10, 20), None),
            (2, "peg", (22, 20), None),
            (3, "peg", (22, 10), None),
            (4, obstacle, (25, 17), None if obstacle == "peg" else 90.0),
        ]
    )


def test_the_arc_lifts_the_cable_over_a_lower_fixture_it_sweeps() -> None:
    board = sweep_board("connector")
    plan = plan_of(board, "0, +1, +2, +3")
    P1, obst = xy((22, 20)), xy((25, 17))
    g = board.geometry_of(4)
    rho = math.hypot(g.radius_m, g.length_m / 2.0)  # the connector's bounding circle
    D = float(np.linalg.norm(obst - P1))
    half = math.asin((rho + SWEEP_CLEAR_M) / D)
    bearing = math.atan2(*(obst - P1)[::-1])
    arc = [t for t in item_steps(plan, 2) if t.phase in ("G4", "G5")][1:]  # from G4 on
    R4 = (P.alpha * P.beta - 1.0) * 0.15
    lifted = []
    for t in arc:
        q = pos(t) - P1
        off = abs(wrap_pi(math.atan2(q[1], q[0]) - bearing))
        if off <= half + 1e-9:
            # The straight cable from the peg (radius r) to the gripper clears the obstacle's
            # top over its whole footprint, out to its far edge.
            height_at_far_edge = t.pose.z_m * (D + rho - 0.010) / (R4 - 0.010)
            assert height_at_far_edge >= g.height_m + SWEEP_CLEAR_M - 1e-9
            lifted.append(off)
        else:
            assert t.pose.z_m == 0.0
    # Lifted from one edge of the obstacle's window to the other, each edge a waypoint.
    assert len(lifted) >= 2
    assert max(lifted) == pytest.approx(half, abs=1e-9)
    assert sum(1 for o in lifted if o == pytest.approx(half, abs=1e-9)) == 2
    assert any("fixture 4" in n and "lifts" in n for n in plan.notes)
    # Without the obstacle nothing is lifted (and the plan is the paper's).
    plain = plan_of(turn_board(90, 1), "0, +1, +2, +3")
    assert all(t.pose.z_m == 0.0 for t in item_steps(plain, 2) if t.phase in ("G4", "G5"))


def test_a_fixture_as_tall_as_the_wrapped_one_is_not_lifted_over_but_noted() -> None:
    plan = plan_of(sweep_board("peg"), "0, +1, +2, +3")
    arc = [t for t in item_steps(plan, 2) if t.phase in ("G4", "G5")]
    assert all(t.pose.z_m == 0.0 for t in arc)
    assert any("fixture 4" in n and "may catch" in n for n in plan.notes)


def test_first_item_is_anchored_at_the_follower() -> None:
    """F1's primitive uses P_i = M, the midpoint of F0–F1 where G_F pins the cable."""
    board = turn_board(90, 1)
    plan = plan_of(board, "0, +1, +2, +3")
    init = item_steps(plan, 1, "initial")
    gf = init[0].arm
    M = (xy((2, 20)) + xy((10, 20))) / 2
    carry = [t for t in init if t.arm == gf and t.action == "move" and t.speed_m_s == P.speed_m_s]
    assert len(carry) == 1 and pos(carry[0]) == pytest.approx(M)
    assert carry[0].pose.z_m == pytest.approx(0.025)  # the connector's height h(F0)
    steps = item_steps(plan, 1, "unimanual")
    G0 = pos(next(t for t in init if t.arm != gf and t.action == "cage"))
    exp = expected_g(M, xy((10, 20)), G0, 1, 0.0, 0.035, 0.010)
    for t in steps[:3]:
        assert pos(t) == pytest.approx(exp[t.phase], abs=1e-12)
    assert pos(steps[3]) == pytest.approx(exp["G3"], abs=1e-12)  # down at G3, then G4
    assert pos(steps[4]) == pytest.approx(exp["G4"], abs=1e-12)
    # The cable's grasps: G_F at d(F0,F1)/2 and G_L at d(F0,F1) + d(F1,F2)/2 along the cable.
    exit_x = xy((2, 20))[0] + 0.015
    assert init[0].pose.x_m == pytest.approx(exit_x + 0.05)
    assert G0 == pytest.approx([exit_x + 0.1 + 0.075, xy((2, 20))[1]])
    # G_F holds until F1 is routed, then lets go; F1's check comes after that.
    release = [t for t in init if t.action == "release"]
    assert len(release) == 1 and release[0].arm == gf
    assert plan.steps.index(release[0]) > plan.steps.index(steps[-1])
    assert item_steps(plan, 1)[-1].completes_item


def test_an_orbit_tighter_than_the_routing_point_is_widened_to_it() -> None:
    # F1 four holes from F0: d(M, F1) = 25 mm, so (αβ − 1)d = 12 mm, the jaws all but on
    # the 10 mm peg; the orbit is widened to μr, G3 and G4 scaled alike.
    board = make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (6, 20), None),
            (2, "peg", (14, 20), None),
            (3, "peg", (14, 12), None),
        ]
    )
    plan = plan_of(board, "0, +1, +2, +3")
    F1 = xy((6, 20))
    arc = [t for t in item_steps(plan, 1, "unimanual") if t.phase == "G5"]
    g4 = [t for t in item_steps(plan, 1, "unimanual") if t.phase == "G4"][-1]
    for t in [g4, *arc]:
        assert float(np.linalg.norm(pos(t) - F1)) == pytest.approx(P.mu * 0.010, abs=1e-12)
    assert any("widened" in n and "fixture 1" in n for n in plan.notes)
    # Further fixtures keep the paper's orbit.
    arc2 = [t for t in item_steps(plan, 2, "unimanual") if t.phase == "G5"]
    R4 = (P.alpha * P.beta - 1.0) * 0.1
    assert float(np.linalg.norm(pos(arc2[0]) - xy((14, 20)))) == pytest.approx(R4, abs=1e-12)


def test_follower_keeps_enough_cable_to_reach_m_when_f1_is_beside_the_connector() -> None:
    # F0 faces +x, F1 is 7 holes up and 2 across: d(F0,F1)/2 of cable from F0's exit does
    # not reach M (the midpoint, lifted to F0's height), so G_F takes more, G_L as far past.
    board = make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (4, 27), None),
            (2, "peg", (14, 29), None),
        ]
    )
    plan = plan_of(board, "0, +1, +2")
    init = item_steps(plan, 1, "initial")
    gf = init[0].arm
    exit_xy = xy((2, 20)) + np.array([0.015, 0.0])
    grasp = pos(next(t for t in init if t.arm == gf and t.action == "grip"))
    M = (xy((2, 20)) + xy((4, 27))) / 2
    to_m = math.hypot(*(M - exit_xy), 0.025)
    d01 = float(np.linalg.norm(xy((4, 27)) - xy((2, 20))))
    assert to_m > d01 / 2  # the paper's grasp would be pulled taut
    # The default cable lies straight along +x from the exit, so arc length is x.
    assert grasp[0] - exit_xy[0] == pytest.approx(to_m + 0.005)
    g0 = pos(next(t for t in init if t.arm != gf and t.action == "cage"))
    d12 = float(np.linalg.norm(xy((14, 29)) - xy((4, 27))))
    assert g0[0] - grasp[0] == pytest.approx(d01 / 2 + d12 / 2)


def test_lead_arm_by_side() -> None:
    # Board y maps to robot y − 0.24: F1 at board y 0.2375 is on the robot's −y side → right.
    plan = plan_of(turn_board(90, 1), "0, +1, +2, +3")
    assert item_steps(plan, 1, "unimanual")[0].arm == "right"
    left = make_board(
        [(0, "connector", (2, 36), 0.0), (1, "peg", (10, 36), None), (2, "peg", (20, 36), None)]
    )
    plan = plan_of(left, "0, -1, +2")
    assert item_steps(plan, 1, "unimanual")[0].arm == "left"
    assert all(t.role == "lead" for t in plan.steps if t.primitive == "unimanual")


def test_bimanual_uses_clip_yaw_and_selector() -> None:
    board = make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (10, 20), None),
            (2, "u_clip", (20, 20), 210.0),  # slot axis 30° (mod 180°), given the other way
            (3, "peg", (28, 23), None),
        ]
    )
    seen: list[np.ndarray] = []

    def selector(p: np.ndarray) -> Grasp:
        seen.append(p.copy())
        return Grasp.across((float(p[0]) + 0.003, float(p[1]) - 0.002), math.radians(100.0))

    plan = plan_of(board, "0, +1, 2, -3", grasp_selector=selector)
    steps = item_steps(plan, 2, "bimanual")
    lead = steps[0].arm
    Pc, P_i = xy((20, 20)), xy((10, 20))
    phi = math.radians(210.0)
    g2 = next(t for t in steps if t.phase == "G2")
    gt4 = next(t for t in steps if t.phase == "Gt4" and t.action in ("move", "slide"))
    inserts = [t for t in steps if t.phase == "insert"]
    # Eq. 6: G2 = P + sign(gripper)·γ·(cos φ, sin φ), on the far side from P_i; G̃4 opposite.
    assert np.linalg.norm(pos(g2) - Pc) == pytest.approx(P.gamma_m)
    u = (pos(g2) - Pc) / P.gamma_m
    assert abs(u[0] * math.sin(phi) - u[1] * math.cos(phi)) < 1e-12  # along the slot axis
    assert float(np.dot(pos(g2) - Pc, Pc - P_i)) > 0.0
    assert pos(gt4) == pytest.approx(2 * Pc - pos(g2))
    assert g2.pose.z_m == pytest.approx(P.omega * 0.022) == gt4.pose.z_m
    # Both descend ω·h into the clip, alternating in equal stages, each ending at the board.
    assert lead != gt4.arm
    assert [t.arm for t in inserts] == [lead, gt4.arm] * P.insert_stages
    for t in inserts[-2:]:
        assert t.pose.z_m == pytest.approx(0.0)
    for t in inserts:
        assert t.speed_m_s == P.insert_speed_m_s
    # The clip's yaw φ on every step at the clip (G2, G̃4, the insertion), modulo 180°.
    for t in [g2, gt4, *inserts]:
        assert math.isclose(math.cos(t.pose.yaw_rad - phi) ** 2, 1.0, abs_tol=1e-12)
    # Eq. 7: the selector gets P̃_l = P_i + τ(G2 − P_i); the follower takes its grasp, with
    # the plan's yaw along the cable (the grasp's closing axis − 90°).
    assert len(seen) == 1
    assert seen[0] == pytest.approx(P_i + P.tau * (pos(g2) - P_i))
    take = next(t for t in steps if t.phase == "Gt3" and t.action in ("grip", "cage"))
    assert take.arm == gt4.arm
    assert pos(take) == pytest.approx(seen[0] + [0.003, -0.002])
    assert take.pose.yaw_deg == pytest.approx(10.0)
    # Its height is the cable's on the segment P_i (z0) → G2 (ωh).
    assert 0.0 < take.pose.z_m < g2.pose.z_m


@pytest.mark.parametrize("stages", [1, 2, 3, 5])
def test_clip_descent_alternates_in_stages(stages: int) -> None:
    board = make_board(
        [(0, "connector", (2, 20), 0.0), (1, "peg", (10, 20), None), (2, "u_clip", (20, 20), 0.0)]
    )
    params = P.with_(insert_stages=stages)
    steps = item_steps(plan_of(board, "0, +1, 2", params), 2, "bimanual")
    g2 = next(t for t in steps if t.phase == "G2")
    gt4 = next(t for t in steps if t.phase == "Gt4" and t.action in ("move", "slide"))
    inserts = [t for t in steps if t.phase == "insert"]
    assert [t.arm for t in inserts] == [g2.arm, gt4.arm] * stages
    # Leader and follower at the same height after every pair of stages: the span over the
    # slot never tilts by more than one stage, ω·h / stages.
    z2 = g2.pose.z_m
    for q in range(stages):
        lead_t, follow_t = inserts[2 * q], inserts[2 * q + 1]
        assert lead_t.pose.z_m == pytest.approx(z2 * (1 - (q + 1) / stages), abs=1e-12)
        assert follow_t.pose.z_m == pytest.approx(lead_t.pose.z_m, abs=1e-12)
        assert pos(lead_t) == pytest.approx(pos(g2)) and pos(follow_t) == pytest.approx(pos(gt4))
    assert inserts[-1].pose.z_m == pytest.approx(0.0)


@pytest.mark.parametrize("route", ["0, +1, 2", "0, 2"])
def test_the_follower_rises_from_the_seated_cable_as_slowly_as_it_came_down(route: str) -> None:
    # Open jaws rising at the approach speed dragged the cable just seated up out of the
    # slot (the simulator, dev t4 s2165): the follower's retreat after its release in the
    # clip runs at the insertion speed, at a later clip and at F1's.
    board = make_board(
        [(0, "connector", (2, 20), 0.0), (1, "peg", (10, 20), None), (2, "u_clip", (20, 20), 0.0)]
    )
    steps = item_steps(plan_of(board, route), 2 if route.count(",") == 2 else 1, "bimanual")
    follower = next(t for t in steps if t.phase == "Gt4").arm
    mine = [t for t in steps if t.arm == follower]
    k = next(i for i, t in enumerate(mine) if t.action == "release")
    rise = mine[k + 1]
    assert rise.action == "move" and rise.pose.z_m > mine[k].pose.z_m
    assert pos(rise) == pytest.approx(pos(mine[k]))
    assert rise.speed_m_s == P.insert_speed_m_s


def test_insert_stages_must_be_whole() -> None:
    with pytest.raises(ParamError, match="whole number"):
        P.with_(insert_stages=2.5)
    with pytest.raises(ParamError, match="out of range"):
        P.with_(insert_stages=0)


def test_default_selector_predicts_on_segment() -> None:
    board = make_board(
        [(0, "connector", (2, 20), 0.0), (1, "peg", (10, 20), None), (2, "y_clip", (20, 26), 90.0)]
    )
    plan = plan_of(board, "0, +1, 2")
    steps = item_steps(plan, 2, "bimanual")
    g2 = next(t for t in steps if t.phase == "G2")
    take = next(t for t in steps if t.phase == "Gt3" and t.action in ("grip", "cage"))
    P_i = xy((10, 20))
    assert pos(take) == pytest.approx(P_i + P.tau * (pos(g2) - P_i))
    seg = pos(g2) - P_i
    assert take.pose.yaw_rad == pytest.approx(math.atan2(seg[1], seg[0]))
    assert take.pose.z_m == pytest.approx(P.tau * g2.pose.z_m)
    # A Y-clip ends the route: the leader lets go last.
    assert plan.steps[-1].arm == g2.arm and plan.steps[-2].action == "release"


def follower_gripped_moves(steps: list[Step], arm: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(from, to) of each move ``arm`` makes while it grips the cable (carrying it)."""
    out: list[tuple[np.ndarray, np.ndarray]] = []
    gripping, at = False, None
    for t in steps:
        if t.arm != arm:
            continue
        if gripping and t.action == "move" and at is not None:
            out.append((at, pos(t)))
        gripping = t.action == "grip" or (gripping and t.action not in ("release", "cage"))
        at = pos(t)
    return out


@pytest.mark.parametrize("f1_col", [6, 8, 10, 14])
def test_at_f1s_clip_g_f_keeps_the_cable_and_slides_along_it_to_gt4(f1_col: int) -> None:
    # F1 a U-clip 4–12 holes from F0: G_F holds the cable at M. Let go there, the bow it
    # held between F0 and its grasp sprang and swept the stretch to G2 aside, and the
    # follower's grasp at eq. 7's P̃_l closed on nothing. G_F keeps the cable: after the
    # leader reaches G2 it loosens to a cage where it stands, slides to G̃4 and grips there;
    # it lets go only after the descent into the clip, and has no grasp G̃3 to take or
    # look for. No move it makes gripping goes back toward M along the span.
    board = make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "u_clip", (f1_col, 20), 0.0),
            (2, "peg", (f1_col + 10, 24), None),
        ]
    )
    steps = item_steps(plan_of(board, "0, 1, -2"), 1)
    M = (xy((2, 20)) + xy((f1_col, 20))) / 2.0
    follower = steps[0].arm
    mine = [t for t in steps if t.arm == follower]
    assert [t.action for t in mine if t.action not in ("move", "slide")] == [
        "grip",
        "cage",
        "grip",
        "release",
    ]
    assert not any(t.phase == "Gt3" for t in steps)
    g2 = next(t for t in steps if t.phase == "G2")
    cage = next(t for t in mine if t.action == "cage")
    assert steps.index(g2) < steps.index(cage)
    before = mine[mine.index(cage) - 1]
    assert before.phase == "GF" and pos(before) == pytest.approx(M)
    assert cage.pose == before.pose and (cage.primitive, cage.phase) == ("initial", "GF")
    gt4 = [t for t in mine if t.phase == "Gt4"]
    assert [t.action for t in gt4] == ["slide", "grip", "release", "move"]
    assert pos(gt4[0]) == pytest.approx(pos(gt4[1])) and gt4[0].holds_yaw
    assert gt4[0].pose.z_m == pytest.approx(g2.pose.z_m)
    span = pos(g2) - M
    bimanual = [t for t in steps if t.primitive == "bimanual"]
    for a, b in follower_gripped_moves(bimanual, follower):
        assert float(np.dot(b - a, span)) >= -1e-9


@pytest.mark.parametrize("clip_col", [14, 24])
def test_a_later_clip_keeps_eq_7(clip_col: int) -> None:
    # Past F1 the span behind the follower lies on the board from the previous fixture, not
    # from F0's raised exit: eq. 7 as printed, whether G̃4 lies behind P̃_l (a clip 12.5 cm
    # from its P_i) or beyond it (25 cm): the follower grips at P̃_l and carries the cable
    # on to G̃4.
    board = make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (4, 20), None),
            (2, "u_clip", (clip_col, 20), 0.0),
        ]
    )
    steps = item_steps(plan_of(board, "0, +1, 2"), 2, "bimanual")
    take = next(t for t in steps if t.phase == "Gt3" and t.action in ("grip", "cage"))
    assert take.action == "grip"
    gt4 = [t for t in steps if t.phase == "Gt4" and t.arm == take.arm]
    assert [t.action for t in gt4] == ["move", "release", "move"]


# --------------------------------------------------------------------------------------
# Hand swaps


def swaps_of(plan: Plan) -> list[int]:
    """The items whose primitive a hand swap precedes."""
    return sorted({t.item for t in plan.steps if t.primitive == "hand_swap"})


def leader_of(plan: Plan, item: int) -> str:
    return next(t for t in plan.steps if t.item == item and t.phase == "G1").arm


LOOP = [
    (0, "connector", (2, 24), 0.0),
    (1, "peg", (14, 24), None),
    (2, "peg", (14, 17), None),
    (3, "peg", (4, 17), None),
    (4, "peg", (4, 22), None),
    (5, "peg", (10, 22), None),
]
"""Four clockwise 90° corners around a rectangle, all within ±0.05 m of the robot's
mid-plane (so no side swap)."""


def test_loop_triggers_exactly_one_swap_at_its_half() -> None:
    # A 360° loop with no turn above 90°.
    board = make_board(LOOP)
    plan = plan_of(board, "0, +1, +2, +3, +4, +5")
    assert swaps_of(plan) == [3]  # after item 2, where the loop is 180° through
    assert sum(t.primitive == "hand_swap" and t.action == "release" for t in plan.steps) == 1
    assert leader_of(plan, 2) != leader_of(plan, 3) == leader_of(plan, 4)
    assert any("half of the 360° loop" in n for n in plan.notes)
    # The new leader takes the cable as in step (c), on the segment fixture → pulled point.
    sw = [t for t in plan.steps if t.primitive == "hand_swap"]
    pull = next(t for t in sw if t.phase == "pull")
    take = next(t for t in sw if t.action == "cage")
    C = xy((14, 17))
    # On the cable's straight run: from its tangent point on the peg (clockwise: the peg on
    # its right) to the pulled point.
    rho = 0.010 + 0.0025
    A = pos(take) - P.tau * (pos(pull) - pos(take)) / (1 - P.tau)
    assert np.linalg.norm(A - C) == pytest.approx(rho)
    d, to_c = pos(pull) - A, C - A
    assert float(np.dot(d, to_c)) == pytest.approx(0.0, abs=1e-12)  # tangent
    assert d[0] * to_c[1] - d[1] * to_c[0] < 0  # the peg on the cable's right ('+')
    before = [t for t in plan.steps[: plan.steps.index(pull)] if t.arm == pull.arm][-1]
    assert np.linalg.norm(pos(pull) - pos(before)) == pytest.approx(P.swap_pull_m)
    assert np.linalg.norm(pos(pull) - C) > np.linalg.norm(pos(before) - C)
    # The pull runs along the cable as it leaves the peg, not radially from the peg's centre:
    # its line is tangent to the wrap circle, with the peg on its right.
    u = (pos(pull) - pos(before)) / P.swap_pull_m
    to_c = C - pos(before)
    assert u[0] * to_c[1] - u[1] * to_c[0] == pytest.approx(-rho)
    assert float(np.dot(u, to_c)) < 0.0


def test_two_loops_two_swaps_and_gentle_routes_none() -> None:
    board = make_board(LOOP[:5])
    # Around the square twice (revisits): 720° of clockwise turning, two loops.
    plan = plan_of(board, "0, +1, +2, +3, +4, +1, +2, +3, +4, +1")
    assert len(swaps_of(plan)) == 2
    # The same pegs without a loop and no sharp turn: no swap.
    plan = plan_of(board, "0, +1, +2")
    assert swaps_of(plan) == []


def test_sharp_turn_after_f1_triggers_a_swap() -> None:
    board = make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (10, 20), None),
            (2, "peg", (22, 20), None),
            (3, "peg", (14, 17), None),  # a 159° clockwise turn at F2
            (4, "peg", (6, 17), None),
        ]
    )
    plan = plan_of(board, "0, +1, +2, +3, +4")
    assert swaps_of(plan) == [3]
    assert leader_of(plan, 2) != leader_of(plan, 3)
    # The same turn at F1 (the two-gripper stage) does not trigger.
    plan = plan_of(board, "0, +2, +3, +4")
    assert swaps_of(plan) == []
    # The threshold is a parameter.
    plan = plan_of(board, "0, +1, +2, +3, +4", PlannerParams(swap_turn_deg=170.0))
    assert swaps_of(plan) == []


def test_leader_follows_the_side_of_the_robot() -> None:
    # Robot y = board y − 0.24: j = 8 is at −0.15 m (the right arm's side), j = 32 at +0.15 m.
    board = make_board(
        [
            (0, "connector", (2, 8), 0.0),
            (1, "peg", (10, 8), None),
            (2, "peg", (20, 8), None),
            (3, "peg", (20, 32), None),  # a 90° turn: no turn swap, but the left arm's side
            (4, "peg", (10, 32), None),
            (5, "peg", (4, 20), None),  # back within the band: either arm
        ]
    )
    plan = plan_of(board, "0, -1, -2, -3, -4, -5")
    assert [leader_of(plan, k) for k in range(1, 6)] == ["right"] * 2 + ["left"] * 3
    assert swaps_of(plan) == [3]
    assert any("lies on the left arm's side" in n for n in plan.notes)


def test_swap_to_the_wrong_side_is_skipped() -> None:
    board = make_board(
        [
            (0, "connector", (2, 8), 0.0),
            (1, "peg", (10, 8), None),
            (2, "peg", (22, 8), None),
            (3, "peg", (14, 2), None),  # a sharp turn, but F3 is deep on the right arm's side
        ]
    )
    plan = plan_of(board, "0, +1, +2, +3")
    assert swaps_of(plan) == []
    assert any("more than 90°: skipped" in n for n in plan.notes)
    # Without the side rule the paper's trigger stands.
    assert swaps_of(plan_of(board, "0, +1, +2, +3", PlannerParams(side_band_m=1.0))) == [3]


def test_fixture_a_decimetre_past_the_mid_plane_is_within_the_band() -> None:
    # F3 at robot y = −0.1025 m, within the default band: either arm may lead there, so the
    # paper's sharp-turn swap after F2 stands (the other arm reaches it in simulation).
    board = make_board(
        [
            (0, "connector", (2, 8), 0.0),
            (1, "peg", (10, 8), None),
            (2, "peg", (22, 8), None),
            (3, "peg", (14, 12), None),
        ]
    )
    assert P.side_band_m > 0.1025
    plan = plan_of(board, "0, +1, +2, +3")
    assert swaps_of(plan) == [3]
    assert leader_of(plan, 2) == "right" != leader_of(plan, 3)


# --------------------------------------------------------------------------------------
# Reach


def edge_board(x_max: float | None = None) -> Board:
    board = make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (10, 20), None),
            (2, "peg", (30, 20), None),  # at the board's +x edge: G4 = 0.124 m beyond
            (3, "peg", (22, 10), None),
        ]
    )
    if x_max is not None:
        board = dataclasses.replace(board, workspace=Workspace(x_m=(0.08, x_max)))
    return board


def test_overshoot_is_shortened_to_stay_in_reach() -> None:
    board = edge_board()
    plan = plan_of(board, "0, +1, +2, +3")
    for t in plan.steps:
        assert board.in_reach(t.pose.xyz), t
    notes = [n for n in plan.notes if "overshoot" in n and "shortened" in n]
    assert len(notes) == 1 and "fixture 2" in notes[0]
    g4 = [t for t in item_steps(plan, 2) if t.phase == "G4"][-1]
    R4 = np.linalg.norm(pos(g4) - xy((30, 20)))
    assert 0.02 <= R4 < (P.alpha * P.beta - 1) * 0.25
    # Unshortened, G4 would have left the envelope (board x < 0.47 m at this placement).
    assert xy((30, 20))[0] + (P.alpha * P.beta - 1) * 0.25 > 0.47


def test_hand_swap_pull_is_shortened_to_stay_in_reach() -> None:
    # A sharp clockwise turn at F2 (a swap after it); the pull heads along the departing
    # cable towards F3 and, at 0.3 m, would run past the envelope's near edge (robot x 0.08).
    board = make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (10, 20), None),
            (2, "peg", (22, 20), None),
            (3, "peg", (14, 17), None),
            (4, "peg", (6, 17), None),
        ]
    )
    params = PlannerParams(swap_pull_m=0.3)
    plan = plan_of(board, "0, +1, +2, +3, +4", params)
    assert any("fixture 2" in n and "pull shortened" in n for n in plan.notes)
    pull = next(t for t in plan.steps if t.phase == "pull")
    before = [t for t in plan.steps[: plan.steps.index(pull)] if t.arm == pull.arm][-1]
    assert 0.0 < np.linalg.norm(pos(pull) - pos(before)) < params.swap_pull_m
    assert all(board.in_reach(t.pose.xyz) for t in plan.steps)


def test_a_swapped_out_leader_waits_above_where_the_new_leader_lifts_the_cable() -> None:
    from craft_ui.planner._steps import travel_height

    board = make_board(LOOP)
    plan = plan_of(board, "0, +1, +2, +3, +4, +5")
    swap = [t for t in plan.steps if t.primitive == "hand_swap"]
    old = next(t for t in swap if t.action == "release").arm
    retreat = [t for t in swap if t.arm == old and t.phase == "release"][-1]
    z_travel = travel_height(board, P)
    assert retreat.action == "move" and retreat.pose.z_m == pytest.approx(z_travel + 0.05)
    # The new leader's lift (G1) stays below it; the end-of-route release does not wait higher.
    g1 = next(t for t in plan.steps if t.item == 3 and t.phase == "G1")
    assert g1.arm != old and g1.pose.z_m < retreat.pose.z_m
    assert plan.steps[-1].pose.z_m == pytest.approx(z_travel)


def test_unreachable_overshoot_names_the_fixture() -> None:
    board = edge_board(x_max=0.15 + 0.3625 + 0.01)  # 1 cm of room past F2
    with pytest.raises(PlanError, match=r"^fixture 2 \(peg, route item 2\):") as err:
        plan_of(board, "0, +1, +2, +3")
    assert "\n" not in str(err.value)


# --------------------------------------------------------------------------------------
# Errors, parameters, determinism


def test_nothing_to_route_after_f0() -> None:
    board = turn_board(90, 1)
    with pytest.raises(PlanError, match="nothing to route after F0"):
        plan_of(board, "0")


def test_cable_too_short() -> None:
    board = turn_board(90, 1)
    with pytest.raises(PlanError, match=r"G_[FL] grasps the cable"):
        build_plan(
            board, parse_route("0, +1, +2", board.fixtures), np.array([[0.0, 0.0], [0.1, 0.0]])
        )
    with pytest.raises(PlanError, match="initial_cable"):
        build_plan(board, parse_route("0, +1", board.fixtures), np.zeros((1, 2)))


@pytest.mark.parametrize(
    "changes",
    [
        {"lam": 1.2},
        {"lam": 0.0},
        {"omega": 1.0},
        {"mu": 0.5},
        {"sigma": 1.0},
        {"alpha": 1.0},
        {"beta": 0.9},
        {"m": 0.9},
        {"tau": 1.0},
        {"swap_pull_m": -0.01},
        {"omega": math.nan},
    ],
)
def test_out_of_range_parameters_are_refused(changes: dict[str, Any]) -> None:
    with pytest.raises(ParamError, match=next(iter(changes))):
        PlannerParams(**changes)


def test_deterministic() -> None:
    board = edge_board()
    a = plan_of(board, "0, +1, +2, +3, -1")
    b = plan_of(board, "0, +1, +2, +3, -1")
    assert a == b and a.to_json() == b.to_json()


def test_parameters_reach_the_plan() -> None:
    board = turn_board(90, 1)
    params = PlannerParams(omega=2.0, speed_m_s=0.2)
    plan = plan_of(board, "0, +1, +2, +3", params)
    g1 = [t for t in plan.steps if t.phase == "G1"]
    assert all(t.pose.z_m == pytest.approx(2.0 * 0.035) and t.speed_m_s == 0.2 for t in g1)


def test_build_plan_for_board() -> None:
    board = turn_board(90, 1)
    route = parse_route("0, +1, +2, +3", board.fixtures)
    plan = build_plan_for_board(board, route)
    assert plan == build_plan(board, route, default_cable_lay(board))
    assert build_plan_for_board(board, route, planner="baseline").planner == "baseline"
    with pytest.raises(PlanError, match="unknown planner 'fast'; valid options: craft, baseline"):
        build_plan_for_board(board, route, planner="fast")


def test_clip_steps_hold_the_slot_yaw_and_nothing_else_does() -> None:
    board = make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (10, 20), None),
            (2, "u_clip", (20, 20), 30.0),
            (3, "peg", (28, 23), None),
        ]
    )
    plan = plan_of(board, "0, +1, 2, -3")
    held = [t for t in plan.steps if t.holds_yaw]
    assert {t.phase for t in held} == {"G2", "Gt4", "insert"}
    assert all(
        t.primitive == "bimanual" and t.item == 2 and t.action in ("move", "slide") for t in held
    )
    for t in held:
        assert math.isclose(math.cos(t.pose.yaw_rad - math.radians(30.0)) ** 2, 1.0, abs_tol=1e-12)
    assert sum(t.phase == "insert" for t in held) == 2 * P.insert_stages
    assert Step.from_json(held[0].to_json()) == held[0]


def _connector_board() -> Board:
    return make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (12, 14), None),
            (2, "connector", (20, 24), 90.0),
        ]
    )


def test_a_final_connector_fetches_the_free_end_then_plugs_it_in() -> None:
    board = _connector_board()
    # A traced cable that ends in reach: F0 → peg → a bend → its end.
    traced = np.array([xy((2, 20)), xy((12, 12)), [0.25, 0.2], [0.2, 0.35]])
    plan = build_plan(board, parse_route("0, -1, 2", board.fixtures), traced)
    steps = item_steps(plan, 2)
    # The leader lets go; the cable 8 cm from the end (where the trace saw that point) is
    # carried toward the socket and dropped; then the end itself is taken 2.5 cm from it.
    grips = [s for s in steps if s.action == "grip"]
    assert [s.phase for s in grips] == ["fetch", "end"]
    assert grips[0].from_end_m == pytest.approx(FETCH_FROM_END_M)
    assert grips[1].from_end_m == pytest.approx(0.025)
    back = np.array([0.05, -0.15]) / math.hypot(0.05, 0.15)
    on_trace = np.array([0.2, 0.35]) + FETCH_FROM_END_M * back
    assert np.allclose(pos(grips[0]), on_trace)
    S = xy((20, 24)) + np.array([0.0, 0.025])  # the socket opens along +y
    dropped = next(s for s in steps if s.phase == "fetch" and s.action == "release")
    assert np.linalg.norm(pos(dropped) - S) < np.linalg.norm(on_trace - S)
    insert = next(s for s in steps if s.phase == "insert")
    assert np.allclose(pos(insert), S)
    assert math.isclose(insert.pose.yaw_rad, -math.pi / 2, abs_tol=1e-9)  # the end points in
    assert [s.action for s in steps[-2:]] == ["release", "move"]


def test_a_free_end_traced_out_of_reach_is_fetched_where_the_cable_was_in_reach() -> None:
    board = _connector_board()
    plan = plan_of(board, "0, -1, 2")  # the default lay runs 1.5 m straight out of F0
    steps = item_steps(plan, 2)
    fetch = next(s for s in steps if s.phase == "fetch" and s.action == "grip")
    assert fetch.from_end_m is not None and fetch.from_end_m > 0.5
    assert all(board.in_reach(s.pose.xyz) for s in steps)


def test_a_free_end_seen_in_reach_is_taken_where_it_lies_and_nothing_before_changes() -> None:
    board = _connector_board()
    route = parse_route("0, -1, 2", board.fixtures)
    traced = default_cable_lay(board)  # 1.5 m straight out of F0, the end out of reach
    guessed = build_plan(board, route, traced)
    # Seen before the connector: the tail has been dragged back, its end in reach.
    seen_cable = np.array([xy((2, 20)), xy((12, 12)), [0.25, 0.2], [0.2, 0.35]])
    seen = build_plan(board, route, traced, free_end_views=[seen_cable])
    first = next(i for i, s in enumerate(guessed.steps) if s.item == 2)
    assert seen.steps[:first] == guessed.steps[:first]
    steps = item_steps(seen, 2)
    assert "fetch" not in {s.phase for s in steps}
    grip = next(s for s in steps if s.action == "grip")
    assert grip.phase == "end" and grip.from_end_m == pytest.approx(0.025)
    back = np.array([0.05, -0.15]) / math.hypot(0.05, 0.15)
    assert np.allclose(pos(grip), np.array([0.2, 0.35]) + 0.025 * back)
    assert any("taken where it lies" in n for n in seen.notes)


def test_replan_free_end_plans_the_connector_again_from_the_step_that_starts_it() -> None:
    board = _connector_board()
    board = dataclasses.replace(board, routes={"default": "0, -1, 2"})
    plan = build_plan_for_board(board, board.route(None))
    assert plan.inputs is not None and plan.inputs.params == P
    at = free_end_step(plan)
    assert at == next(s.index for s in plan.steps if s.item == 2)
    seen_cable = np.array([xy((2, 20)), xy((12, 12)), [0.25, 0.2], [0.2, 0.35]])
    seen = replan_free_end(board, plan, seen_cable)
    assert seen is not None and seen.steps[:at] == plan.steps[:at]
    expected = build_plan(
        board, board.route(None), default_cable_lay(board), free_end_views=[seen_cable]
    )
    assert seen.steps == expected.steps and seen.steps != plan.steps
    # Nothing to plan again: a route ending elsewhere, the baseline, a plan read from JSON.
    peg_end = build_plan_for_board(board, board.route("0, -1"))
    assert free_end_step(peg_end) is None
    assert replan_free_end(board, peg_end, seen_cable) is None
    baseline = build_plan_for_board(board, board.route(None), planner="baseline")
    assert free_end_step(baseline) is None
    assert free_end_step(dataclasses.replace(plan, inputs=None)) is None


def test_a_free_end_seen_out_of_reach_is_fetched_and_looked_at_again() -> None:
    board = dataclasses.replace(_connector_board(), routes={"default": "0, -1, 2"})
    plan = build_plan_for_board(board, board.route(None))
    first = free_end_step(plan)
    assert first is not None
    # Seen: the tail runs off the board's far edge, its end 1 m out of reach.
    far = np.array([xy((2, 20)), xy((12, 12)), [0.25, 0.2], [0.25, 1.2]])
    once = replan_free_end(board, plan, far)
    assert once is not None and once.inputs is not None
    steps = item_steps(once, 2)
    fetch = [s for s in steps if s.phase == "fetch" and s.action == "grip"]
    assert len(fetch) == 1 and fetch[0].from_end_m is not None and fetch[0].from_end_m > 0.4
    # The next look is wanted right where the end is to be taken, after the fetch's retreat.
    again = once.inputs.next_look_step
    end_grasp = next(s for s in steps if s.phase == "end" and s.index > fetch[0].index)
    assert again == end_grasp.index
    # Seen again with the end in reach: taken where it lies; what ran is unchanged.
    near = np.array([xy((2, 20)), xy((12, 12)), [0.25, 0.2], [0.2, 0.35]])
    twice = replan_free_end(board, once, near)
    assert twice is not None and twice.steps[:again] == once.steps[:again]
    assert twice.inputs is not None and twice.inputs.next_look_step is None
    grip = next(s for s in twice.steps[again:] if s.action == "grip")
    back = np.array([0.05, -0.15]) / math.hypot(0.05, 0.15)
    assert grip.phase == "end" and np.allclose(pos(grip), np.array([0.2, 0.35]) + 0.025 * back)
    # Out of reach at every look: fetched at most MAX_FETCHES times, then taken as guessed.
    p = plan
    for _ in range(MAX_FETCHES):
        nxt = replan_free_end(board, p, far)
        assert nxt is not None
        p = nxt
    assert free_end_step(p) is None
    fetches = [s for s in p.steps if s.phase == "fetch" and s.action == "grip"]
    assert len(fetches) == MAX_FETCHES


def test_a_free_end_seen_out_of_one_arms_reach_is_taken_by_the_other() -> None:
    # The connector stands in the band about the mid-plane (either arm may plug it in); the
    # end lies 0.25 m into the robot's -y half, which the left arm does not reach.
    board = make_board(
        [
            (0, "connector", (2, 20), 0.0),
            (1, "peg", (12, 26), None),
            (2, "connector", (20, 20), 90.0),
        ]
    )
    route = parse_route("0, -1, 2", board.fixtures)
    traced = default_cable_lay(board)
    guessed = build_plan(board, route, traced)
    lead = next(s.arm for s in guessed.steps if s.item == 2)
    assert lead == "left"
    end_xy = np.array([0.30, 0.0])
    assert board.placement.robot_from_board([*end_xy, 0.0])[1] < -0.2
    seen_cable = np.array([xy((2, 20)), xy((12, 26)), [0.30, 0.25], end_xy])
    seen = build_plan(board, route, traced, free_end_views=[seen_cable])
    grips = [s for s in item_steps(seen, 2) if s.action == "grip"]
    assert grips and all(s.arm == "right" for s in grips)
    assert any("right arm takes the free end: it reaches the cable nearer" in n for n in seen.notes)


def test_g_l_takes_the_nearest_cable_in_reach_where_the_trace_runs_out_of_reach() -> None:
    board = make_board(
        [(0, "connector", (2, 20), 0.0), (1, "peg", (10, 20), None), (2, "peg", (14, 30), None)]
    )
    # Out of F0 and straight back past it, off the board's left edge and out of reach there.
    traced = np.array([[0.0275, 0.2375], [0.0575, 0.2375], [-0.3, 0.2375]])
    plan = build_plan(board, parse_route("0, -1, +2", board.fixtures), traced)
    g0 = [s for s in plan.steps if s.phase == "G0"]
    assert g0 and all(board.in_reach(s.pose.xyz) for s in g0)
    # Still on the traced cable, and no nearer G_F than 5 cm along it.
    assert g0[0].pose.y_m == pytest.approx(0.2375) and g0[0].pose.x_m > -0.07
    gf = next(s for s in plan.steps if s.phase == "GF")
    assert gf.pose.x_m - g0[0].pose.x_m >= 0.05 - 1e-9  # both on the run back, G0 further


def test_the_last_item_goes_from_g3_to_g4_in_one_move() -> None:
    # With no arc after G4 to wrap the cable, laying it down first and dragging it across
    # left it on the wrong side in simulation; the last item keeps the paper's one move.
    board = turn_board(90, 1)
    plan = plan_of(board, "0, +1, +2, +3")
    assert [t.phase for t in item_steps(plan, 2, "unimanual")].count("G4") == 2
    assert [t.phase for t in item_steps(plan, 3, "unimanual")].count("G4") == 1


@pytest.mark.parametrize("s", [1, -1])
def test_the_last_peg_is_wrapped_by_a_set_turn_and_pulled_tight(s: int) -> None:
    # With no P_{i+2} to turn towards, a cable left straight past the last peg touched it
    # only at a tangent and came off it once let go; the arc turns LAST_WRAP_RAD round it,
    # and a pull draws tight the stretch the arc left kinked at the cage.
    board = turn_board(90, s)
    sg = "+" if s > 0 else "-"
    plan = plan_of(board, f"0, {sg}1, {sg}2, {sg}3")
    steps = item_steps(plan, 3, "unimanual")
    P_i, P3 = xy((22, 20)), xy((22, 20 - s * 10))
    chain = [P_i, *(pos(t) for t in steps if t.phase in ("G2", "G3", "G4", "G5"))]
    w = winding_angle(np.array(chain), P3)
    assert w == pytest.approx(-s * (math.pi + LAST_WRAP_RAD / P.m), abs=1e-9)
    assert all(t.pose.z_m == 0.0 for t in steps if t.phase in ("G4", "G5", "pull"))
    # Then it grips the cable where it is (a pull through the cage leaves the slack the
    # wrap dragged along), pulls out from the peg, the tunnel's yaw kept, and lets go there.
    k = next(i for i, t in enumerate(steps) if t.phase == "pull")
    g5, grip, pull, release = steps[k - 1 : k + 3]
    assert (g5.phase, grip.phase, pull.phase, release.action) == ("G5", "pull", "pull", "release")
    assert (grip.action, pull.action) == ("grip", "move")
    assert pos(grip) == pytest.approx(pos(g5)) and grip.pose.yaw_rad == g5.pose.yaw_rad
    out = pos(pull) - pos(g5)
    assert np.linalg.norm(out) == pytest.approx(LAST_PULL_M, abs=1e-12)
    radial = (pos(g5) - P3) / np.linalg.norm(pos(g5) - P3)
    assert float(np.dot(out, radial)) == pytest.approx(LAST_PULL_M, abs=1e-12)
    assert pull.pose.yaw_rad == g5.pose.yaw_rad and pos(release) == pytest.approx(pos(pull))
