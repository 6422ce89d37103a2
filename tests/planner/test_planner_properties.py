"""Property tests: random valid boards and routes plan, and every plan keeps the invariants
(z ≥ z0, in reach, route order, one completes_item per item, routed side, clip yaw)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from craft_ui.board import Board, FixtureType, Route, Workspace, parse_route
from craft_ui.geometry import random_cable_lay, winding_angle
from craft_ui.planner import Plan, PlannerParams, build_baseline_plan, build_plan
from craft_ui.planner.craft import LAST_WRAP_RAD
from craft_ui.planner.free_end import END_GRIP_M
from tests.boards import FixtureSpec, make_board

# A lattice 7.5 cm apart in the middle of the default 30 × 40 board, so every fixture's
# primitives fit the default reach envelope (the overshoot shortening does the rest).
LATTICE = [(i, j) for i in (9, 15, 21) for j in (9, 15, 21, 27, 33)]
MIDDLE = ["peg", "peg", "c_clip", "u_clip"]
LAST = [*MIDDLE, "y_clip", "connector"]


@st.composite
def boards_and_routes(draw: st.DrawFn) -> tuple[Board, Route]:
    holes = draw(st.lists(st.sampled_from(LATTICE), min_size=3, max_size=7, unique=True))
    n = len(holes) - 1
    yaw = st.sampled_from([0.0, 30.0, 45.0, 90.0, 135.0, 200.0, -60.0])
    specs: list[FixtureSpec] = [(0, "connector", holes[0], draw(yaw))]
    length = draw(st.integers(1, 8))
    ids: list[int] = []
    for _ in range(length):
        ids.append(draw(st.sampled_from([i for i in range(1, n + 1) if not ids or i != ids[-1]])))
    types: dict[int, str] = {}
    for k, fid in enumerate(ids):
        endpoint = k == len(ids) - 1 and ids.count(fid) == 1
        types.setdefault(fid, draw(st.sampled_from(LAST if endpoint else MIDDLE)))
    for fid in range(1, n + 1):
        t = types.get(fid, "peg")
        specs.append((fid, t, holes[fid], None if t == "peg" else draw(yaw)))
    board = make_board(specs)
    text = ["0"]
    for fid in ids:
        sign = draw(st.sampled_from("+-")) if types[fid] in ("peg", "c_clip") else ""
        text.append(f"{sign}{fid}")
    return board, parse_route(", ".join(text), board.fixtures)


def cable_for(board: Board, seed: int) -> np.ndarray:
    try:
        return random_cable_lay(board, seed, max_tries=20)
    except ValueError:
        assume(False)
        raise


def check_common(board: Board, route: Route, plan: Plan) -> None:
    steps = plan.steps
    assert [s.index for s in steps] == list(range(len(steps)))
    items = [s.item for s in steps]
    # The route's fixtures in order, each item's steps together.
    assert items == sorted(items) and set(items) == set(range(1, len(route.items)))
    for s in steps:
        it = route.items[s.item]
        assert s.fixture == it.fixture_id and s.sign == it.sign
        assert s.pose.z_m >= 0.0
        assert board.in_reach(s.pose.xyz), s
        assert all(math.isfinite(v) for v in (*s.pose.xyz, s.pose.yaw_rad))
        assert s.speed_m_s > 0.0
    # completes_item on exactly the last step of every item.
    last = {s.item: s.index for s in steps}
    assert [s.index for s in steps if s.completes_item] == sorted(last.values())
    # Every grasp is let go by the end.
    holding = {"left": False, "right": False}
    for s in steps:
        if s.action in ("cage", "grip"):
            holding[s.arm] = True
        elif s.action == "release":
            holding[s.arm] = False
    assert holding == {"left": False, "right": False}


def p_i_of(board: Board, route: Route, k: int) -> np.ndarray:
    prev = board.xy_of(route.items[k - 1].fixture_id)
    return (prev + board.xy_of(route.items[1].fixture_id)) / 2 if k == 1 else prev


def check_craft(board: Board, route: Route, plan: Plan, params: PlannerParams) -> None:
    check_common(board, route, plan)
    leads = {
        s.arm for s in plan.steps if s.primitive in ("unimanual", "bimanual") and s.role == "lead"
    }
    assert leads <= {"left", "right"}
    for k in range(1, len(route.items)):
        f = board.fixtures.by_id(route.items[k].fixture_id)
        steps = [s for s in plan.steps if s.item == k]
        # Beyond the mid-plane band, the arm of that side leads (each arm's reach).
        y_robot = board.placement.robot_from_board([*board.xy_of(f.id), 0.0])[1]
        if abs(y_robot) > params.side_band_m + 1e-9:
            # A final connector has no G1: its first grasp takes the free end.
            first = next(
                s
                for s in steps
                if s.phase == "G1" or (s.action == "grip" and s.from_end_m is not None)
            )
            assert first.arm == ("right" if y_robot < 0 else "left")
        if f.type is FixtureType.CONNECTOR:
            # The free end, taken END_GRIP_M from its end, goes down into the socket pointing
            # in (against the connector's yaw), then is let go.
            ends = [s for s in steps if s.from_end_m is not None and s.phase == "end"]
            assert [s.action for s in ends] == ["move", "grip"]
            assert all(s.from_end_m == END_GRIP_M for s in ends)
            # A fetch first takes the cable further from the end, as far as the trace saw.
            fetch = [s.from_end_m for s in steps if s.phase == "fetch"]
            assert all(m > END_GRIP_M for m in fetch if m is not None)
            insert = next(s for s in steps if s.phase == "insert")
            a = np.array([math.cos(f.yaw_rad), math.sin(f.yaw_rad)])
            expected = board.xy_of(f.id) + END_GRIP_M * a
            assert np.allclose([insert.pose.x_m, insert.pose.y_m], expected, atol=1e-9)
            assert insert.pose.z_m == 0.0 and insert.holds_yaw
            assert math.isclose(math.cos(insert.pose.yaw_rad - f.yaw_rad), -1.0, abs_tol=1e-9)
            assert steps[-2].action == "release" and steps[-2].arm == insert.arm
        if f.type.signed:
            # The routed side: winding about the fixture −s·(π + ψ/m) (clockwise for '+').
            s_ = route.items[k].sign
            g = [
                s
                for s in steps
                if s.primitive == "unimanual" and s.phase in ("G2", "G3", "G4", "G5")
            ]
            chain = np.array([p_i_of(board, route, k), *([s.pose.x_m, s.pose.y_m] for s in g)])
            w = winding_angle(chain, board.xy_of(f.id))
            psi = (
                math.radians(plan.difficulty.turning_per_item_deg[k])
                if k < len(route.items) - 1
                else LAST_WRAP_RAD
            )
            assert math.isclose(w, -s_ * (math.pi + psi / params.m), abs_tol=1e-6)
        if f.type.bimanual:
            at_clip = [s for s in steps if s.phase in ("G2", "Gt4", "insert")]
            inserts = [s for s in at_clip if s.phase == "insert"]
            assert len(inserts) == 2 * params.insert_stages
            assert {s.arm for s in inserts} == {"left", "right"}
            assert all(s.pose.z_m == 0.0 for s in inserts[-2:])
            for s in at_clip:
                assert math.isclose(math.cos(s.pose.yaw_rad - f.yaw_rad) ** 2, 1.0, abs_tol=1e-9)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(boards_and_routes(), st.integers(0, 2**16))
def test_random_boards_plan_and_keep_invariants(br: tuple[Board, Route], seed: int) -> None:
    board, route = br
    cable = cable_for(board, seed)
    plan = build_plan(board, route, cable)
    check_craft(board, route, plan, PlannerParams())
    assert build_plan(board, route, cable) == plan  # deterministic
    base = build_baseline_plan(board, route, cable)
    check_common(board, route, base)
    assert not any(s.primitive == "hand_swap" for s in base.steps)


params_st = st.builds(
    PlannerParams,
    lam=st.floats(0.2, 0.95),
    omega=st.floats(1.05, 3.0),
    mu=st.floats(1.1, 4.0),
    sigma=st.floats(1.1, 2.5),
    alpha=st.floats(1.05, 2.0),
    beta=st.floats(1.05, 2.0),
    m=st.floats(1.0, 3.0),
    tau=st.floats(0.1, 0.9),
    gamma_m=st.floats(0.01, 0.08),
    swap_turn_deg=st.floats(30.0, 180.0),
    side_band_m=st.floats(0.0, 0.3),
)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(boards_and_routes(), params_st, st.integers(0, 2**16))
def test_any_valid_parameters_keep_the_geometry(
    br: tuple[Board, Route], params: PlannerParams, seed: int
) -> None:
    """Over the whole parameter space reach is not the question: a wide workspace."""
    board, route = br
    board = dataclasses.replace(board, workspace=Workspace((-5.0, 5.0), (-5.0, 5.0), (0.0, 1.0)))
    plan = build_plan(board, route, cable_for(board, seed), params)
    check_craft(board, route, plan, params)
