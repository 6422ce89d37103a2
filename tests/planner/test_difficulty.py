"""Difficulty, eq. 8, exactly as craft_ui.planner.difficulty defines it (hand-computed cases and an
independent float implementation)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from craft_ui.board import Board, FixtureType, parse_route
from craft_ui.planner import difficulty, tier_of, turning_angle_deg
from tests.boards import FixtureSpec, make_board


def test_turning_angle_cases() -> None:
    a, b = (0, 0), (10, 0)
    right = (10, -10)  # a right turn, i.e. clockwise, seen from above
    left = (10, 10)
    assert turning_angle_deg(a, b, (20, 0), +1) == 0.0
    assert turning_angle_deg(a, b, (20, 0), -1) == 0.0
    assert turning_angle_deg(a, b, right, +1) == pytest.approx(90.0)
    assert turning_angle_deg(a, b, right, -1) == pytest.approx(270.0)
    assert turning_angle_deg(a, b, left, -1) == pytest.approx(90.0)
    assert turning_angle_deg(a, b, left, +1) == pytest.approx(270.0)
    assert turning_angle_deg(a, b, (0, 0), +1) == pytest.approx(180.0)
    assert turning_angle_deg(a, b, right, 0) == pytest.approx(90.0)
    assert turning_angle_deg(a, b, left, 0) == pytest.approx(90.0)
    assert turning_angle_deg(a, b, (20, 10), 0) == pytest.approx(45.0)


def test_tiers() -> None:
    assert [tier_of(s) for s in (0.0, 0.2499, 0.25, 0.4999, 0.5, 0.7499, 0.75, 1.3)] == [
        1,
        1,
        2,
        2,
        3,
        3,
        4,
        4,
    ]


def test_hand_computed_score() -> None:
    board = make_board(
        [
            (0, "connector", (1, 1), 0.0),
            (1, "peg", (11, 1), None),
            (2, "u_clip", (11, 11), 90.0),
            (3, "peg", (21, 11), None),
        ]
    )
    d = difficulty(board, parse_route("0, -1, 2, +3", board.fixtures))
    # -1: left turn of 90° counter-clockwise = 90°; 2: unsigned right turn = 90°.
    assert d.turning_per_item_deg == pytest.approx((0.0, 90.0, 90.0, 0.0))
    assert (d.n_unimanual, d.n_bimanual) == (2, 1)
    assert d.score == pytest.approx(0.5 * (2 + 2 * 1) / 10 + 0.5 * 180 / 1000)
    assert d.tier == 2
    d2 = difficulty(board, parse_route("0, +1, 2, +3", board.fixtures))
    assert d2.turning_per_item_deg[1] == pytest.approx(270.0)


def test_revisits_count_again() -> None:
    board = make_board(
        [(0, "connector", (1, 1), 0.0), (1, "peg", (11, 1), None), (2, "peg", (11, 11), None)]
    )
    d = difficulty(board, parse_route("0, -1, -2, +1", board.fixtures))
    assert d.n_unimanual == 3


def _independent(board: Board, text: str) -> float:
    route = parse_route(text, board.fixtures)
    pts = [np.asarray(board.xy_of(it.fixture_id), dtype=float) for it in route]
    types = [board.fixtures.by_id(it.fixture_id).type for it in route]
    nb = sum(t in (FixtureType.U_CLIP, FixtureType.Y_CLIP) for t in types[1:])
    nu = len(types) - 1 - nb
    total = 0.0
    for k in range(1, len(pts) - 1):
        u, v = pts[k] - pts[k - 1], pts[k + 1] - pts[k]
        cross = u[0] * v[1] - u[1] * v[0]
        if abs(cross) < 1e-12 * float(np.linalg.norm(u) * np.linalg.norm(v)):
            cross = 0.0  # collinear: a straight pass is 0°, not 360°
        ccw = math.degrees(math.atan2(cross, float(u @ v))) % 360.0
        s = route.items[k].sign
        if s < 0:
            total += ccw
        elif s > 0:
            total += (360.0 - ccw) % 360.0
        else:
            total += min(ccw, 360.0 - ccw)
    return 0.5 * (nu + 2 * nb) / 10 + 0.5 * total / 1000


@st.composite
def board_and_route(draw: st.DrawFn) -> tuple[Board, str]:
    n = draw(st.integers(2, 10))
    holes = draw(
        st.lists(
            st.tuples(st.integers(1, 30), st.integers(1, 40)),
            min_size=n + 1,
            max_size=n + 1,
            unique=True,
        )
    )
    specs: list[FixtureSpec] = [(0, "connector", holes[0], 0.0)]
    for k in range(1, n + 1):
        t = draw(st.sampled_from(["peg", "c_clip", "u_clip"]))
        specs.append((k, t, holes[k], None if t == "peg" else 0.0))
    board = make_board(specs)
    order = draw(st.permutations(list(range(1, n + 1))))
    items = ["0"]
    for fid in order:
        f = board.fixtures.by_id(fid)
        items.append((draw(st.sampled_from(["+", "-"])) if f.type.signed else "") + str(fid))
    return board, ", ".join(items)


@given(board_and_route())
@settings(max_examples=200, deadline=None)
def test_matches_independent_implementation(case: tuple[Board, str]) -> None:
    board, text = case
    d = difficulty(board, parse_route(text, board.fixtures))
    expected = _independent(board, text)
    assert d.score == pytest.approx(expected, abs=1e-9)
    assert d.tier == tier_of(d.score)
