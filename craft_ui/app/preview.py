"""The pre-run plan preview as an image, drawn with OpenCV (no browser): a top view over
the photo (or the drawn plate) with the fixtures, the desired route, both grippers'
waypoints per arm with their phase labels, and a legend."""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, FixtureType, Route
from craft_ui.planner import Plan, difficulty

from .board_view import (
    T_board_from_texture,
    drawn_plate_texture,
    fixture_footprint_xy,
    plate_extent,
    route_path_xy,
    texture_size_px,
)
from .meshes import FIXTURE_RGB
from .state import CableTrace

ARM_BGR = {"left": (235, 110, 40), "right": (50, 70, 235)}
ROUTE_BGR = (0, 200, 250)
TRACE_BGR = (220, 200, 20)
MIN_SIDE_PX = 1000
"""Small photos are scaled up so labels stay readable."""


def _bgr(rgb: tuple[int, int, int]) -> tuple[int, int, int]:
    return (rgb[2], rgb[1], rgb[0])


def _project(H: npt.NDArray[np.float64], xy: npt.ArrayLike) -> npt.NDArray[np.float64]:
    p = np.asarray(xy, dtype=float).reshape(-1, 2)
    q = np.concatenate([p, np.ones((len(p), 1))], axis=1) @ H.T
    return q[:, :2] / q[:, 2:3]


def canvas_for(
    board: Board, photo_rgb: npt.NDArray[np.uint8] | None
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float64]]:
    """The background (BGR) and the 3×3 map from board (x, y, 1) to its pixels.

    Over a calibrated photo the preview is drawn in the photo's own pixels; without one,
    on the drawn plate seen from above (board +x to the right, +y up)."""
    if photo_rgb is not None and board.camera is not None:
        img = cv2.cvtColor(photo_rgb, cv2.COLOR_RGB2BGR)
        H = board.camera.H
    else:
        ext = plate_extent(board)
        tex = drawn_plate_texture(board, ext)
        size = texture_size_px(ext)
        flip = np.array([[1.0, 0, 0], [0, -1.0, size[1]], [0, 0, 1.0]])
        img = cv2.cvtColor(np.ascontiguousarray(tex[::-1]), cv2.COLOR_RGB2BGR)
        H = flip @ np.linalg.inv(T_board_from_texture(ext, size))
    scale = max(1.0, MIN_SIDE_PX / max(img.shape[:2]))
    if scale > 1.0:
        img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
        H = np.diag([scale, scale, 1.0]) @ H
    return np.ascontiguousarray(img, dtype=np.uint8), np.asarray(H, dtype=np.float64)


def render_preview(
    board: Board,
    route: Route,
    plan: Plan | None,
    *,
    photo_rgb: npt.NDArray[np.uint8] | None = None,
    trace: CableTrace | None = None,
) -> npt.NDArray[np.uint8]:
    """The preview image (BGR, ready for ``cv2.imwrite``)."""
    img, H = canvas_for(board, photo_rgb)
    px_per_m = _local_scale(H, board)
    lw = max(2, round(0.0015 * px_per_m))

    def pts(xy: npt.ArrayLike) -> npt.NDArray[np.int32]:
        return np.round(_project(H, xy)).astype(np.int32)

    for f in board.fixtures:
        poly = pts(fixture_footprint_xy(board, f.id))
        colour = _bgr(FIXTURE_RGB[f.type])
        cv2.fillPoly(img, [poly], colour, cv2.LINE_AA)
        cv2.polylines(img, [poly], True, (20, 20, 20), 1, cv2.LINE_AA)
        if f.type.has_yaw:
            c = board.grid.xy_of_hole(f.hole)
            tip = c + 0.02 * np.array([math.cos(f.yaw_rad), math.sin(f.yaw_rad)])
            a, b = pts([c, tip])
            cv2.arrowedLine(
                img,
                (int(a[0]), int(a[1])),
                (int(b[0]), int(b[1])),
                (255, 255, 255),
                1,
                cv2.LINE_AA,
                tipLength=0.3,
            )
    if trace is not None and len(trace.points_xy_m) >= 2:
        cv2.polylines(img, [pts(trace.points_xy_m)], False, TRACE_BGR, lw, cv2.LINE_AA)
    path = pts(route_path_xy(board, route))
    cv2.polylines(img, [path], False, (0, 0, 0), lw + 3, cv2.LINE_AA)
    cv2.polylines(img, [path], False, ROUTE_BGR, lw + 1, cv2.LINE_AA)
    # A direction arrow in the middle of every straight leg longer than a few holes.
    for a_px, b_px in itertools.pairwise(path):
        seg = (b_px - a_px).astype(float)
        length = float(np.hypot(*seg))
        if length > 40:
            mid = (a_px + b_px) / 2.0
            u = seg / length * (4 * lw + 6)
            p0 = (round(mid[0] - u[0]), round(mid[1] - u[1]))
            p1 = (round(mid[0] + u[0]), round(mid[1] + u[1]))
            cv2.arrowedLine(img, p0, p1, (0, 0, 0), lw + 1, cv2.LINE_AA, tipLength=0.9)
    font = cv2.FONT_HERSHEY_SIMPLEX
    fs = max(0.45, px_per_m / 4000.0)
    if plan is not None:
        for arm in ("left", "right"):
            steps = [s for s in plan.steps if s.arm == arm]
            if not steps:
                continue
            p = pts([(s.pose.x_m, s.pose.y_m) for s in steps])
            cv2.polylines(img, [p], False, ARM_BGR[arm], max(1, lw - 1), cv2.LINE_AA)
            for s, q in zip(steps, p, strict=True):
                filled = -1 if s.action in ("grip", "cage") else 2
                cv2.circle(img, (int(q[0]), int(q[1])), lw + 3, ARM_BGR[arm], filled, cv2.LINE_AA)
                if s.phase.startswith("G"):
                    _text(
                        img, s.phase, (int(q[0]) + 6, int(q[1]) - 6), font, 0.8 * fs, ARM_BGR[arm]
                    )
    for f in board.fixtures:
        c = pts([board.grid.xy_of_hole(f.hole)])[0]
        _text(img, f"F{f.id}", (int(c[0]) + 10, int(c[1]) + 18), font, fs, (255, 255, 255))
    # The legend goes in a bar above the board, so it hides nothing.
    return _legend(img, board, route, plan, font, fs)


def _local_scale(H: npt.NDArray[np.float64], board: Board) -> float:
    c = np.array(board.grid.size_m) / 2.0
    a, b = _project(H, np.stack([c, c + np.array([0.01, 0.0])]))
    return float(np.hypot(*(b - a)) / 0.01)


def _text(
    img: npt.NDArray[np.uint8],
    text: str,
    org: tuple[int, int],
    font: int,
    fs: float,
    bgr: tuple[int, int, int],
) -> None:
    cv2.putText(img, text, org, font, fs, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(img, text, org, font, fs, bgr, 1, cv2.LINE_AA)


def _legend(
    img: npt.NDArray[np.uint8], board: Board, route: Route, plan: Plan | None, font: int, fs: float
) -> npt.NDArray[np.uint8]:
    d = plan.difficulty if plan is not None else difficulty(board, route)
    lines = [
        (f"{board.name}   route {route}", (255, 255, 255)),
        (
            f"S = {d.score:.3f}  tier {d.tier}  (N_u {d.n_unimanual}, N_b {d.n_bimanual}, turning {d.turning_deg:.0f} deg)",
            (255, 255, 255),
        ),
    ]
    if plan is not None:
        for arm in ("left", "right"):
            n = sum(1 for s in plan.steps if s.arm == arm)
            lines.append((f"{arm} arm: {n} waypoints", ARM_BGR[arm]))
    else:
        lines.append(("no plan", (200, 200, 200)))
    types = sorted({f.type for f in board.fixtures}, key=lambda t: list(FixtureType).index(t))
    lines.append(("  ".join(t.label for t in types), (255, 255, 255)))
    h = int(28 * fs / 0.6)
    bar = np.zeros((h * len(lines) + 12, img.shape[1], 3), dtype=np.uint8)
    bar[:] = (30, 30, 30)
    for k, (text, colour) in enumerate(lines):
        cv2.putText(bar, text, (10, h * (k + 1)), font, fs, colour, 1, cv2.LINE_AA)
    return np.concatenate([bar, img], axis=0)


def with_banner(img: npt.NDArray[np.uint8], text: str, *, ok: bool) -> npt.NDArray[np.uint8]:
    """The image with a bar below it holding ``text`` (wrapped to the image's width), green
    for a good outcome and red for a bad one (a rehearsal's prediction)."""
    import textwrap

    font = cv2.FONT_HERSHEY_SIMPLEX
    fs = 0.6
    (w_char, h_line), _ = cv2.getTextSize("M", font, fs, 1)
    width = max(20, (img.shape[1] - 20) // max(1, w_char))
    lines = textwrap.wrap(text, width) or [""]
    step = h_line + 12
    bar = np.zeros((step * len(lines) + 12, img.shape[1], 3), dtype=np.uint8)
    bar[:] = (30, 90, 30) if ok else (30, 30, 150)
    for k, line in enumerate(lines):
        cv2.putText(bar, line, (10, step * (k + 1)), font, fs, (255, 255, 255), 1, cv2.LINE_AA)
    return np.concatenate([img, bar], axis=0)
