"""Pure planar geometry shared by the planner, perception and the simulation, and the
grasp on the cable that they pass each other (:class:`Grasp`, with the initial stage's rule
for where the first two grasps go, :func:`initial_grasp_arcs`).

Polylines are (N, 2) arrays in metres (or pixels); angles are radians, counter-clockwise
from +x. Nothing here does I/O.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from craft_ui.board import Z0_M, Board, FixtureType

Array = npt.NDArray[np.float64]
XY = tuple[float, float]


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


def point_at_arc(
    polyline: npt.ArrayLike, s: float, *, cum_m: Array | None = None
) -> tuple[Array, Array]:
    """The point at arc length ``s`` (clamped to the polyline) and the unit tangent there.

    ``cum_m``: the polyline's :func:`arc_lengths`, where the caller already has them (a
    search along one polyline would otherwise recompute them for every point it tries).
    """
    p = np.asarray(polyline, dtype=float)
    if len(p) < 2:
        raise ValueError("a polyline needs at least two points")
    cum = arc_lengths(p) if cum_m is None else cum_m
    s = min(max(s, 0.0), float(cum[-1]))
    k = int(np.searchsorted(cum, s, side="right") - 1)
    k = min(max(k, 0), len(p) - 2)
    seg_len = cum[k + 1] - cum[k]
    t = 0.0 if seg_len == 0.0 else (s - cum[k]) / seg_len
    point = p[k] + t * (p[k + 1] - p[k])
    return point, unit(p[k + 1] - p[k])


def points_at_arcs(
    polyline: npt.ArrayLike, s: npt.ArrayLike, *, cum_m: Array | None = None
) -> Array:
    """:func:`point_at_arc`'s points for many arc lengths at once, (M, 2), equal to it to
    the last bit (the same arithmetic, element by element); no tangents."""
    p = np.asarray(polyline, dtype=float)
    if len(p) < 2:
        raise ValueError("a polyline needs at least two points")
    cum = arc_lengths(p) if cum_m is None else cum_m
    q = np.clip(np.asarray(s, dtype=float), 0.0, float(cum[-1]))
    k = np.clip(np.searchsorted(cum, q, side="right") - 1, 0, len(p) - 2)
    seg_len = cum[k + 1] - cum[k]
    safe = np.where(seg_len == 0.0, 1.0, seg_len)
    t = np.where(seg_len == 0.0, 0.0, (q - cum[k]) / safe)
    return p[k] + t[:, None] * (p[k + 1] - p[k])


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
    within_m: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
    allowed: Callable[[Array], bool] | None = None,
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

    ``within_m``: a box (lo, hi), board frame, the lay keeps in too (a camera's view): the
    board grown by ``margin_m`` is clipped to it, so a lay that fits inside both comes out
    as without it. ``allowed``: where else the lay may go (a board point's test); a step it
    refuses is drawn again, as one into a fixture is, so a lay that never tried to go
    elsewhere comes out as without it.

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
    if within_m is not None:
        lo = np.maximum(lo, np.asarray(within_m[0], dtype=np.float64))
        hi = np.minimum(hi, np.asarray(within_m[1], dtype=np.float64))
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
                if allowed is not None and not allowed(q):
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


# --------------------------------------------------------------------------------------
# Grasps on the cable


class Grasp(NamedTuple):
    """A gripper's grasp on the cable, in the board frame.

    Yaw convention: ``cable_yaw_rad`` is the direction of the cable at the grasp
    (counter-clockwise from board +x), which is the yaw of the plan's
    :class:`~craft_ui.planner.plan.Pose` there: the gripper cages or grips *across* the
    cable, its jaws closing along :attr:`jaw_yaw_rad` = ``cable_yaw_rad`` + π/2. The jaws are
    symmetric, so ``cable_yaw_rad`` and ``cable_yaw_rad`` + π take the cable alike; a grasp
    on a traced cable points from F0 towards the free end, an image grasp
    (``craft_ui.annotate.image_grasp_selector``) keeps its jaw yaw in (−π/2, π/2].

    Attributes:
        xy_board_m: the grasp point, board frame, metres.
        cable_yaw_rad: the cable's direction there, radians.
        arc_m: how far along the traced cable from F0 (metres), where the grasp was taken
            on a traced cable; None for a grasp found in an image or predicted on a segment.
    """

    xy_board_m: XY
    cable_yaw_rad: float
    arc_m: float | None = None

    @classmethod
    def across(cls, xy_board_m: XY, jaw_yaw_rad: float, arc_m: float | None = None) -> Grasp:
        """The grasp whose jaws close along ``jaw_yaw_rad`` (perpendicular to the cable):
        what a line fitted to the cable gives."""
        return cls(xy_board_m, wrap_pi(jaw_yaw_rad - math.pi / 2.0), arc_m)

    @property
    def jaw_yaw_rad(self) -> float:
        """Direction of the jaws' closing axis, perpendicular to the cable, in (−π, π]."""
        return wrap_pi(self.cable_yaw_rad + math.pi / 2.0)

    def to_json(self) -> dict[str, object]:
        """``xy_m``, ``yaw_deg`` (the jaws' closing axis, as ``craft-ui trace`` reports it) and
        ``arc_m``."""
        return {
            "xy_m": [round(self.xy_board_m[0], 6), round(self.xy_board_m[1], 6)],
            "yaw_deg": round(math.degrees(self.jaw_yaw_rad), 3),
            "arc_m": None if self.arc_m is None else round(self.arc_m, 6),
        }


def grasp_on_polyline(polyline: npt.ArrayLike, arc_m: float) -> Grasp:
    """The grasp ``arc_m`` along a polyline (clamped to it), across the segment it lies on."""
    p, t = point_at_arc(polyline, arc_m)
    return Grasp((float(p[0]), float(p[1])), math.atan2(float(t[1]), float(t[0])), arc_m)


INITIAL_SLACK_M = 0.005
"""Cable G_F keeps in hand beyond what the straight way from F0's exit to M takes."""

CONNECTOR_LEAD_M = 0.02
"""How far a connector holds the cable straight along its exit (the plug's body and strain
relief); the simulated cable is clamped along the exit over its first element, as long."""

MIN_FREE_BEND_M = 0.025
"""The least cable G_F leaves free between the connector's lead and its grasp point: half
its jaws' 2 cm length, which hold the cable straight too, and 1.5 cm to bend in. Closer, one
stiff stretch runs from the connector into the jaws; the carry to M lifts and turns the
jaws, their mouth bears on that stretch, which cannot bend, and levers it out of the grip."""

MIN_GRASP_GAP_M = 0.05
"""G_L never takes the cable closer than this past G_F."""


def initial_midpoint(f0_xy: XY, f1_xy: XY, f0_height_m: float) -> tuple[XY, float]:
    """M, where G_F holds the cable while F1 is routed (IV-B.1): the midpoint of F0 and F1,
    at the height of F0 (where the connector lifts the cable off the board)."""
    return ((f0_xy[0] + f1_xy[0]) / 2.0, (f0_xy[1] + f1_xy[1]) / 2.0), Z0_M + f0_height_m


def initial_grasp_arcs(
    f0_xy: XY,
    f1_xy: XY,
    f2_xy: XY | None,
    f0_height_m: float,
    cable: Array,
    reachable: Callable[[XY], bool] = lambda xy: True,
) -> tuple[float, float]:
    """Arc lengths along the traced ``cable`` (from F0's exit, board frame) of the initial
    grasps, G_F's and G_L's (IV-B.1): G_F at d(F0,F1)/2 and G_L at d(F0,F1) + d(F1,F2)/2.
    The planner grasps there and the perception layer reports (and the GUI draws) the same.

    With F1 the last item there is no F2 (``f2_xy`` None); d(F1,F2) is then taken as
    d(F0,F1) (the cable continuing straight past F1, as for the last item's virtual P_{i+2}).

    DEVIATION: the cable starts at F0's exit, not its centre, and M is lifted to F0's
    height, so where F1 lies beside or behind the connector the paper's d(F0,F1)/2 is less
    than the straight way from the exit to M: G_F would pull the cable taut against the
    connector (in simulation it tore the pinch). G_F then grasps that way plus
    :data:`INITIAL_SLACK_M` along, and G_L as far beyond G_F as the paper puts it.

    DEVIATION: G_F never grasps closer to the exit than the connector's straight lead plus
    a free bend (:data:`CONNECTOR_LEAD_M` + :data:`MIN_FREE_BEND_M`): with F1 a few
    centimetres from F0 its jaws would close on the stretch the connector holds straight,
    and the carry to M levers it out of them (in simulation the pinch took the first free
    vertex past the clamp and lost it, whatever the exit's direction).

    DEVIATION: where the traced cable lies out of reach at G_L's arc length (a lay that runs
    off the board), G_L takes the nearest arc length (in 1 cm steps) at which ``reachable``
    holds, at least :data:`MIN_GRASP_GAP_M` past G_F; the leader's first slide (G1) takes
    the cable from there as from anywhere. Where none is, or the cable is shorter than
    G_L's nominal arc, the nominal arcs are returned (the caller names the problem).
    """
    d01 = math.hypot(f1_xy[0] - f0_xy[0], f1_xy[1] - f0_xy[1])
    d12 = math.hypot(f2_xy[0] - f1_xy[0], f2_xy[1] - f1_xy[1]) if f2_xy is not None else d01
    m_xy, m_z = initial_midpoint(f0_xy, f1_xy, f0_height_m)
    start = np.asarray(cable[0], dtype=np.float64)
    to_m = math.hypot(m_xy[0] - float(start[0]), m_xy[1] - float(start[1]), m_z)
    arc_f = max(d01 / 2.0, to_m + INITIAL_SLACK_M, CONNECTOR_LEAD_M + MIN_FREE_BEND_M)
    arc_l = arc_f + d01 / 2.0 + d12 / 2.0
    length = polyline_length(cable)
    if arc_l > length + 1e-9 or reachable(grasp_on_polyline(cable, arc_l).xy_board_m):
        return arc_f, arc_l
    for k in range(1, math.ceil(length / 0.01) + 1):
        for arc in (arc_l - 0.01 * k, arc_l + 0.01 * k):
            if arc_f + MIN_GRASP_GAP_M <= arc <= length:
                if reachable(grasp_on_polyline(cable, arc).xy_board_m):
                    return arc_f, arc
    return arc_f, arc_l
