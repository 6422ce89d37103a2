"""Routed checks on hand-made polylines (no simulation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from craft_ui.board import DEFAULT_FIXTURE_GEOMETRY, Arrangement, Board, Fixture, FixtureType, Grid
from craft_ui.robot.sim.checks import (
    check_connector,
    check_fixture,
    check_item,
    check_slot,
    check_wrap,
)

R_CABLE = 0.0025
PEG = DEFAULT_FIXTURE_GEOMETRY[FixtureType.PEG]
U = DEFAULT_FIXTURE_GEOMETRY[FixtureType.U_CLIP]


def wrap_polyline(sign: int, turn_deg: float, r: float, z: float = R_CABLE) -> np.ndarray:
    """A cable coming along +x, wrapping a peg at the origin by ``turn_deg`` on the side given
    by ``sign`` (+1: clockwise seen from above, the peg on the traveller's right), leaving
    along a tangent."""
    pts = [(x, sign * r, z) for x in np.linspace(-0.2, 0.0, 40)]
    # Around the peg: centre at the origin, starting at angle +90° (sign +1) going clockwise.
    start = math.pi / 2 if sign > 0 else -math.pi / 2
    for a in np.linspace(0.0, math.radians(turn_deg), 40)[1:]:
        ang = start - sign * a
        pts.append((r * math.cos(ang), r * math.sin(ang), z))
    end = np.array(pts[-1])
    heading = np.array(
        [math.cos(-sign * math.radians(turn_deg)), math.sin(-sign * math.radians(turn_deg)), 0.0]
    )
    for t in np.linspace(0.0, 0.2, 40)[1:]:
        pts.append(tuple(end + t * heading))
    return np.array(pts)


R_WRAP = PEG.radius_m + R_CABLE + 0.0005


@pytest.mark.parametrize("turn", [30.0, 90.0, 180.0, 270.0])
@pytest.mark.parametrize("sign", [1, -1])
def test_wrap_routed_on_its_own_side_only(sign: int, turn: float) -> None:
    cable = wrap_polyline(sign, turn, R_WRAP)
    ok = check_wrap(cable, (0.0, 0.0), PEG.radius_m, PEG.height_m, sign, R_CABLE)
    wrong = check_wrap(cable, (0.0, 0.0), PEG.radius_m, PEG.height_m, -sign, R_CABLE)
    assert ok.routed, ok.detail
    assert not wrong.routed
    assert "wrong side" in wrong.detail


def test_clockwise_is_negative_winding_as_in_design() -> None:
    # A cable travelling +x with the peg on its right (below it, -y) is a '+' (clockwise) pass.
    cable = np.array([(x, R_WRAP, R_CABLE) for x in np.linspace(-0.1, 0.1, 50)])
    assert check_wrap(cable, (0.0, 0.0), PEG.radius_m, PEG.height_m, +1, R_CABLE).routed
    assert not check_wrap(cable, (0.0, 0.0), PEG.radius_m, PEG.height_m, -1, R_CABLE).routed


def test_straight_past_without_contact_is_not_routed() -> None:
    cable = np.array([(x, 0.03, R_CABLE) for x in np.linspace(-0.2, 0.2, 80)])
    for sign in (1, -1):
        res = check_wrap(cable, (0.0, 0.0), PEG.radius_m, PEG.height_m, sign, R_CABLE)
        assert not res.routed
    assert (
        "without touching"
        in check_wrap(cable, (0, 0), PEG.radius_m, PEG.height_m, 1, R_CABLE).detail
    )


def test_cable_over_the_top_is_not_routed() -> None:
    # Wrapped in plan view, but carried above the peg top.
    cable = wrap_polyline(1, 180.0, R_WRAP, z=PEG.height_m + 0.01)
    res = check_wrap(cable, (0.0, 0.0), PEG.radius_m, PEG.height_m, 1, R_CABLE)
    assert not res.routed


def test_loose_loop_is_not_routed() -> None:
    cable = wrap_polyline(1, 180.0, PEG.radius_m + 0.02)
    assert not check_wrap(cable, (0.0, 0.0), PEG.radius_m, PEG.height_m, 1, R_CABLE).routed


def test_end_stopping_at_the_peg_is_not_a_pass() -> None:
    cable = np.array([(x, R_WRAP, R_CABLE) for x in np.linspace(-0.2, 0.0, 50)])
    res = check_wrap(cable, (0.0, 0.0), PEG.radius_m, PEG.height_m, 1, R_CABLE)
    assert not res.routed
    assert "sweeps only" in res.detail


def _through_slot(offset_b: float, z: float, yaw: float = 0.0) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    a = np.linspace(-0.15, 0.15, 61)
    return np.stack([a * c - offset_b * s, a * s + offset_b * c, np.full_like(a, z)], axis=1)


@pytest.mark.parametrize("yaw", [0.0, 0.8, math.pi / 2])
def test_seated_in_a_u_clip(yaw: float) -> None:
    res = check_slot(_through_slot(0.0, R_CABLE, yaw), (0.0, 0.0), yaw, U, R_CABLE)
    assert res.routed, res.detail


def test_lying_beside_a_u_clip_is_not_seated() -> None:
    res = check_slot(_through_slot(U.radius_m + 0.004, R_CABLE), (0.0, 0.0), 0.0, U, R_CABLE)
    assert not res.routed


def test_resting_on_the_walls_is_not_seated() -> None:
    res = check_slot(_through_slot(0.0, U.height_m + R_CABLE), (0.0, 0.0), 0.0, U, R_CABLE)
    assert not res.routed
    assert "on top of the walls" in res.detail


def test_a_board_s_fixture_is_checked_at_its_hole_with_the_board_s_cable() -> None:
    board = Board(
        name="check-test",
        grid=Grid(30, 40, 0.0125),
        fixtures=Arrangement(
            (
                Fixture(0, FixtureType.CONNECTOR, (2, 4), 0.0),
                Fixture(1, FixtureType.PEG, (22, 30)),
            )
        ),
    )
    r_cable = board.cable.radius_m
    wrap = wrap_polyline(1, 180.0, board.geometry_of(1).radius_m + r_cable + 0.0005, r_cable)
    x, y = board.xy_of(1)
    at_peg = wrap + np.array([x, y, 0.0])
    assert check_fixture(board, 1, 1, at_peg).routed
    assert not check_fixture(board, 1, -1, at_peg).routed
    assert not check_fixture(board, 1, 1, wrap).routed  # around the board's origin instead


def test_across_the_slot_is_not_seated() -> None:
    # Crossing the clip at right angles to its slot: it would have to go through the walls.
    res = check_slot(_through_slot(0.0, R_CABLE, math.pi / 2), (0.0, 0.0), 0.0, U, R_CABLE)
    assert not res.routed


def test_y_clip_accepts_an_inserted_free_end() -> None:
    y = DEFAULT_FIXTURE_GEOMETRY[FixtureType.Y_CLIP]
    a = np.linspace(-0.2, 0.005, 60)
    cable = np.stack([a, np.zeros_like(a), np.full_like(a, R_CABLE)], axis=1)
    fixture = Fixture(5, FixtureType.Y_CLIP, (3, 3), 0.0)
    assert check_item(cable, fixture, (0.0, 0.0), y, 0, R_CABLE).routed
    assert not check_slot(cable, (0.0, 0.0), 0.0, y, R_CABLE).routed


def test_connector_needs_the_end_inside_pointing_in() -> None:
    g = DEFAULT_FIXTURE_GEOMETRY[FixtureType.CONNECTOR]
    # Socket open along +x (yaw 0): the cable comes from +x and ends inside.
    a = np.linspace(0.2, 0.0, 60)
    inserted = np.stack([a, np.zeros_like(a), np.full_like(a, R_CABLE)], axis=1)
    assert check_connector(inserted, (0.0, 0.0), 0.0, g, R_CABLE).routed
    short = inserted[:40]
    assert not check_connector(short, (0.0, 0.0), 0.0, g, R_CABLE).routed


def test_check_item_dispatches_c_clip_to_its_post() -> None:
    g = DEFAULT_FIXTURE_GEOMETRY[FixtureType.C_CLIP]
    from craft_ui.robot.sim.shapes import c_clip_post_radius

    r = c_clip_post_radius(g) + R_CABLE + 0.0005
    cable = wrap_polyline(-1, 120.0, r)
    f = Fixture(2, FixtureType.C_CLIP, (3, 3), 0.0)
    assert check_item(cable, f, (0.0, 0.0), g, -1, R_CABLE).routed
    assert not check_item(cable, f, (0.0, 0.0), g, 1, R_CABLE).routed
