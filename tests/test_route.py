"""Route grammar: every accepted spelling, one error per broken rule, and properties."""

from __future__ import annotations

from typing import Literal

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from craft_ui.board import Arrangement, Fixture, FixtureType, Route, RouteItem, parse_route
from craft_ui.errors import RouteError
from tests.boards import make_board

BOARD = make_board(
    [
        (0, "connector", (1, 1), 0.0),
        (1, "peg", (5, 5), None),
        (2, "peg", (10, 5), None),
        (3, "u_clip", (10, 10), 0.0),
        (7, "c_clip", (3, 12), 90.0),
        (8, "peg", (15, 15), None),
        (10, "y_clip", (20, 20), 45.0),
        (11, "connector", (25, 30), 180.0),
    ]
)
A = BOARD.fixtures
EXPECTED = Route(
    (
        RouteItem(0),
        RouteItem(1, -1),
        RouteItem(2, 1),
        RouteItem(8, 1),
        RouteItem(7, -1),
        RouteItem(10),
    )
)


@pytest.mark.parametrize(
    "text",
    [
        "0, -1, +2, +8, -7, 10",
        "0,-1,+2,+8,-7,10",
        "<0, -1, +2, +8, -7, 10>",
        "[0,-1,+2,+8,-7,10]",
        "(0, -1, +2, +8, -7, 10)",
        "  < 0 , -1 , +2 , +8 , -7 , 10 >  ",
        "0 -1 +2 +8 -7 10",
        "0; -1; +2; +8; -7; 10",
        "0, \u22121, +2, +8, \u22127, 10",
        "0, - 1, + 2, +8, -7, 10",
    ],
)
def test_accepted_spellings(text: str) -> None:
    assert parse_route(text, A) == EXPECTED


def test_canonical_text() -> None:
    assert str(EXPECTED) == "0, -1, +2, +8, -7, 10"


def _fails(text: str) -> RouteError:
    with pytest.raises(RouteError) as info:
        parse_route(text, A)
    assert "\n" not in str(info.value)
    return info.value


def test_empty() -> None:
    assert "empty" in str(_fails("  "))
    assert "empty" in str(_fails("<>"))


def test_must_start_at_zero() -> None:
    err = _fails("1, +2")
    assert err.item == 0 and "starts at 0" in str(err)


def test_unknown_id_points_at_item() -> None:
    err = _fails("0, -1, +9")
    assert err.item == 2 and err.span == (7, 9) and "no fixture 9" in str(err)


def test_not_a_number() -> None:
    err = _fails("0, -1, x2")
    assert err.item == 2 and "not a fixture id" in str(err)


def test_empty_item() -> None:
    err = _fails("0, -1,, +2")
    assert err.item == 2 and "empty" in str(err)


def test_consecutive_same_id() -> None:
    err = _fails("0, -1, +1, +2")
    assert err.item == 2 and "right after itself" in str(err)


def test_revisit_later_is_allowed() -> None:
    assert parse_route("0, -1, +2, +1", A).fixture_ids == (0, 1, 2, 1)


def test_peg_and_c_clip_need_sign() -> None:
    assert "needs a sign" in str(_fails("0, 1"))
    assert "needs a sign" in str(_fails("0, -1, 7"))


def test_unsigned_fixtures_take_no_sign() -> None:
    err = _fails("0, -1, +3")
    assert err.item == 2 and "take no sign" in str(err)
    assert "take no sign" in str(_fails("+0, -1"))
    assert "take no sign" in str(_fails("0, -1, -10"))


def test_endpoints_only_first_or_last() -> None:
    err = _fails("0, -1, 10, +2")
    assert err.item == 2 and "first or the last" in str(err)
    assert "first or the last" in str(_fails("0, 11, -1"))
    assert parse_route("0, -1, 11", A).fixture_ids[-1] == 11


def test_unbalanced_brackets() -> None:
    assert "does not end" in str(_fails("<0, -1"))
    assert "no opening" in str(_fails("0, -1>"))


# -- properties ---------------------------------------------------------------------

TYPES = [t for t in FixtureType]


@st.composite
def arrangement_and_route(draw: st.DrawFn) -> tuple[Arrangement, Route]:
    n = draw(st.integers(1, 12))
    ids = draw(st.lists(st.integers(1, 99), min_size=n, max_size=n, unique=True))
    fixtures = [Fixture(0, FixtureType.CONNECTOR, (1, 1), 0.0)]
    for k, fid in enumerate(ids):
        t = draw(st.sampled_from(TYPES))
        fixtures.append(Fixture(fid, t, (k + 2, 1), None if t is FixtureType.PEG else 0.0))
    arrangement = Arrangement(tuple(fixtures))
    length = draw(st.integers(1, 15))
    items = [RouteItem(0)]
    for k in range(1, length):
        last = k == length - 1
        choices = [
            f
            for f in arrangement
            if f.id != items[-1].fixture_id and (last or not f.type.endpoint_only)
        ]
        if not choices:
            break
        f = draw(st.sampled_from(choices))
        sign: Literal[-1, 0, 1] = draw(st.sampled_from([-1, 1])) if f.type.signed else 0
        items.append(RouteItem(f.id, sign))
    return arrangement, Route(tuple(items))


@given(arrangement_and_route())
@settings(max_examples=300, deadline=None)
def test_valid_route_prints_and_reparses(case: tuple[Arrangement, Route]) -> None:
    arrangement, route = case
    assert parse_route(str(route), arrangement) == route
    assert parse_route(f"<{route}>", arrangement) == route
    assert parse_route(str(route).replace(", ", " "), arrangement) == route


@given(st.text(max_size=40))
@settings(max_examples=500, deadline=None)
def test_random_text_raises_only_route_error(text: str) -> None:
    try:
        route = parse_route(text, A)
    except RouteError as err:
        assert str(err) and "\n" not in str(err)
    else:
        assert parse_route(str(route), A) == route


@given(
    st.lists(
        st.sampled_from(["0", "-1", "+2", "3", "+8", "-7", "10", "x", "", " ", "+", "11"]),
        max_size=8,
    ),
    st.sampled_from([", ", ",", " ", ";"]),
)
@settings(max_examples=300, deadline=None)
def test_token_soup_raises_only_route_error(tokens: list[str], sep: str) -> None:
    try:
        parse_route(sep.join(tokens), A)
    except RouteError:
        pass
