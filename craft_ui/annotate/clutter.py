"""Clutter for the synthetic renderer: loose pieces of cable and other objects lying on the
board, clear of the cable and the fixtures (what a real bench has on it)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from craft_ui.annotate.shapes import box_m, footprint_m, plate_rect_m
from craft_ui.board import Board
from craft_ui.geometry import resample

if TYPE_CHECKING:
    from craft_ui.annotate.render import RenderOptions, _Texture

Array = npt.NDArray[np.float64]

LOOSE_CLEARANCE_M = 0.006
"""Closest a loose piece of cable comes to the cable (edge to edge)."""

OBJECT_CLEARANCE_M = 0.01
"""Closest an object comes to the cable or a fixture."""


def min_distance_m(a: Array, b: Array) -> float:
    """The least distance between two point sets ((N, 2) and (M, 2)); inf where one is
    empty."""
    if len(a) == 0 or len(b) == 0:
        return math.inf
    return float(np.min(np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)))


def clearance_m(poly: Array, pts: Array) -> float:
    """How far the points lie from the filled polygon ``poly`` (0 where one is inside it).
    Its corners alone do not tell: a 4 × 3 cm box lies across a cable with every corner
    more than a centimetre from it."""
    if len(poly) == 0 or len(pts) == 0:
        return math.inf
    outline = resample(np.vstack([poly, poly[:1]]), 0.001)
    x, y = pts[:, 0:1], pts[:, 1:2]
    (x0, y0), (x1, y1) = poly.T[:, None, :], np.roll(poly, -1, axis=0).T[:, None, :]
    # Even-odd rule: a point is inside where a ray to +x crosses the outline an odd number
    # of times.
    crosses = ((y0 > y) != (y1 > y)) & (x < x0 + (y - y0) * (x1 - x0) / (y1 - y0 + 1e-300))
    if np.any(np.count_nonzero(crosses, axis=1) % 2 == 1):
        return 0.0
    return min_distance_m(outline, pts)


def _obstacles(board: Board) -> Array:
    return (
        np.concatenate([footprint_m(board, f) for f in board.fixtures])
        if len(board.fixtures)
        else np.zeros((0, 2))
    )


def loose_cable_m(
    board: Board, rng: np.random.Generator, avoid_m: Array, clearance_m: float
) -> Array | None:
    """A loose piece of cable: a smooth random curve 8–40 cm long on the plate, at least
    ``clearance_m`` from every point of ``avoid_m`` and from the fixtures (None if no such
    curve was found)."""
    lo, hi = plate_rect_m(board)
    fixtures = _obstacles(board)
    for _ in range(60):
        length = float(rng.uniform(0.08, 0.4))
        n = max(4, int(length / 0.004))
        heading = float(rng.uniform(-math.pi, math.pi))
        curvature = np.cumsum(rng.normal(0.0, 6.0, n)) * 0.004
        curvature = np.clip(curvature, -40.0, 40.0)
        ang = heading + np.cumsum(curvature * 0.004)
        steps = 0.004 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        start = rng.uniform(lo + 0.02, hi - 0.02)
        line = start + np.concatenate([[np.zeros(2)], np.cumsum(steps, axis=0)])
        if np.any(line < lo + 0.01) or np.any(line > hi - 0.01):
            continue
        if min_distance_m(line, avoid_m) < clearance_m:
            continue
        if min_distance_m(line, fixtures) < 0.008:
            continue
        return line
    return None


def _object_outline(rng: np.random.Generator, centre: Array) -> Array:
    yaw = float(rng.uniform(-math.pi, math.pi))
    if rng.random() < 0.5:
        return box_m(centre, yaw, float(rng.uniform(0.01, 0.04)), float(rng.uniform(0.008, 0.03)))
    a, b = float(rng.uniform(0.01, 0.035)), float(rng.uniform(0.01, 0.035))
    t = np.linspace(0.0, 2.0 * math.pi, 40, endpoint=False)
    c, s = math.cos(yaw), math.sin(yaw)
    pts = np.stack([a * np.cos(t), b * np.sin(t)], axis=1) @ np.array([[c, s], [-s, c]])
    return centre + pts


def draw_clutter(
    tex: _Texture, board: Board, cable_m: Array, opt: RenderOptions, rng: np.random.Generator
) -> None:
    """Draw ``opt.objects`` objects and ``opt.loose_cables`` loose cables into the texture
    (before the cable, which lies clear of them)."""
    from craft_ui.annotate.render import draw_cable_tube, smooth_lay

    lo, hi = plate_rect_m(board)
    r = board.cable.radius_m
    placed: list[Array] = [cable_m]
    fixtures = _obstacles(board)
    for _ in range(opt.objects):
        for _ in range(60):
            centre = rng.uniform(lo + 0.04, hi - 0.04)
            poly = _object_outline(rng, centre)
            if np.any(poly < lo + 0.005) or np.any(poly > hi - 0.005):
                continue
            if clearance_m(poly, np.concatenate(placed)) < OBJECT_CLEARANCE_M + r:
                continue
            if clearance_m(poly, fixtures) < OBJECT_CLEARANCE_M:
                continue
            tex.flat_shadow(poly)
            tex.fill(poly, rng.uniform(0.05, 0.95, 3))
            placed.append(poly)
            break
    for _ in range(opt.loose_cables):
        line = loose_cable_m(board, rng, np.concatenate(placed), 2.0 * r + LOOSE_CLEARANCE_M)
        if line is None:
            continue
        line = smooth_lay(line, 0.002)
        rr = r * float(rng.uniform(0.8, 1.2))
        tex.cable_shadow(line, rr)
        rgb = opt.loose_cable_rgb if opt.loose_cable_rgb is not None else opt.cable_rgb
        draw_cable_tube(tex, line, rr, rgb)
        placed.append(line)
