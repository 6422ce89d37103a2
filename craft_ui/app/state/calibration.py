"""The calibration reducer: the overhead photo, the calibrate mode, the reference points
(a clicked pixel paired with a hole), the homography fitted to them, and the one found
without clicks from the photo's hole grid."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from craft_ui.annotate.calibration import fit_homography
from craft_ui.annotate.errors import PerceptionError
from craft_ui.annotate.grid import detect_grid
from craft_ui.board import Camera

from ..errors import CalibrationError
from .derive import after_board_change, camera_for_photo, check_on_grid, mat3, push_undo
from .effects import Effect, Notice, Outcome, Reducer, refuse
from .intents import (
    AddCalibPoint,
    ApplyCalibration,
    Click,
    DetectGrid,
    Intent,
    RemoveCalibPoint,
    SetMode,
    SetPhoto,
)
from .model import AppState, CalibFit, CalibPoint, Services


def mark_pixel(s: AppState, it: Click) -> Outcome:
    """A click while calibrating: remember the raw-photo pixel, to be paired with a hole."""
    cid = it.client_id
    if s.photo is None or it.uv_px is None:
        return refuse(
            s, cid, "Click on the photo", "in calibration mode, click a hole in the photo"
        )
    u, v = it.uv_px
    w, h = s.photo.size_px
    if not (0 <= u < w and 0 <= v < h):
        return refuse(
            s, cid, "Click on the photo", "that click is outside the photo; click a hole in it"
        )
    return Outcome(dataclasses.replace(s, calib_pending_uv=(float(u), float(v))))


def _with_calib_points(s: AppState, pts: tuple[CalibPoint, ...]) -> AppState:
    """The fit on offer after the clicked points changed: from four clicks on, the clicks'
    own; until then a grid fit found earlier stays on offer (a stray click loses nothing)."""
    grid = s.calib_fit if s.calib_fit is not None and s.calib_fit.source == "grid" else None
    fit: CalibFit | None = grid
    problem: str | None = None
    if len(pts) >= 4:
        fit = None
        xy = np.array([s.board.grid.xy_of_hole(p.hole) for p in pts])
        uv = np.array([p.uv_px for p in pts])
        try:
            f = fit_homography(uv_px=uv, xy_board_m=xy)
            fit = CalibFit(
                tuple(tuple(float(v) for v in row) for row in f.H),
                f.rms_px,
                len(pts),
                f.residuals_px,
                f.mirrored,
            )
        except CalibrationError as err:
            problem = str(err)
    return dataclasses.replace(s, calib_points=pts, calib_fit=fit, calib_problem=problem)


def _set_photo(s: AppState, it: SetPhoto, services: Services) -> Outcome:
    cid, p = it.client_id, it.path
    photo = services.load_photo(p)
    cam, note = (
        (None, None) if s.board.camera is None else camera_for_photo(s.board.camera, photo.size_px)
    )
    board = s.board.with_(image=str(p), camera=cam)
    t = push_undo(s)
    t = dataclasses.replace(t, photo=photo, calib_points=(), calib_pending_uv=None, calib_fit=None)
    t = after_board_change(t, board, services)
    effects: tuple[Effect, ...] = (
        () if note is None else (Notice(cid, "Photo size", note, "orange"),)
    )
    if t.needs_calibration:
        t = dataclasses.replace(t, mode="calibrate")
        effects = (
            Notice(
                cid,
                "Calibrate the photo",
                "Click at least 4 holes and enter their (i, j).",
                "yellow",
            ),
        )
    return Outcome(t, effects)


def _set_mode(s: AppState, it: SetMode, _services: Services) -> Outcome:
    if it.mode == "calibrate" and s.photo is None:
        return refuse(
            s, it.client_id, "No photo", "upload an overhead photo first, then calibrate it"
        )
    return Outcome(dataclasses.replace(s, mode=it.mode))


def _add_point(s: AppState, it: AddCalibPoint, _services: Services) -> Outcome:
    hole = it.hole
    if s.calib_pending_uv is None:
        return refuse(
            s,
            it.client_id,
            "Click a hole first",
            "click the hole in the photo, then enter its (i, j)",
        )
    check_on_grid(s.board, hole)
    pts = tuple(p for p in s.calib_points if p.hole != hole)
    pts = (*pts, CalibPoint(hole, s.calib_pending_uv))
    return Outcome(_with_calib_points(dataclasses.replace(s, calib_pending_uv=None), pts))


def _remove_point(s: AppState, _it: RemoveCalibPoint, _services: Services) -> Outcome:
    if s.calib_pending_uv is not None:
        return Outcome(dataclasses.replace(s, calib_pending_uv=None))
    if not s.calib_points and s.calib_fit is not None and s.calib_fit.source == "grid":
        return Outcome(dataclasses.replace(s, calib_fit=None))
    return Outcome(_with_calib_points(s, s.calib_points[:-1]))


def _detect_grid(s: AppState, it: DetectGrid, _services: Services) -> Outcome:
    """The hole grid found in the photo, its fit offered like a clicked one (Apply takes
    it). A failure says why in one line and leaves the clicks and any fit as they were."""
    cid = it.client_id
    if s.photo is None:
        return refuse(s, cid, "No photo", "upload an overhead photo first, then detect its grid")
    try:
        g = detect_grid(s.photo.rgb, s.board)
    except PerceptionError as err:
        return refuse(s, cid, "Grid not found", str(err))
    cal = g.calibration
    fit = CalibFit(
        tuple(tuple(float(v) for v in row) for row in cal.H),
        cal.rms_px,
        len(g.holes),
        cal.residuals_px,
        cal.mirrored,
        source="grid",
    )
    t = dataclasses.replace(
        s, mode="calibrate", calib_fit=fit, calib_problem=None, calib_pending_uv=None
    )
    notice = Notice(
        cid,
        "Grid found",
        f"{len(g.holes)} holes, RMS {cal.rms_px:.2f} px: if the green dots sit on the "
        "photo's holes, press Apply calibration",
        "blue",
    )
    return Outcome(t, (notice,))


def _apply(s: AppState, it: ApplyCalibration, services: Services) -> Outcome:
    if s.calib_fit is not None and s.calib_fit.mirrored:
        raise CalibrationError(
            "calibration: the fit mirrors the board, so some (i, j) have i and j "
            "swapped; check the entries (i is the column, j the row)"
        )
    if s.calib_problem is not None:
        raise CalibrationError(s.calib_problem)
    if s.calib_fit is None or s.photo is None:
        n = len(s.calib_points)
        raise CalibrationError(
            f"calibration: {n} reference point(s); click at least 4 holes, spread over the board"
        )
    cam = Camera(
        H_pixel_from_board=mat3(s.calib_fit.H_pixel_from_board),
        image_size_px=s.photo.size_px,
        reprojection_error_px=s.calib_fit.rms_px,
    )
    t = after_board_change(push_undo(s), s.board.with_(camera=cam), services)
    t = dataclasses.replace(t, mode="annotate")
    notice = Notice(
        it.client_id, "Calibrated", f"RMS reprojection error {s.calib_fit.rms_px:.2f} px", "green"
    )
    return Outcome(t, (notice,))


REDUCERS: Mapping[type[Intent], Reducer] = {
    SetPhoto: _set_photo,
    SetMode: _set_mode,
    AddCalibPoint: _add_point,
    RemoveCalibPoint: _remove_point,
    ApplyCalibration: _apply,
    DetectGrid: _detect_grid,
}
