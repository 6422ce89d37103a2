"""The planar geometry every layer (and many tests, as their oracle) relies on, checked
against values worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from craft_ui.geometry import (
    CONNECTOR_LEAD_M,
    INITIAL_SLACK_M,
    MIN_FREE_BEND_M,
    MIN_GRASP_GAP_M,
    Grasp,
    arc_lengths,
    grasp_on_polyline,
    initial_grasp_arcs,
    initial_midpoint,
    perpendicular_yaw,
    point_at_arc,
    points_at_arcs,
    polyline_length,
    random_cable_lay,
    resample,
    rot2,
    true_runs,
    unit,
    winding_angle,
    wrap_pi,
)
from tests.boards import make_board

L_SHAPE = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])
"""3 along +x, then 4 along +y: arc lengths 0, 3, 7."""


@pytest.mark.parametrize(
    ("angle", "folded"),
    [
        (0.0, 0.0),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3.0 * math.pi, math.pi),
        (1.5 * math.pi, -0.5 * math.pi),
        (-2.5 * math.pi, -0.5 * math.pi),
        (0.25, 0.25),
    ],
)
def test_wrap_pi_folds_into_minus_pi_exclusive_pi_inclusive(angle: float, folded: float) -> None:
    assert wrap_pi(angle) == pytest.approx(folded, abs=1e-12)
    assert -math.pi < wrap_pi(angle) <= math.pi


def test_rot2_and_unit() -> None:
    assert rot2(math.pi / 2.0) @ np.array([1.0, 0.0]) == pytest.approx([0.0, 1.0])
    assert np.linalg.det(rot2(0.7)) == pytest.approx(1.0)
    assert unit([3.0, 4.0]) == pytest.approx([0.6, 0.8])
    assert np.array_equal(unit([0.0, 0.0]), [0.0, 0.0])  # a zero vector stays zero


def test_arc_lengths_and_length() -> None:
    assert arc_lengths(L_SHAPE) == pytest.approx([0.0, 3.0, 7.0])
    assert polyline_length(L_SHAPE) == pytest.approx(7.0)
    assert len(arc_lengths(np.zeros((0, 2)))) == 0
    assert polyline_length(np.zeros((0, 2))) == 0.0


def test_point_at_arc_interpolates_clamps_and_gives_the_segment_tangent() -> None:
    p, t = point_at_arc(L_SHAPE, 1.5)
    assert p == pytest.approx([1.5, 0.0]) and t == pytest.approx([1.0, 0.0])
    p, t = point_at_arc(L_SHAPE, 5.0)
    assert p == pytest.approx([3.0, 2.0]) and t == pytest.approx([0.0, 1.0])
    p, t = point_at_arc(L_SHAPE, 3.0)  # a vertex belongs to the segment it starts
    assert p == pytest.approx([3.0, 0.0]) and t == pytest.approx([0.0, 1.0])
    assert point_at_arc(L_SHAPE, -1.0)[0] == pytest.approx([0.0, 0.0])
    assert point_at_arc(L_SHAPE, 99.0)[0] == pytest.approx([3.0, 4.0])
    with pytest.raises(ValueError, match="two points"):
        point_at_arc(L_SHAPE[:1], 0.0)


def test_precomputed_arc_lengths_and_many_points_match_point_at_arc_to_the_bit() -> None:
    rng = np.random.default_rng(3)
    line = np.cumsum(rng.normal(0.0, 0.01, (300, 2)), axis=0)
    line[40] = line[39]  # a zero-length segment
    cum = arc_lengths(line)
    s = np.concatenate([rng.uniform(-0.1, cum[-1] + 0.1, 200), cum[35:45], [0.0, cum[-1]]])
    many = points_at_arcs(line, s, cum_m=cum)
    assert many.shape == (len(s), 2)
    for q, got in zip(s, many, strict=True):
        want, tangent = point_at_arc(line, float(q))
        assert np.array_equal(got, want)
        p2, t2 = point_at_arc(line, float(q), cum_m=cum)
        assert np.array_equal(p2, want) and np.array_equal(t2, tangent)


def test_resample_keeps_both_ends_at_equal_spacing() -> None:
    r = resample(L_SHAPE, 0.5)
    assert len(r) == 15
    assert r[0] == pytest.approx(L_SHAPE[0]) and r[-1] == pytest.approx(L_SHAPE[-1])
    assert np.linalg.norm(np.diff(r, axis=0), axis=1) == pytest.approx(np.full(14, 0.5))


def test_perpendicular_yaw_true_runs_and_winding() -> None:
    assert perpendicular_yaw([1.0, 0.0]) == pytest.approx(math.pi / 2.0)
    assert perpendicular_yaw([0.0, -1.0]) == pytest.approx(0.0)
    assert perpendicular_yaw([-1.0, 0.0]) == pytest.approx(-math.pi / 2.0)
    mask = np.array([True, True, False, True, False, False, True])
    assert true_runs(mask) == [(0, 2), (3, 4), (6, 7)]
    assert true_runs(np.zeros(3, bool)) == []
    a = np.linspace(0.0, 1.5 * math.pi, 50)
    arc = np.stack([np.cos(a), np.sin(a)], axis=1) + np.array([2.0, 1.0])
    assert winding_angle(arc, [2.0, 1.0]) == pytest.approx(1.5 * math.pi)
    assert winding_angle(arc[::-1], [2.0, 1.0]) == pytest.approx(-1.5 * math.pi)


def test_grasp_yaw_convention() -> None:
    # The cable runs along +y: the plan's yaw is +90°, the jaws close along ±x.
    g = Grasp((0.1, 0.2), math.pi / 2.0, 0.3)
    assert g.jaw_yaw_rad == pytest.approx(math.pi)
    across = Grasp.across((0.1, 0.2), 0.0)
    assert across.cable_yaw_rad == pytest.approx(-math.pi / 2.0) and across.arc_m is None
    assert Grasp.across((0.0, 0.0), g.jaw_yaw_rad).cable_yaw_rad == pytest.approx(math.pi / 2)
    assert g.to_json() == {"xy_m": [0.1, 0.2], "yaw_deg": 180.0, "arc_m": 0.3}
    on = grasp_on_polyline(L_SHAPE, 5.0)
    assert on.xy_board_m == pytest.approx((3.0, 2.0)) and on.arc_m == 5.0
    assert on.cable_yaw_rad == pytest.approx(math.pi / 2.0)


def _straight_cable(start: tuple[float, float], heading_rad: float, length_m: float) -> np.ndarray:
    s = np.linspace(0.0, length_m, 751)[:, None]
    return np.asarray(start) + s * np.array([math.cos(heading_rad), math.sin(heading_rad)])


def test_initial_grasp_arcs_follow_the_paper_where_the_cable_reaches_m() -> None:
    f0, f1, f2 = (0.0, 0.0), (0.2, 0.0), (0.2, 0.1)
    cable = _straight_cable((0.015, 0.0), 0.0, 1.5)
    arc_f, arc_l = initial_grasp_arcs(f0, f1, f2, 0.025, cable)
    assert arc_f == pytest.approx(0.1)  # d(F0, F1)/2
    assert arc_l == pytest.approx(0.1 + 0.1 + 0.05)  # + d(F0, F1)/2 + d(F1, F2)/2
    # No F2: the cable goes on straight, d(F1, F2) taken as d(F0, F1).
    assert initial_grasp_arcs(f0, f1, None, 0.025, cable)[1] == pytest.approx(0.3)
    m_xy, m_z = initial_midpoint(f0, f1, 0.025)
    assert m_xy == pytest.approx((0.1, 0.0)) and m_z == pytest.approx(0.025)


def test_initial_grasp_arcs_leave_slack_to_m_when_f1_is_behind_the_connector() -> None:
    f0, f1, f2 = (0.0, 0.0), (-0.06, 0.0), (-0.06, 0.1)
    cable = _straight_cable((0.015, 0.0), 0.0, 1.5)  # leaving F0 away from F1
    arc_f, arc_l = initial_grasp_arcs(f0, f1, f2, 0.025, cable)
    to_m = math.hypot(-0.03 - 0.015, 0.0, 0.025)
    assert arc_f == pytest.approx(to_m + INITIAL_SLACK_M) and arc_f > 0.03
    assert arc_l == pytest.approx(arc_f + 0.03 + 0.05)


def test_initial_grasp_arcs_leave_g_f_a_free_bend_past_the_connectors_lead() -> None:
    # F1 6 cm off, the exit facing 45° aside: d(F0, F1)/2 and the straight way to M plus
    # slack (3.8 cm) would close G_F's jaws 8 mm past the lead's end, no room to bend.
    f0, f1, f2 = (0.0, 0.0), (0.06, 0.0), (0.15, 0.05)
    exit_xy = (0.015 / math.sqrt(2.0), -0.015 / math.sqrt(2.0))
    cable = _straight_cable(exit_xy, -math.pi / 4.0, 1.5)
    arc_f, arc_l = initial_grasp_arcs(f0, f1, f2, 0.025, cable)
    m_xy, m_z = initial_midpoint(f0, f1, 0.025)
    assert max(0.03, math.dist((*exit_xy, 0.0), (*m_xy, m_z)) + INITIAL_SLACK_M) < 0.04
    assert arc_f == pytest.approx(CONNECTOR_LEAD_M + MIN_FREE_BEND_M)
    assert arc_l == pytest.approx(arc_f + 0.03 + math.dist(f1, f2) / 2.0)


def test_initial_grasp_arcs_move_g_l_along_the_cable_into_reach() -> None:
    f0, f1, f2 = (0.0, 0.0), (0.2, 0.0), (0.2, 0.1)
    cable = _straight_cable((0.015, 0.0), 0.0, 1.5)
    arc_f, nominal = initial_grasp_arcs(f0, f1, f2, 0.025, cable)
    # Out of reach from x = 0.18 m on: G_L comes back in 1 cm steps, but keeps its gap.
    arc_f2, arc_l = initial_grasp_arcs(f0, f1, f2, 0.025, cable, lambda xy: xy[0] < 0.18)
    assert arc_f2 == arc_f
    assert arc_l == pytest.approx(nominal - 0.09)
    assert point_at_arc(cable, arc_l)[0][0] < 0.18 <= point_at_arc(cable, arc_l + 0.01)[0][0]
    # In reach only closer to G_F than the gap: the nominal arc (the caller names it).
    near_gf = 0.015 + arc_f + MIN_GRASP_GAP_M - 0.005
    none = initial_grasp_arcs(f0, f1, f2, 0.025, cable, lambda xy: xy[0] < near_gf)
    assert none == (arc_f, nominal)
    # A cable too short for G_L: the nominal arcs, unsearched.
    short = _straight_cable((0.015, 0.0), 0.0, 0.2)
    assert initial_grasp_arcs(f0, f1, f2, 0.025, short, lambda xy: False) == (arc_f, nominal)


def test_random_cable_lay_is_deterministic_whole_and_clear_of_fixtures() -> None:
    board = make_board(
        [(0, "connector", (2, 20), 0.0), (1, "peg", (12, 20), None), (2, "peg", (20, 10), None)]
    )
    lay = random_cable_lay(board, seed=4)
    assert np.array_equal(lay, random_cable_lay(board, seed=4))
    assert not np.array_equal(lay, random_cable_lay(board, seed=5))
    assert polyline_length(lay) == pytest.approx(board.cable.length_m, rel=1e-6)
    for fid in (1, 2):
        r = board.geometry_of(fid).radius_m
        assert np.min(np.linalg.norm(lay - board.xy_of(fid), axis=1)) >= r + 0.012 - 1e-9
