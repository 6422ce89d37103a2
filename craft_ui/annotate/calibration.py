"""Camera calibration of the planar board: ``H_pixel_from_board`` from clicked holes, or
from intrinsics K and the board pose T_cam_board.

The board is a plane (z = 0 in the board frame), so one 3×3 homography maps board-frame
metres (x, y, 1) to pixels (u, v, 1). It is fitted by the normalised DLT (Hartley) and then
refined by minimising the reprojection error in pixels, which is what a clicked point's
error is measured in.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from craft_ui.annotate.errors import CalibrationError, ClickError
from craft_ui.board import Board, Camera, Matrix3

Array = npt.NDArray[np.float64]

MIN_POINTS = 4
"""A homography has 8 degrees of freedom: four point pairs are the minimum."""

_COLLINEAR_TOL = 1e-3
"""Relative spread across the best-fit line below which points count as collinear."""


@dataclasses.dataclass(frozen=True)
class Calibration:
    """A fitted board-to-image homography and how well it fits its reference points.

    Attributes:
        H_pixel_from_board: 3×3 homography, normalised so that H[2, 2] = 1.
        n_points: number of reference pairs used.
        rms_px: RMS reprojection error (board point → pixel vs the click), pixels.
        max_px: worst reprojection error, pixels.
        residuals_px: the reprojection error of each point, pixels, in the order given (a
            typo in one hole's (i, j) shows as one large residual).
        backprojection_rms_mm: RMS error of clicks mapped back onto the board, millimetres.
        backprojection_max_mm: worst back-projection error, millimetres.
        mirrored: True if the fit maps the board with a reflection. A camera above the
            board never does; it usually means the hole columns and rows were swapped.
    """

    H_pixel_from_board: Matrix3
    n_points: int
    rms_px: float
    max_px: float
    residuals_px: tuple[float, ...]
    backprojection_rms_mm: float
    backprojection_max_mm: float
    mirrored: bool

    @property
    def H(self) -> Array:
        """The homography as a NumPy array."""
        return np.asarray(self.H_pixel_from_board, dtype=float)

    def camera(
        self, image_size_px: tuple[int, int] | None = None, *, base: Camera | None = None
    ) -> Camera:
        """A :class:`~craft_ui.board.Camera` holding this fit (store it with
        ``board.with_(camera=...)``). K and T_cam_board of ``base`` are dropped: a fitted H
        supersedes them."""
        size = (
            image_size_px if image_size_px is not None else (base.image_size_px if base else None)
        )
        return Camera(
            H_pixel_from_board=self.H_pixel_from_board,
            image_size_px=size,
            reprojection_error_px=round(self.rms_px, 4),
        )


def _as_matrix3(H: Array) -> Matrix3:
    r = [tuple(float(v) for v in row) for row in H]
    return ((r[0][0], r[0][1], r[0][2]), (r[1][0], r[1][1], r[1][2]), (r[2][0], r[2][1], r[2][2]))


def _project(H: Array, pts: Array) -> Array:
    hom = np.concatenate([pts, np.ones((len(pts), 1))], axis=1) @ H.T
    return hom[:, :2] / hom[:, 2:3]


def _normaliser(pts: Array) -> Array:
    """Similarity taking points to zero mean and mean distance √2 (Hartley)."""
    c = pts.mean(axis=0)
    d = float(np.mean(np.linalg.norm(pts - c, axis=1)))
    s = math.sqrt(2.0) / d if d > 0.0 else 1.0
    return np.array([[s, 0.0, -s * c[0]], [0.0, s, -s * c[1]], [0.0, 0.0, 1.0]])


def _check_spread(pts: Array, what: str) -> None:
    centred = pts - pts.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv[0] == 0.0 or sv[1] / sv[0] < _COLLINEAR_TOL:
        raise CalibrationError(
            f"the {what} are collinear (on one line); click at least 4 holes that span the "
            f"board, not all in one row, column or line"
        )
    if len(pts) == MIN_POINTS:
        for k in range(4):
            tri = np.delete(pts, k, axis=0)
            e1, e2 = tri[1] - tri[0], tri[2] - tri[0]
            area = abs(float(e1[0] * e2[1] - e1[1] * e2[0])) / 2.0
            if area < _COLLINEAR_TOL * sv[0] ** 2:
                raise CalibrationError(
                    f"three of the four {what} are collinear; with only 4 points no three may "
                    f"lie on a line (pick holes near the board's corners)"
                )


def fit_homography(uv_px: npt.ArrayLike, xy_board_m: npt.ArrayLike) -> Calibration:
    """Fit ``H_pixel_from_board`` to ≥ 4 pixel ↔ board-point pairs.

    Args:
        uv_px: (N, 2) clicked pixels (u to the right, v down).
        xy_board_m: (N, 2) the same points in the board frame, metres.

    Returns:
        The fit and its reprojection (px) and back-projection (mm) errors.

    Raises:
        CalibrationError: fewer than 4 pairs, shapes that differ, non-finite values, a point
            used twice, or collinear / degenerate points.
    """
    uv = np.asarray(uv_px, dtype=float)
    xy = np.asarray(xy_board_m, dtype=float)
    if uv.ndim != 2 or uv.shape[1:] != (2,) or xy.ndim != 2 or xy.shape[1:] != (2,):
        raise CalibrationError(
            "give the reference points as N (u, v) pixels and N (x, y) board points"
        )
    if len(uv) != len(xy):
        raise CalibrationError(
            f"{len(uv)} pixels but {len(xy)} board points; give one pixel per reference hole"
        )
    if len(uv) < MIN_POINTS:
        raise CalibrationError(
            f"{len(uv)} reference point(s) given; click at least {MIN_POINTS} holes to calibrate"
        )
    if not (np.all(np.isfinite(uv)) and np.all(np.isfinite(xy))):
        raise CalibrationError("a reference point is not a finite number; re-click it")
    for pts, what in ((xy, "board points"), (uv, "clicked pixels")):
        d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
        d[np.diag_indices(len(pts))] = np.inf
        if np.min(d) <= 1e-9 * max(1.0, float(np.max(np.abs(pts)))):
            i, j = np.unravel_index(int(np.argmin(d)), d.shape)
            raise CalibrationError(
                f"reference points {min(i, j) + 1} and {max(i, j) + 1} are the same {what[:-1]}; "
                f"use each hole once"
            )
        _check_spread(pts, what)

    # Normalised DLT: two rows per correspondence, null vector by SVD.
    Tb, Tp = _normaliser(xy), _normaliser(uv)
    xb = _project(Tb, xy)
    xp = _project(Tp, uv)
    rows = []
    for (x, y), (u, v) in zip(xb, xp, strict=True):
        rows.append([-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u])
        rows.append([0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v])
    A = np.asarray(rows)
    _, sv, vt = np.linalg.svd(A)
    if len(sv) >= 9 and sv[-2] < 1e-9 * sv[0]:
        raise CalibrationError(
            "the reference points do not determine a unique homography; spread them out"
        )
    Hn = vt[-1].reshape(3, 3)
    H = np.linalg.inv(Tp) @ Hn @ Tb
    if abs(H[2, 2]) < 1e-12:
        raise CalibrationError("degenerate reference points (the fit puts the board at infinity)")
    H = H / H[2, 2]

    if len(uv) > MIN_POINTS:
        # Refine the algebraic fit on the geometric (pixel) error.
        def residual(h: Array) -> Array:
            Hh = np.append(h, 1.0).reshape(3, 3)
            return (_project(Hh, xy) - uv).ravel()

        sol = least_squares(residual, H.ravel()[:8], method="lm")
        if sol.success and np.all(np.isfinite(sol.x)):
            H = np.append(sol.x, 1.0).reshape(3, 3)

    uv_fit = _project(H, xy)
    err_px = np.linalg.norm(uv_fit - uv, axis=1)
    try:
        xy_back = _project(np.linalg.inv(H), uv)
    except np.linalg.LinAlgError:
        raise CalibrationError("degenerate reference points (singular homography)") from None
    err_mm = 1000.0 * np.linalg.norm(xy_back - xy, axis=1)
    # Orientation of the map near the points' centre; a view from above has det < 0 in
    # (u right, v down) pixels because the board's y axis points "up".
    c = xy.mean(axis=0)
    eps = 1e-3
    J = np.stack(
        [
            (_project(H, (c + np.array([eps, 0.0]))[None])[0] - _project(H, c[None])[0]) / eps,
            (_project(H, (c + np.array([0.0, eps]))[None])[0] - _project(H, c[None])[0]) / eps,
        ],
        axis=1,
    )
    return Calibration(
        H_pixel_from_board=_as_matrix3(H),
        n_points=len(uv),
        rms_px=float(np.sqrt(np.mean(err_px**2))),
        max_px=float(np.max(err_px)),
        residuals_px=tuple(float(e) for e in err_px),
        backprojection_rms_mm=float(np.sqrt(np.mean(err_mm**2))),
        backprojection_max_mm=float(np.max(err_mm)),
        mirrored=bool(np.linalg.det(J) > 0.0),
    )


def calibrate_from_holes(
    board: Board, clicks: Sequence[tuple[tuple[float, float], tuple[int, int]]]
) -> Calibration:
    """Fit the homography from clicked reference holes: ``[((u, v), (i, j)), …]``.

    Raises:
        CalibrationError: a hole that is not on the board's grid, or bad points
            (see :func:`fit_homography`).
    """
    uv = []
    xy = []
    for k, (pixel, hole) in enumerate(clicks):
        hole_t = (int(hole[0]), int(hole[1]))
        if not board.grid.contains(hole_t):
            raise CalibrationError(
                f"reference {k + 1}: hole {list(hole_t)} is off the {board.grid.nx}×{board.grid.ny} "
                f"grid; holes run from [1, 1] to [{board.grid.nx}, {board.grid.ny}]"
            )
        uv.append((float(pixel[0]), float(pixel[1])))
        xy.append(board.grid.xy_of_hole(hole_t))
    return fit_homography(np.asarray(uv, dtype=float).reshape(-1, 2), np.asarray(xy).reshape(-1, 2))


def homography_from_pose(K: npt.ArrayLike, T_cam_board: npt.ArrayLike) -> Array:
    """``H_pixel_from_board`` of a pinhole camera with intrinsics K looking at the plane
    z = 0 of the board frame: H = K · [r1 r2 t] (normalised to H[2, 2] = 1).

    Raises:
        CalibrationError: K or T_cam_board malformed, or the board plane seen edge-on /
            behind the camera.
    """
    Km = np.asarray(K, dtype=float)
    T = np.asarray(T_cam_board, dtype=float)
    if Km.shape != (3, 3) or T.shape != (4, 4):
        raise CalibrationError("K must be 3×3 and T_cam_board 4×4")
    if not (np.all(np.isfinite(Km)) and np.all(np.isfinite(T))):
        raise CalibrationError("K and T_cam_board must hold finite numbers")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0.0:
        raise CalibrationError("T_cam_board's rotation part is not a rotation matrix")
    if T[2, 3] <= 0.0:
        raise CalibrationError("T_cam_board puts the board origin behind the camera (t_z ≤ 0)")
    H = Km @ np.column_stack([R[:, 0], R[:, 1], T[:3, 3]])
    if abs(np.linalg.det(H)) < 1e-12 or abs(H[2, 2]) < 1e-12:
        raise CalibrationError("the camera sees the board plane edge-on; no homography exists")
    return H / H[2, 2]


def camera_from_pose(
    K: npt.ArrayLike, T_cam_board: npt.ArrayLike, image_size_px: tuple[int, int] | None = None
) -> Camera:
    """A :class:`~craft_ui.board.Camera` with K, T_cam_board and the homography they imply."""
    H = homography_from_pose(K, T_cam_board)
    Km = np.asarray(K, dtype=float)
    T = np.asarray(T_cam_board, dtype=float)
    return Camera(
        H_pixel_from_board=_as_matrix3(H),
        image_size_px=image_size_px,
        K=_as_matrix3(Km),
        T_cam_board=tuple(tuple(float(v) for v in row) for row in T),
    )


def pixel_scale_px_per_m(camera: Camera, xy_board_m: npt.ArrayLike) -> float:
    """Local image scale at a board point: pixels per metre (geometric mean over x and y)."""
    c = np.asarray(xy_board_m, dtype=float)[:2]
    eps = 1e-3
    p = camera.pixel_from_board(np.stack([c, c + np.array([eps, 0.0]), c + np.array([0.0, eps])]))
    J = np.stack([(p[1] - p[0]) / eps, (p[2] - p[0]) / eps], axis=1)
    return math.sqrt(abs(float(np.linalg.det(J))))


def check_camera_sees_board(board: Board, camera: Camera, image_size_px: tuple[int, int]) -> None:
    """Raise :class:`CalibrationError` unless the camera maps the hole pattern into the image
    at a usable scale (a placeholder identity H maps the whole board onto one pixel)."""
    try:
        np.linalg.inv(camera.H)
    except np.linalg.LinAlgError:
        raise CalibrationError(
            "board camera H_pixel_from_board is singular; re-calibrate (click ≥ 4 holes)"
        ) from None
    sx, sy = board.grid.size_m
    corners = np.array([[0.0, 0.0], [sx, 0.0], [sx, sy], [0.0, sy]])
    hom = np.concatenate([corners, np.ones((4, 1))], axis=1) @ camera.H.T
    if np.any(hom[:, 2] <= 0.0) and not np.all(hom[:, 2] < 0.0):
        raise CalibrationError(
            "board camera H_pixel_from_board puts part of the board behind the camera; re-calibrate"
        )
    uv = hom[:, :2] / hom[:, 2:3]
    w, h = image_size_px
    span = float(np.max(np.linalg.norm(uv - uv.mean(axis=0), axis=1)))
    # A zoomed camera may see only part of the board, but some of it must be in view.
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    overlaps = bool(hi[0] > 0 and hi[1] > 0 and lo[0] < w and lo[1] < h)
    if span < 0.1 * min(w, h) or not overlaps:
        raise CalibrationError(
            f"board camera H_pixel_from_board does not frame the board in a {w}×{h} image "
            f"(placeholder or stale calibration?); re-calibrate by clicking ≥ 4 holes"
        )


def hole_at_pixel(board: Board, camera: Camera, uv_px: npt.ArrayLike) -> tuple[int, int]:
    """The hole (i, j) under a click, snapped to the nearest hole.

    Raises:
        ClickError: the click is more than half a pitch outside the hole pattern.
    """
    uv = np.asarray(uv_px, dtype=float)[:2]
    xy = camera.board_from_pixel(uv)
    hole = board.grid.nearest_hole(xy)
    if hole is None:
        raise ClickError(
            f"click at pixel ({uv[0]:.0f}, {uv[1]:.0f}) is off the board "
            f"(board point x={xy[0]:+.3f} m, y={xy[1]:+.3f} m); click on the hole pattern"
        )
    return hole
