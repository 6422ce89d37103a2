"""The board view's geometry: texture warp, rays, route wraps, calibration fit, picking."""

from __future__ import annotations

import math

import numpy as np
import pytest

from craft_ui.annotate.calibration import fit_homography
from craft_ui.app import pick_fixture
from craft_ui.app.board_view import (
    T_board_from_texture,
    plate_extent,
    raw_photo_geometry,
    ray_hit_plane,
    route_path_xy,
    texture_size_px,
    warp_photo_to_board,
)
from craft_ui.app.errors import CalibrationError
from craft_ui.board import Board, Fixture, FixtureType, parse_route
from tests.app.conftest import H_TEST, photo_of


def test_warped_photo_puts_each_fixture_disc_on_its_hole(board: Board) -> None:
    photo = photo_of(board, H_TEST)
    ext = plate_extent(board)
    tex = warp_photo_to_board(photo, H_TEST, ext)
    size = texture_size_px(ext)
    assert tex.shape == (size[1], size[0], 3)
    T_tex_board = np.linalg.inv(T_board_from_texture(ext, size))
    for f in board.fixtures:
        x, y = board.grid.xy_of_hole(f.hole)
        c, r, _ = T_tex_board @ (x, y, 1.0)
        # The red disc (8 px in the photo, ~11 px here) is centred on the hole.
        patch = tex[round(r) - 2 : round(r) + 3, round(c) - 2 : round(c) + 3].reshape(-1, 3)
        assert np.all(patch[:, 0] > 180) and np.all(patch[:, 1] < 80), f"F{f.id}"
    # And an empty hole is dark grey, not red.
    x, y = board.grid.xy_of_hole((3, 3))
    c, r, _ = T_tex_board @ (x, y, 1.0)
    assert tex[round(r), round(c), 0] < 120


def test_ray_hits_board_plane_in_board_frame(board: Board) -> None:
    T = board.placement.T_robot_board
    target_board = np.array([0.1, 0.2, 0.0])
    target = board.placement.robot_from_board(target_board)
    origin = target + np.array([0.4, -0.1, 0.5])
    d = (target - origin) / np.linalg.norm(target - origin)
    hit = ray_hit_plane(origin, d, T)
    assert hit is not None and np.allclose(hit, target_board[:2])
    assert ray_hit_plane(origin, -d, T) is None  # plane behind the camera
    assert ray_hit_plane(origin, (1.0, 0.0, 0.0), T) is None  # parallel


def test_ray_hits_rotated_board() -> None:
    from craft_ui.board import Placement

    p = Placement((0.3, 0.1, 0.02), 90.0)
    hit = ray_hit_plane(
        p.robot_from_board((0.05, 0.0, 0.0)) + np.array([0.0, 0.0, 1.0]),
        (0, 0, -1.0),
        p.T_robot_board,
    )
    assert hit is not None and np.allclose(hit, (0.05, 0.0), atol=1e-12)


def _turn_sign(path: np.ndarray, centre: np.ndarray, k0: int, k1: int) -> float:
    """Sum of signed angle steps of the path about a centre between indices (CCW > 0)."""
    a = np.arctan2(path[k0:k1, 1] - centre[1], path[k0:k1, 0] - centre[0])
    return float(np.sum(np.angle(np.exp(1j * np.diff(a)))))


@pytest.mark.parametrize("sign", ["+", "-"])
def test_route_wraps_each_peg_on_its_signed_side(board: Board, sign: str) -> None:
    route = parse_route(f"0, {sign}1, +2", board.fixtures)
    path = route_path_xy(board, route)
    c = board.xy_of(1)
    r = board.fixture_geometry[FixtureType.PEG].radius_m + board.cable.radius_m
    near = np.flatnonzero(np.abs(np.hypot(*(path - c).T) - r) < 1e-9)
    assert len(near) >= 2
    swept = _turn_sign(path, c, near[0], near[-1] + 1)
    # '+': clockwise seen from above, the angle about the peg decreases.
    assert swept < 0 if sign == "+" else swept > 0
    # The cable never cuts through the peg.
    assert np.min(np.hypot(*(path - c).T)) >= r - 1e-9


def test_route_wrap_angle_matches_difficulty(board: Board) -> None:
    from craft_ui.planner import difficulty

    route = parse_route("0, -1, +2, 3", board.fixtures)
    d = difficulty(board, route)
    path = route_path_xy(board, route)
    ids = route.fixture_ids

    def q(fid: int) -> float:
        f = board.fixtures.by_id(fid)
        return (
            board.fixture_geometry[f.type].radius_m + board.cable.radius_m if f.type.signed else 0.0
        )

    for k in (1, 2):
        c = board.xy_of(ids[k])
        near = np.flatnonzero(np.abs(np.hypot(*(path - c).T) - q(ids[k])) < 1e-9)
        swept = abs(math.degrees(_turn_sign(path, c, near[0], near[-1] + 1)))
        # θ_r is taken between centre lines, the path between tangents: they differ by at
        # most the tangents' angles to the centre lines on either side.
        slack = sum(
            math.degrees(
                math.asin(
                    (q(ids[a]) + q(ids[b]))
                    / float(np.hypot(*(board.xy_of(ids[b]) - board.xy_of(ids[a]))))
                )
            )
            for a, b in ((k - 1, k), (k, k + 1))
        )
        assert abs(swept - d.turning_per_item_deg[k]) <= slack + 0.5


def test_fit_homography_recovers_h_and_reports_error() -> None:
    xy = np.array([[0, 0], [0.3, 0], [0.3, 0.4], [0, 0.4], [0.15, 0.2]])
    uv = np.concatenate([xy, np.ones((5, 1))], axis=1) @ H_TEST.T
    uv = uv[:, :2] / uv[:, 2:3]
    fit = fit_homography(uv_px=uv, xy_board_m=xy)
    assert fit.rms_px < 1e-3 and np.allclose(fit.H, H_TEST, rtol=1e-4, atol=1e-2)
    assert not fit.mirrored and len(fit.residuals_px) == 5
    # A typo in one hole shows as that point's large residual.
    bad = xy.copy()
    bad[4] = (0.15 + 0.0125, 0.2)
    fit = fit_homography(uv_px=uv, xy_board_m=bad)
    assert int(np.argmax(fit.residuals_px)) == 4 and fit.residuals_px[4] > 5.0
    # Swapped columns and rows mirror the board.
    assert fit_homography(uv_px=uv, xy_board_m=xy[:, ::-1]).mirrored
    with pytest.raises(CalibrationError, match="at least 4"):
        fit_homography(uv_px=uv[:3], xy_board_m=xy[:3])
    with pytest.raises(CalibrationError, match="one line"):
        fit_homography(uv_px=uv[:4], xy_board_m=[[0, 0], [0.1, 0], [0.2, 0], [0.3, 0]])


def test_raw_photo_fits_inside_plate_and_matches_its_image_node(board: Board) -> None:
    import viser.transforms as vtf

    from craft_ui.app.board_view import RAW_PHOTO_WXYZ

    ext = plate_extent(board)
    W, H = 900, 700
    rw, rh, T = raw_photo_geometry(ext, (W, H))
    for uv in ((0, 0), (W, 0), (0, H), (W, H)):
        q = T @ (*uv, 1.0)
        assert ext.x_min_m - 1e-12 <= q[0] <= ext.x_max_m + 1e-12
        assert ext.y_min_m - 1e-12 <= q[1] <= ext.y_max_m + 1e-12
    # viser draws pixel (u, v) at local ((u/W - 0.5)·rw, (v/H - 0.5)·rh, 0) of the node.
    R = vtf.SO3(np.asarray(RAW_PHOTO_WXYZ)).as_matrix()
    for u, v in ((0, 0), (123, 456), (W, H)):
        local = np.array([(u / W - 0.5) * rw, (v / H - 0.5) * rh, 0.0])
        xyz = R @ local + (*ext.centre_xy_m, 0.0)
        q = T @ (u, v, 1.0)
        assert np.allclose(xyz[:2], q[:2]) and abs(xyz[2]) < 1e-12
    # Not a mirror image: orientation is kept (screen u right, v down ↔ board y, x).
    assert np.linalg.det(T[:2, :2]) < 0


def test_pick_fixture_prefers_the_fixture_the_ray_hits_first(board: Board) -> None:
    # A ray grazing the top of peg F1 from the side, landing beyond it on the board.
    g = board.fixture_geometry[FixtureType.PEG]
    c = board.xy_of(1)
    top = np.array([c[0], c[1], g.height_m * 0.9])
    origin_b = top + np.array([0.3, 0.0, 0.3])
    T = board.placement
    o = T.robot_from_board(origin_b)
    d = T.robot_from_board(top) - o
    d /= np.linalg.norm(d)
    assert pick_fixture(board, o, d) == 1
    hit = ray_hit_plane(o, d, T.T_robot_board)
    assert hit is not None and board.grid.nearest_hole(hit) != board.fixtures.by_id(1).hole
    # A ray straight down on an empty hole hits nothing.
    empty = T.robot_from_board((*board.grid.xy_of_hole((3, 3)), 0.0))
    assert pick_fixture(board, empty + np.array([0.0, 0.0, 0.5]), (0, 0, -1.0)) is None


def test_unsigned_items_pass_through_centres(board: Board) -> None:
    b = board.with_(
        fixtures=board.fixtures.replace(Fixture(4, FixtureType.U_CLIP, (5, 30), 0.0)), routes={}
    )
    path = route_path_xy(b, parse_route("0, -1, 4", b.fixtures))
    assert np.allclose(path[-1], b.xy_of(4)) and np.allclose(path[0], b.xy_of(0))


def test_route_arrows_point_from_each_item_to_the_next(board: Board) -> None:
    from craft_ui.app.board_view import route_direction_marks

    route = parse_route("0, -1, +2, 3", board.fixtures)
    marks = route_direction_marks(route_path_xy(board, route))
    assert len(marks) == 3  # one per leg: F0→F1, F1→F2, F2→F3
    for (a, b), (i, j) in zip(marks, [(0, 1), (1, 2), (2, 3)], strict=True):
        leg = board.xy_of(route.items[j].fixture_id) - board.xy_of(route.items[i].fixture_id)
        assert float(np.dot(b - a, leg)) > 0.95 * np.linalg.norm(b - a) * np.linalg.norm(leg)


def test_a_calibrated_photo_is_shown_beyond_the_hole_pattern(photo_board: Board) -> None:
    bare = plate_extent(photo_board.with_(image=None, camera=None))
    shown = plate_extent(photo_board)
    pitch = photo_board.grid.pitch_m
    assert bare.x_min_m == pytest.approx(-1.5 * pitch)
    assert (
        shown.x_min_m <= -4.9 * pitch and shown.y_max_m >= photo_board.grid.size_m[1] + 4.9 * pitch
    )
