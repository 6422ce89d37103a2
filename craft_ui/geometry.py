"""Pure planar geometry shared by the planner, perception and the simulation.

Polylines are (N, 2) arrays in metres (or pixels); angles are radians, counter-clockwise
from +x. Nothing here does I/O.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, FixtureType

Array = npt.NDArray[np.float64]


def wrap_pi(angle_rad: float) -> float:
    """An angle folded into (−π, π]."""
    a = math.fmod(angle_rad + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def rot2(angle_rad: float) -> Array:
    """2×2 counter-clockwise rotation matrix."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


def unit(v: npt.ArrayLike) -> Array:
    """``v`` scaled to length 1 (a zero vector stays zero)."""
    a = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(a))
    return a / n if n > 0.0 else a


def arc_lengths(polyline: npt.ArrayLike) -> Array:
    """Cumulative arc length at each vertex, starting at 0."""
    p = np.asarray(polyline, dtype=float)
    if len(p) == 0:
        return np.zeros(0)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def polyline_length(polyline: npt.ArrayLike) -> float:
    """Total length of a polyline."""
    s = arc_lengths(polyline)
    return float(s[-1]) if len(s) else 0.0


def point_at_arc(polyline: npt.ArrayLike, s: float) -> tuple[Array, Array]:
    """The point at arc length ``s`` (clamped to the polyline) and the unit tangent there."""
    p = np.asarray(polyline, dtype=float)
    if len(p) < 2:
        raise ValueError("a polyline needs at least two points")
    cum = arc_lengths(p)
    s = min(max(s, 0.0), float(cum[-1]))
    k = int(np.searchsorted(cum, s, side="right") - 1)
    k = min(max(k, 0), len(p) - 2)
    seg_len = cum[k + 1] - cum[k]
    t = 0.0 if seg_len == 0.0 else (s - cum[k]) / seg_len
    point = p[k] + t * (p[k + 1] - p[k])
    return point, unit(p[k + 1] - p[k])


def resample(polyline: npt.ArrayLike, spacing: float) -> Array:
    """The polyline resampled at equal arc-length spacing (both ends kept)."""
    p = np.asarray(polyline, dtype=float)
    cum = arc_lengths(p)
    total = float(cum[-1]) if len(cum) else 0.0
    if total == 0.0:
        return p.copy()
    n = max(math.ceil(total / spacing), 1)
    s = np.linspace(0.0, total, n + 1)
    return np.stack([np.interp(s, cum, p[:, d]) for d in range(p.shape[1])], axis=1)


def perpendicular_yaw(tangent: npt.ArrayLike) -> float:
    """Yaw of the direction perpendicular to ``tangent`` (rotated +90°), in (−π, π]."""
    t = np.asarray(tangent, dtype=float)
    return wrap_pi(math.atan2(t[1], t[0]) + math.pi / 2.0)


def true_runs(mask: npt.NDArray[np.bool_]) -> list[tuple[int, int]]:
    """(start, end) index pairs (end exclusive) of the True runs of a mask."""
    out: list[tuple[int, int]] = []
    k = 0
    n = len(mask)
    while k < n:
        if mask[k]:
            j = k
            while j < n and mask[j]:
                j += 1
            out.append((k, j))
            k = j
        else:
            k += 1
    return out


def winding_angle(polyline: npt.ArrayLike, center: npt.ArrayLike) -> float:
    """Signed sweep of a polyline about a point (CCW positive), radians."""
    p = np.asarray(polyline, dtype=float)[:, :2] - np.asarray(center, dtype=float)[:2]
    ang = np.arctan2(p[:, 1], p[:, 0])
    d = np.diff(ang)
    d = (d + np.pi) % (2.0 * np.pi) - np.pi
    return float(np.sum(d))


_MAX_LAY_CURVATURE = 25.0
"""The tightest bend of a random lay, 1/m (a 4 cm radius)."""

_TIGHT_LAY_CURVATURE = 50.0
"""The tightest bend of a lay pushed against something (``tight_bends``), 1/m: a 2 cm
radius, which a 5 mm cable takes lying on a board without kinking."""


def random_cable_lay(
    board: Board,
    seed: int,
    *,
    spacing_m: float = 0.01,
    margin_m: float = 0.06,
    clearance_m: float = 0.012,
    max_tries: int = 200,
    tight_bends: bool = False,
) -> Array:
    """A smooth, untangled random lay of the whole cable from the connector F0.

    The cable leaves F0 along the connector's exit yaw and meanders as a curvature-bounded
    random walk that stays within the board (grown by ``margin_m``), keeps ``clearance_m``
    from every fixture's footprint (F0's housing included, once the cable has left its
    exit) and never comes closer to itself than four cable radii.
    The same (board, seed) always gives the same lay.

    ``tight_bends``: where every random bend of a step runs into something, try a tight
    bend (:data:`_TIGHT_LAY_CURVATURE`) each way too (the way the lay is already turning
    first), as a real cable pushed against a fixture bends round it. The random bend alone turns gradually, so a
    fixture a few holes straight ahead of F0's exit blocked every try. Off by default: with
    it, a lay that fitted without it may come out different.

    Returns:
        (N, 2) board-frame points, ``spacing_m`` apart, F0's exit first; the polyline's
        length is the cable's length.

    Raises:
        ValueError: no such lay was found (the board is too crowded for the cable).
    """
    rng = np.random.default_rng(seed)
    f0 = board.fixtures.by_id(0)
    g0 = board.fixture_geometry[FixtureType.CONNECTOR]
    yaw0 = f0.yaw_rad
    start = board.grid.xy_of_hole(f0.hole) + (g0.length_m / 2.0) * np.array(
        [math.cos(yaw0), math.sin(yaw0)]
    )
    n_steps = round(board.cable.length_m / spacing_m)
    lo = np.array([-margin_m, -margin_m])
    hi = np.array(board.grid.size_m) + margin_m
    centre = (lo + hi) / 2.0
    obstacles = [
        (board.grid.xy_of_hole(f.hole), board.fixture_geometry[f.type].radius_m + clearance_m)
        for f in board.fixtures
        if f.id != 0
    ]
    # F0's own housing is an obstacle too, once the cable has left its exit: a lay that
    # curls back through the connector is not one a real cable can have.
    f0_xy = board.grid.xy_of_hole(f0.hole)
    f0_keepout_m = max(g0.radius_m, g0.length_m / 2.0) + clearance_m
    exit_steps = math.ceil(2.0 * f0_keepout_m / spacing_m)
    self_gap = max(4.0 * board.cable.radius_m, 1.5 * spacing_m)
    for _ in range(max_tries):
        pts = [start]
        heading = yaw0
        curvature = 0.0
        ok = True
        for k in range(n_steps):
            placed = False
            for attempt in range(14 if tight_bends else 12):
                if attempt < 12:
                    # Curvature follows a mean-reverting random walk, so the lay bends smoothly.
                    c = 0.85 * curvature + rng.normal(0.0, 4.0)
                    c = float(np.clip(c, -_MAX_LAY_CURVATURE, _MAX_LAY_CURVATURE))
                else:
                    way = math.copysign(1.0, curvature) * (1.0 if attempt == 12 else -1.0)
                    c = way * _TIGHT_LAY_CURVATURE
                h = heading + c * spacing_m
                p = pts[-1]
                to_centre = centre - p
                near_edge = np.any(p < lo + 0.05) or np.any(p > hi - 0.05)
                if near_edge and k > 3:
                    want = math.atan2(to_centre[1], to_centre[0])
                    h += 0.35 * wrap_pi(want - h)
                q = p + spacing_m * np.array([math.cos(h), math.sin(h)])
                if np.any(q < lo) or np.any(q > hi):
                    continue
                if any(np.linalg.norm(q - c_xy) < r for c_xy, r in obstacles):
                    continue
                if k >= exit_steps and np.linalg.norm(q - f0_xy) < f0_keepout_m:
                    continue
                if len(pts) > 4:
                    older = np.asarray(pts[:-3])
                    if np.min(np.linalg.norm(older - q, axis=1)) < self_gap:
                        continue
                pts.append(q)
                heading, curvature = h, c
                placed = True
                break
            if not placed:
                ok = False
                break
        if ok:
            return np.asarray(pts)
    raise ValueError(
        f"no untangled lay of the {board.cable.length_m:g} m cable fits board '{board.name}'"
    )
