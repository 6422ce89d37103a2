"""Cable tracing from F0: round trip against the renderer's truth, crossings, losses, errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from craft_ui.annotate import (
    CalibrationError,
    ImageError,
    Rendering,
    RenderOptions,
    TraceError,
    render_overhead,
    trace_cable,
)
from craft_ui.annotate.shapes import connector_exit_m
from craft_ui.annotate.trace import grasp_arcs_m, grasp_at
from craft_ui.board import Board, CableSpec, load_board
from craft_ui.geometry import arc_lengths, point_at_arc, resample
from craft_ui.planner import build_plan, default_cable_lay
from tests.boards import make_board

from .conftest import H, W, crossing_case, distance_to

TRACE_JSON_KEYS = {
    "status",
    "length_m",
    "points_px",
    "points_board_m",
    "grasp_follow",
    "grasp_lead",
}
"""The keys of ``craft-ui trace --json``."""


def _coverage(result_pts: np.ndarray, truth: np.ndarray, tol_m: float = 0.003) -> float:
    return float(np.mean(distance_to(resample(truth, 0.004), result_pts) <= tol_m))


@pytest.mark.parametrize("case", ["clean", "hard"])
def test_round_trip_recovers_the_centreline(
    board: Board, case: str, request: pytest.FixtureRequest
) -> None:
    r: Rendering = request.getfixturevalue(case)
    res = trace_cable(r.image_rgb, board, r.truth.camera)
    truth = r.truth.centreline_board_m
    assert res.status == "complete"
    assert res.length_m == pytest.approx(arc_lengths(truth)[-1], abs=0.02)
    assert _coverage(res.points_board_m, truth) > 0.99
    lateral = distance_to(res.points_board_m, truth)
    assert np.median(lateral) < 0.001 and np.percentile(lateral, 95) < 0.002
    assert np.allclose(res.points_board_m[0], truth[0], atol=1e-9)  # starts at F0's exit
    spacing = np.diff(arc_lengths(res.points_board_m))
    assert np.allclose(spacing, spacing.mean(), rtol=0.05) and spacing.mean() == pytest.approx(
        0.002, rel=0.05
    )
    assert np.allclose(res.points_px, r.truth.camera.pixel_from_board(res.points_board_m))


@pytest.mark.parametrize("case", ["clean", "hard"])
def test_initial_grasps_match_the_truth(
    board: Board, case: str, request: pytest.FixtureRequest
) -> None:
    r: Rendering = request.getfixturevalue(case)
    res = trace_cable(r.image_rgb, board, r.truth.camera)
    s_f, s_l = grasp_arcs_m(board, res.points_board_m)
    d01 = float(np.linalg.norm(board.xy_of(1) - board.xy_of(0)))
    assert s_f == pytest.approx(d01 / 2.0)
    assert s_l == pytest.approx(d01 + float(np.linalg.norm(board.xy_of(2) - board.xy_of(1))) / 2.0)
    for got, s in ((res.grasp_follow, s_f), (res.grasp_lead, s_l)):
        want = grasp_at(r.truth.centreline_board_m, s, 0.006)
        assert got is not None and want is not None
        assert got.arc_m == pytest.approx(s)
        assert math.dist(got.xy_board_m, want.xy_board_m) < 0.003
        d_yaw = (got.cable_yaw_rad - want.cable_yaw_rad) % math.pi
        assert min(d_yaw, math.pi - d_yaw) < math.radians(8.0)
        # The jaws close perpendicular to the traced cable there.
        _, tangent = point_at_arc(res.points_board_m, s)
        jaw = got.jaw_yaw_rad
        assert abs(math.cos(jaw) * tangent[0] + math.sin(jaw) * tangent[1]) < 0.15


def test_initial_grasps_are_where_the_plan_grasps(board: Board, clean: Rendering) -> None:
    """The GUI draws the trace's initial grasps: they are the ones the plan made from that
    trace takes, wherever the planner's rule moves them from the paper's arcs."""
    # F1 behind the connector: G_F is moved past d(F0, F1)/2 (the straight way to M + slack).
    behind = make_board(
        [
            (0, "connector", (10, 20), 0.0),
            (1, "peg", (6, 20), None),
            (2, "c_clip", (6, 30), 0.0),
        ],
        routes={"default": "0, -1, +2"},
    )
    lay = default_cable_lay(behind)
    s_f, s_l = grasp_arcs_m(behind, lay)
    d01 = float(np.linalg.norm(behind.xy_of(1) - behind.xy_of(0)))
    assert s_f > d01 / 2.0 + 0.005
    for b, cable in ((board, clean.truth.centreline_board_m), (behind, lay)):
        plan = build_plan(b, b.route(), cable)
        s_f, s_l = grasp_arcs_m(b, cable)
        for phase, action, s in (("GF", "grip", s_f), ("G0", "cage", s_l)):
            step = next(t for t in plan.steps if t.phase == phase and t.action == action)
            got = grasp_at(cable, s, 0.006)
            assert got is not None
            assert got.xy_board_m == pytest.approx((step.pose.x_m, step.pose.y_m), abs=1e-12)


def test_goes_straight_through_a_crossing() -> None:
    b, line = crossing_case()
    r = render_overhead(b, RenderOptions(seed=0, width_px=W, height_px=H), centreline_board_m=line)
    res = trace_cable(r.image_rgb, b, r.truth.camera)
    assert res.status == "complete"
    assert _coverage(res.points_board_m, line) > 0.99
    # Order matters at a crossing: compare point by point along the arc.
    for s in np.arange(0.05, arc_lengths(line)[-1] - 0.02, 0.05):
        p, _ = point_at_arc(res.points_board_m, float(s))
        q, _ = point_at_arc(line, float(s))
        assert np.linalg.norm(p - q) < 0.006, f"off the cable's order at s = {s:.2f} m"


def test_a_cut_cable_is_lost_where_it_is_cut(board: Board, clean: Rendering) -> None:
    img = clean.image_rgb.copy()
    cam = clean.truth.camera
    p, _ = point_at_arc(clean.truth.centreline_board_m, 0.60)
    u, v = np.round(cam.pixel_from_board(p)).astype(int)
    img[v - 30 : v + 31, u - 30 : u + 31] = np.median(img.reshape(-1, 3), axis=0).astype(np.uint8)
    res = trace_cable(img, board, cam)
    assert res.status == "lost"
    assert res.lost_at_m is not None and 0.50 < res.lost_at_m < 0.62
    assert res.grasp_follow is not None  # the first grasps lie before the cut


def test_a_gap_painted_out_as_hidden_is_bridged_as_under_a_fixture(
    board: Board, clean: Rendering
) -> None:
    # A cut, as a look paints an arm out: told the pixels were hidden, the walk goes on
    # beneath them; the same gap, seen as bare board, ends the trace.
    img = clean.image_rgb.copy()
    cam = clean.truth.camera
    truth = clean.truth.centreline_board_m
    p, _ = point_at_arc(truth, 0.60)
    u, v = np.round(cam.pixel_from_board(p)).astype(int)
    # 41 px, about 4.6 cm: longer than a bare gap's reach, shorter than one under a fixture.
    img[v - 20 : v + 21, u - 20 : u + 21] = np.median(img.reshape(-1, 3), axis=0).astype(np.uint8)
    hidden = np.zeros(img.shape[:2], dtype=bool)
    hidden[v - 20 : v + 21, u - 20 : u + 21] = True
    assert trace_cable(img, board, cam).status == "lost"
    res = trace_cable(img, board, cam, hidden=hidden)
    assert res.status == "complete"
    assert _coverage(res.points_board_m, truth) > 0.9
    with pytest.raises(ImageError, match="hidden pixels"):
        trace_cable(img, board, cam, hidden=hidden[:-1])


def test_a_cable_that_turns_back_beneath_a_painted_out_arm_is_followed_to_its_end() -> None:
    # A long cable lies off the plate beneath the robot, as seen in the free end's looks:
    # it goes in under the painted-out arm and comes out again after a hairpin, 10 cm
    # along the arm's edge and heading back. A fixture's reach and cone do not bridge that;
    # the 16 cm coiled beneath it are not in the trace, and no untraced cable is in view.
    b = make_board([(0, "connector", (15, 3), 90.0)])
    exit_xy, u = connector_exit_m(b)
    n = np.array([-u[1], u[0]])
    r_m, leg_m = 0.05, 0.25
    out_leg = [exit_xy + u * s for s in np.linspace(0.0, leg_m, 60)]
    centre = exit_xy + u * leg_m + n * r_m
    turn = [
        centre - n * r_m * math.cos(t) + u * r_m * math.sin(t) for t in np.linspace(0, math.pi, 60)
    ]
    back_leg = [exit_xy + n * 2 * r_m + u * s for s in np.linspace(leg_m, 0.05, 60)]
    line = resample(np.array(out_leg + turn + back_leg), 0.002)
    b = b.with_(cable=CableSpec(length_m=float(arc_lengths(line)[-1]), radius_m=b.cable.radius_m))
    r = render_overhead(b, RenderOptions(seed=0, width_px=W, height_px=H), centreline_board_m=line)
    cam = r.truth.camera
    corners = [exit_xy + u * (leg_m - 0.03) - n * 0.03, exit_xy + u * (leg_m + 0.08) + n * 0.13]
    (u0, v0), (u1, v1) = np.sort(cam.pixel_from_board(np.array(corners)), axis=0).astype(int)
    img = r.image_rgb.copy()
    img[v0:v1, u0:u1] = np.median(img.reshape(-1, 3), axis=0).astype(np.uint8)
    hidden = np.zeros(img.shape[:2], dtype=bool)
    hidden[v0:v1, u0:u1] = True

    res = trace_cable(img, b, cam, hidden=hidden)
    assert res.status == "complete"
    assert np.linalg.norm(res.points_board_m[-1] - line[-1]) < 0.01  # at the free end
    shown = line[~hidden[tuple(np.round(cam.pixel_from_board(line)[:, ::-1]).astype(int).T)]]
    assert np.mean(distance_to(shown, res.points_board_m) < 0.003) > 0.95  # what is in view
    assert trace_cable(img, b, cam).status == "lost"


def test_a_walk_onto_the_tail_at_a_shallow_crossing_is_walked_again(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The free end's look on a board drawn with seed 3301 (tier 2), the cable as it lay: the
    # route's last loop crosses the tail 8 cm from the free end at a shallow angle. The
    # tail is the straighter way on from the loop, so the greedy walk ended at the free end
    # 0.69 m along the 1.5 m cable; walked again with the loop taken there, it came back
    # to the crossing and stopped where the two strands share a stretch of skeleton.
    from craft_ui.annotate import walk as walk_module

    here = Path(__file__).parent / "data" / "tail_crossing"
    line = resample(np.array(json.loads((here / "line.json").read_text())), 0.002)
    b = load_board(here)
    b = b.with_(cable=CableSpec(length_m=float(arc_lengths(line)[-1]), radius_m=b.cable.radius_m))
    r = render_overhead(
        b, RenderOptions(seed=0, width_px=1280, height_px=720), centreline_board_m=line
    )

    res = trace_cable(r.image_rgb, b, r.truth.camera)
    assert res.status != "lost"
    assert _coverage(res.points_board_m, line) > 0.95
    assert np.linalg.norm(res.points_board_m[-1] - line[-1]) < 0.01  # at the free end
    monkeypatch.setattr(walk_module, "_MAX_BACKTRACKS", 0)
    greedy = trace_cable(r.image_rgb, b, r.truth.camera)
    assert greedy.status == "lost" and greedy.length_m < 0.8
    monkeypatch.setattr(walk_module, "_MAX_BACKTRACKS", 16)
    monkeypatch.setattr(walk_module, "_CROSSING_WIDTHS", 0.0)
    once_only = trace_cable(r.image_rgb, b, r.truth.camera)
    assert once_only.status == "lost" and once_only.length_m < float(arc_lengths(line)[-1]) - 0.05


def test_json_shape(board: Board, clean: Rendering) -> None:
    d = trace_cable(clean.image_rgb, board, clean.truth.camera).to_json()
    assert set(d) == TRACE_JSON_KEYS
    assert len(d["points_px"]) == len(d["points_board_m"]) > 100
    assert all(len(p) == 2 for p in d["points_px"][:5])
    assert set(d["grasp_follow"]) == set(d["grasp_lead"]) == {"xy_m", "yaw_deg", "arc_m"}


def test_wrong_size_image(board: Board, clean: Rendering) -> None:
    with pytest.raises(ImageError, match="calibration is for 960×540"):
        trace_cable(clean.image_rgb[:400, :700].copy(), board, clean.truth.camera)
    with pytest.raises(ImageError, match="8-bit"):
        trace_cable(clean.image_rgb.astype(np.float32), board, clean.truth.camera)  # type: ignore[arg-type]


def test_board_without_calibration(board: Board, clean: Rendering) -> None:
    with pytest.raises(CalibrationError, match="no camera calibration"):
        trace_cable(clean.image_rgb, board)


def test_placeholder_calibration(board: Board, clean: Rendering) -> None:
    from craft_ui.board import Camera

    ident = Camera(H_pixel_from_board=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)))
    with pytest.raises(CalibrationError, match="does not frame the board"):
        trace_cable(clean.image_rgb, board, ident)


def test_no_cable_near_f0(board: Board, clean: Rendering) -> None:
    # The cable drawn away from F0: nothing leaves the connector.
    line = clean.truth.centreline_board_m[200:]
    r = render_overhead(
        board, RenderOptions(seed=1, width_px=W, height_px=H), centreline_board_m=line
    )
    with pytest.raises(TraceError, match="no cable found within"):
        trace_cable(r.image_rgb, board, r.truth.camera)
