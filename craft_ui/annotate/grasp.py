"""Follower grasp from the image for bimanual insertion (the paper's IV-B.2, step c).

From the predicted point P̃_l on the board: project it into the image, breadth-first search
outward to the nearest cable pixel of the thresholded mask, fit a line to the cable pixels
in a 15×15 window around it with RANSAC, and grasp perpendicular to that line.

Two refinements keep the grasp on the cable's axis and its yaw true. The BFS runs on the
cable mask's cleaned skeleton (spurs pruned), not on the raw mask: the first raw cable
pixel met from outside lies on the cable's edge, or on a hole the cable happens to touch,
and a window centred there holds too little cable for a good line. The RANSAC line is
fitted to the skeleton pixels in the window (mask pixels of a cable only 2–3 window widths
long give yaw errors of 10–30°; its centreline gives a few degrees), and the grasp point
is the BFS pixel projected onto the line.

The paper's window is 15×15 px; a cable seen wider than 3 px gets a window of 5 cable
widths (33 px, 25 mm, for the whole board at 1280×720), so the line spans the same
stretch of cable at any image scale: over a shorter stretch a hole the cable touches
tilts the line by 10–20°. Pass ``window_px`` to fix it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from craft_ui.annotate.calibration import pixel_scale_px_per_m
from craft_ui.annotate.errors import CalibrationError, GraspError
from craft_ui.annotate.segment import Mask, cable_mask, check_image
from craft_ui.annotate.shapes import board_masks, holes_mask
from craft_ui.annotate.skeleton import (
    MERGE_WIDTHS,
    SPUR_WIDTHS,
    build_graph,
    clean_graph,
    graph_pixels,
    thin,
)
from craft_ui.board import Board, Camera
from craft_ui.geometry import Grasp, perpendicular_yaw, wrap_pi

Array = npt.NDArray[np.float64]

DEFAULT_CABLE_RADIUS_M = 0.0025
"""Cable radius assumed when no board is given (the board file's default)."""


class PixelLineFit(NamedTuple):
    """The image side of a follower grasp: the BFS cable pixel, the grasp pixel on the fitted
    line, the line's unit direction in pixels and its RANSAC inlier fraction."""

    found_px: tuple[int, int]
    grasp_px: tuple[float, float]
    direction_px: tuple[float, float]
    inlier_fraction: float


def bfs_nearest(
    mask: Mask, start_px: tuple[int, int], max_radius_px: int
) -> tuple[int, int] | None:
    """The cable pixel nearest ``start_px`` (u, v), searched breadth-first outward in square
    rings (the BFS frontier on the pixel grid), the Euclidean nearest of the first ring that
    has any, checked against the rings that could still hold a closer one. None if there is
    none within ``max_radius_px``."""
    h, w = mask.shape
    u0, v0 = start_px
    first_hit_r: int | None = None
    r = 0
    while r <= max_radius_px:
        lo_u, hi_u = max(0, u0 - r), min(w, u0 + r + 1)
        lo_v, hi_v = max(0, v0 - r), min(h, v0 + r + 1)
        if lo_u < hi_u and lo_v < hi_v and np.any(mask[lo_v:hi_v, lo_u:hi_u]):
            first_hit_r = r
            break
        r += 1 if r < 8 else max(1, r // 8)
    if first_hit_r is None:
        return None
    # A closer pixel in Euclidean terms may sit in rings up to r·√2.
    R = math.ceil(first_hit_r * math.sqrt(2.0)) + 1
    lo_u, hi_u = max(0, u0 - R), min(w, u0 + R + 1)
    lo_v, hi_v = max(0, v0 - R), min(h, v0 + R + 1)
    vv, uu = np.nonzero(mask[lo_v:hi_v, lo_u:hi_u])
    if len(uu) == 0:
        return None
    d2 = (uu + lo_u - u0) ** 2 + (vv + lo_v - v0) ** 2
    k = int(np.argmin(d2))
    if d2[k] > max_radius_px**2:
        return None
    return (int(uu[k] + lo_u), int(vv[k] + lo_v))


def ransac_line(
    pts: Array, inlier_px: float, rng: np.random.Generator, iterations: int = 100
) -> tuple[Array, Array, float]:
    """RANSAC line through (N, 2) points: (point on line, unit direction, inlier fraction).

    The final line is the total-least-squares fit of the best consensus set, re-fitted once
    on the points within ``inlier_px`` of that fit."""
    n = len(pts)
    if n < 2:
        raise GraspError("too few cable pixels to fit a line; move the grasp point onto the cable")
    best_in: npt.NDArray[np.bool_] | None = None
    best_count = -1
    for _ in range(iterations):
        i, j = rng.choice(n, size=2, replace=False)
        d = pts[j] - pts[i]
        norm = float(np.hypot(d[0], d[1]))
        if norm < 1e-9:
            continue
        normal = np.array([-d[1], d[0]]) / norm
        dist = np.abs((pts - pts[i]) @ normal)
        inl = dist <= inlier_px
        c = int(inl.sum())
        if c > best_count:
            best_count, best_in = c, inl
    if best_in is None:
        raise GraspError("cable pixels around the grasp point are degenerate; cannot fit a line")
    inl = best_in
    centre, direction = pts[inl].mean(axis=0), np.array([1.0, 0.0])
    for _ in range(2):
        sel = pts[inl]
        centre = sel.mean(axis=0)
        _, _, vt = np.linalg.svd(sel - centre, full_matrices=False)
        direction = vt[0] / np.linalg.norm(vt[0])
        normal = np.array([-direction[1], direction[0]])
        refit = np.abs((pts - centre) @ normal) <= inlier_px
        if refit.sum() < 2:
            break
        inl = refit
    return centre, direction, float(inl.sum()) / n


def auto_window_px(cable_width_px: float) -> int:
    """The RANSAC window side: the paper's 15 px, or 5 cable widths if larger (odd)."""
    return max(15, round(5.0 * cable_width_px) | 1)


def select_grasp_px(
    mask: Mask,
    start_px: tuple[float, float],
    *,
    centreline: Mask | None = None,
    window_px: int | None = None,
    max_radius_px: int = 80,
    cable_width_px: float = 6.0,
    seed: int = 0,
) -> PixelLineFit:
    """BFS to the nearest cable pixel of ``centreline`` (the cleaned skeleton; ``mask`` if
    None), then a RANSAC line through the same pixels in a ``window_px`` square window
    around it (default :func:`auto_window_px`).

    Raises:
        GraspError: no cable pixel within ``max_radius_px`` of ``start_px``.
    """
    h, w = mask.shape
    u0 = round(min(max(start_px[0], 0.0), w - 1.0))
    v0 = round(min(max(start_px[1], 0.0), h - 1.0))
    found = bfs_nearest(centreline if centreline is not None else mask, (u0, v0), max_radius_px)
    if found is None:
        raise GraspError(
            f"no cable pixel within {max_radius_px} px of pixel ({start_px[0]:.0f}, {start_px[1]:.0f}); "
            f"the cable is not where the plan expects it (re-trace the cable)"
        )
    rng = np.random.default_rng(seed)
    src = centreline if centreline is not None else mask
    half = (window_px if window_px is not None else auto_window_px(cable_width_px)) // 2
    inlier_px = max(1.0, (0.25 if centreline is not None else 0.5) * cable_width_px)
    centre = np.array(found, dtype=float)
    direction = np.array([1.0, 0.0])
    frac = 0.0
    for _ in range(2):
        cu, cv = round(centre[0]), round(centre[1])
        lo_u, lo_v = max(0, cu - half), max(0, cv - half)
        win = src[lo_v : min(h, cv + half + 1), lo_u : min(w, cu + half + 1)]
        vv, uu = np.nonzero(win)
        pts = np.stack([uu + lo_u, vv + lo_v], axis=1).astype(float)
        if len(pts) < 2:
            break
        point, direction, frac = ransac_line(pts, inlier_px, rng)
        # Onto the centreline: the BFS pixel projected on the fitted line.
        centre = point + float(np.dot(np.array(found, float) - point, direction)) * direction
    return PixelLineFit(
        found_px=found,
        grasp_px=(float(centre[0]), float(centre[1])),
        direction_px=(float(direction[0]), float(direction[1])),
        inlier_fraction=float(frac),
    )


def image_grasp_selector(
    image: npt.NDArray[np.uint8],
    camera: Camera,
    *,
    board: Board | None = None,
    window_px: int | None = None,
    max_search_m: float = 0.05,
) -> Callable[[npt.NDArray[np.float64]], Grasp]:
    """A follower-grasp chooser for one overhead image.

    The image is thresholded once; the returned callable takes P̃_l (board xy, shape (2,),
    metres) and returns the :class:`~craft_ui.geometry.Grasp` on the cable nearest to it (its
    jaw yaw folded into (−π/2, π/2], the jaws being symmetric; no ``arc_m``). With a
    ``board``, its fixtures and everything off the plate are masked out first and its cable
    radius is used.

    Raises:
        CalibrationError: the camera's homography is singular.
        ImageError: not an 8-bit image, or a size other than the calibration's.
        GraspError: (from the callable) no cable within ``max_search_m`` of the point.
    """
    check_image(image, camera.image_size_px)
    try:
        np.linalg.inv(camera.H)
    except np.linalg.LinAlgError:
        raise CalibrationError("camera H_pixel_from_board is singular; re-calibrate") from None
    h, w = image.shape[:2]
    radius_m = board.cable.radius_m if board is not None else DEFAULT_CABLE_RADIUS_M
    centre_m = (
        np.array(board.grid.size_m) / 2.0
        if board is not None
        else camera.board_from_pixel([w / 2.0, h / 2.0])
    )
    scale = pixel_scale_px_per_m(camera, centre_m)
    width_px = 2.0 * radius_m * scale
    roi = suppress = holes = None
    if board is not None:
        roi, suppress = board_masks(board, camera, (w, h), 0.0025)
        holes = holes_mask(board, camera, (w, h))
    mask = cable_mask(image, width_px, roi=roi, suppress=suppress, holes=holes)
    graph = clean_graph(
        build_graph(thin(mask)), spur_px=SPUR_WIDTHS * width_px, merge_px=MERGE_WIDTHS * width_px
    )
    centreline = graph_pixels(graph, mask.shape)
    max_px = max(4, round(max_search_m * scale))

    def select(p_l_board_m: npt.NDArray[np.float64]) -> Grasp:
        p = np.asarray(p_l_board_m, dtype=float).reshape(-1)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise GraspError("P̃_l must be a finite board point (x, y) in metres")
        uv = camera.pixel_from_board(p)
        pg = select_grasp_px(
            mask,
            (float(uv[0]), float(uv[1])),
            centreline=centreline,
            window_px=window_px,
            max_radius_px=max_px,
            cable_width_px=width_px,
        )
        g = np.array(pg.grasp_px)
        d = np.array(pg.direction_px)
        a, b = camera.board_from_pixel(np.stack([g - 2.0 * d, g + 2.0 * d]))
        xy = camera.board_from_pixel(g)
        jaw = wrap_pi(perpendicular_yaw(b - a))
        # A parallel gripper is symmetric: fold the jaws' yaw into (−π/2, π/2].
        if jaw > math.pi / 2.0:
            jaw -= math.pi
        elif jaw <= -math.pi / 2.0:
            jaw += math.pi
        return Grasp.across((float(xy[0]), float(xy[1])), float(jaw))

    return select
