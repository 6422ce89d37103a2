"""Fixture footprints on the board plane and the plate outline, shared by the renderer and
the tracer (which masks fixtures out of the cable segmentation).

All shapes are polygons in board-frame metres, built from ``board.fixture_geometry`` and
the fixture's yaw, so the image and the suppression masks always agree with the board file.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Camera, Fixture, FixtureType

Array = npt.NDArray[np.float64]

PLATE_BORDER_M = 0.075
"""Plate edge beyond the outermost holes. ``random_cable_lay`` lets the cable wander up to
6 cm past the hole pattern, so the plate is grown enough to keep the whole cable on it."""

HOLE_RADIUS_M = 0.003
"""Radius of a board hole (an M6 clearance hole, drawn dark)."""


def circle_m(centre: npt.ArrayLike, radius_m: float, n: int = 40) -> Array:
    """A circle as an (n, 2) polygon."""
    c = np.asarray(centre, dtype=float)[:2]
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return c + radius_m * np.stack([np.cos(a), np.sin(a)], axis=1)


def box_m(
    centre: npt.ArrayLike, yaw_rad: float, half_u_m: float, half_n_m: float, offset_u_m: float = 0.0
) -> Array:
    """A rectangle with half-sizes along the yaw direction u and its normal n, as (4, 2)."""
    c = np.asarray(centre, dtype=float)[:2]
    u = np.array([math.cos(yaw_rad), math.sin(yaw_rad)])
    n = np.array([-u[1], u[0]])
    c = c + offset_u_m * u
    return np.stack(
        [
            c - half_u_m * u - half_n_m * n,
            c + half_u_m * u - half_n_m * n,
            c + half_u_m * u + half_n_m * n,
            c - half_u_m * u + half_n_m * n,
        ]
    )


def local_to_board(centre: npt.ArrayLike, yaw_rad: float, pts_local: npt.ArrayLike) -> Array:
    """Map (…, 2) points given in a fixture's (u, n) frame to the board frame."""
    c = np.asarray(centre, dtype=float)[:2]
    p = np.asarray(pts_local, dtype=float)
    cs, sn = math.cos(yaw_rad), math.sin(yaw_rad)
    R = np.array([[cs, -sn], [sn, cs]])
    return p @ R.T + c


def footprint_m(board: Board, fixture: Fixture, margin_m: float = 0.0) -> Array:
    """The convex outline of a fixture on the board plane (pegs and C-clips round; U/Y-clips
    and connectors a rectangle of ``length_m`` along the yaw by 2·``radius_m`` across),
    grown outward by ``margin_m``."""
    g = board.fixture_geometry[fixture.type]
    centre = board.grid.xy_of_hole(fixture.hole)
    if fixture.type in (FixtureType.PEG, FixtureType.C_CLIP):
        return circle_m(centre, g.radius_m + margin_m)
    return box_m(centre, fixture.yaw_rad, g.length_m / 2.0 + margin_m, g.radius_m + margin_m)


def connector_exit_m(board: Board) -> tuple[Array, Array]:
    """Where the cable leaves F0 and the unit exit direction, board frame (the same start as
    :func:`craft_ui.geometry.random_cable_lay`)."""
    f0 = board.fixtures.by_id(0)
    g = board.fixture_geometry[FixtureType.CONNECTOR]
    u = np.array([math.cos(f0.yaw_rad), math.sin(f0.yaw_rad)])
    return board.grid.xy_of_hole(f0.hole) + (g.length_m / 2.0) * u, u


def plate_rect_m(board: Board) -> tuple[Array, Array]:
    """Lower and upper corners of the board plate, board frame."""
    lo = np.array([-PLATE_BORDER_M, -PLATE_BORDER_M])
    hi = np.array(board.grid.size_m) + PLATE_BORDER_M
    return lo, hi


def top_offset_m(camera: Camera, xy_board_m: npt.ArrayLike, height_m: float) -> Array:
    """Where the image shows a point ``height_m`` above the board, relative to its foot, as a
    shift on the board plane (parallax). Zero unless the camera's K and T_cam_board are known."""
    if camera.K is None or camera.T_cam_board is None or height_m == 0.0:
        return np.zeros(2)
    K = np.asarray(camera.K, dtype=float)
    T = np.asarray(camera.T_cam_board, dtype=float)
    x, y = np.asarray(xy_board_m, dtype=float)[:2]
    pc = T[:3, :3] @ np.array([x, y, height_m]) + T[:3, 3]
    if pc[2] <= 1e-6:
        return np.zeros(2)
    uvw = K @ pc
    seen = camera.board_from_pixel(uvw[:2] / uvw[2])
    return np.asarray(seen, dtype=float) - np.array([x, y])


def _poly_px(camera: Camera, poly_m: Array) -> npt.NDArray[np.int32]:
    return np.round(camera.pixel_from_board(poly_m) * 16.0).astype(np.int32)


def grown_footprint_m(board: Board, fixture_id: int, margin_m: float) -> Array:
    """The footprint of the fixture ``fixture_id`` grown outward by ``margin_m``."""
    return footprint_m(board, board.fixtures.by_id(fixture_id), margin_m)


def board_masks(
    board: Board,
    camera: Camera,
    size_px: tuple[int, int],
    margin_m: float,
    *,
    table_m: float = 0.0,
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]:
    """(roi, suppress): the plate seen by the camera, with the table ``table_m`` around it
    (where a long cable lies beyond the plate's edge), and the fixtures (grown by
    ``margin_m``, with the parallax of their height when K and T_cam_board are known)."""
    w, h = size_px
    roi = np.zeros((h, w), np.uint8)
    lo, hi = plate_rect_m(board)
    lo, hi = lo - table_m, hi + table_m
    inset = 0.003 if table_m <= 0.0 else 0.0
    plate = np.array(
        [
            [lo[0] + inset, lo[1] + inset],
            [hi[0] - inset, lo[1] + inset],
            [hi[0] - inset, hi[1] - inset],
            [lo[0] + inset, hi[1] - inset],
        ]
    )
    cv2.fillPoly(roi, [_poly_px(camera, plate)], (255,), cv2.LINE_8, shift=4)
    roi[:2, :] = 0
    roi[-2:, :] = 0
    roi[:, :2] = 0
    roi[:, -2:] = 0
    suppress = np.zeros((h, w), np.uint8)
    for f in board.fixtures:
        g = board.fixture_geometry[f.type]
        poly = grown_footprint_m(board, f.id, margin_m)
        off = top_offset_m(camera, board.grid.xy_of_hole(f.hole), g.height_m)
        if np.linalg.norm(off) > 0.0:
            poly = cv2.convexHull(np.concatenate([poly, poly + off]).astype(np.float32))[
                :, 0, :
            ].astype(float)
        cv2.fillPoly(suppress, [_poly_px(camera, poly)], (255,), cv2.LINE_8, shift=4)
    return roi, suppress


def holes_mask(board: Board, camera: Camera, size_px: tuple[int, int]) -> npt.NDArray[np.uint8]:
    """The board's holes (with their chamfer) as seen by the camera, 255 inside."""
    w, h = size_px
    out = np.zeros((h, w), np.uint8)
    xy = board.grid.holes_xy()
    ring = circle_m((0.0, 0.0), HOLE_RADIUS_M * 1.3, 12)
    rings = camera.pixel_from_board(xy[:, None, :] + ring[None, :, :])  # (N, 12, 2)
    keep = np.all((rings > -10.0) & (rings < np.array([w + 10.0, h + 10.0])), axis=(1, 2))
    polys = np.round(rings[keep] * 16.0).astype(np.int32)
    cv2.fillPoly(out, list(polys), (255,), cv2.LINE_8, shift=4)
    return out
