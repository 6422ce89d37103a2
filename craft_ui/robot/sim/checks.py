"""Routed checks: is the cable routed through one fixture as the route asks?

Pure functions of the cable polyline (board frame, F0's end first), the fixture, its board
position and geometry, and the wrap sign. They know nothing of the planner or the gripper
path, so they judge the outcome only, and can be tested on hand-made polylines.

- Peg and C-clip (signed): the cable passes the fixture on the signed side, in contact, below
  its top (for a C-clip: around the post, under the ring). The side is the sign of the
  cable's winding about the fixture axis over the stretch of cable near it; '+' (clockwise
  seen from above: the fixture on the traveller's right) is a *negative* CCW winding.
- U-clip and Y-clip: the cable is seated in the slot: a stretch of cable runs through the slot
  end to end (along its axis), within the slot width and below the wall tops. A Y-clip also
  counts when the free end is inserted at least half the slot deep.
- Connector (as the route's last item): the free end is inside the socket, pointing in.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Fixture, FixtureGeometry, FixtureType
from craft_ui.geometry import resample, true_runs, winding_angle
from craft_ui.robot.sim.shapes import c_clip_post_radius, c_clip_ring_underside

Array = npt.NDArray[np.float64]

CONTACT_TOLERANCE_M = 0.01
"""A cable counts as touching a peg or post when its axis is within r + r_cable + this of the
fixture axis (notes/mujoco.md §1.4): the elastic cable relaxes a few millimetres off the peg
once released, and a loop that close tightens on the first pull; a loose loop or a cable that
only passes by is further out."""

WINDOW_M = 0.05
"""The winding is measured over the cable within this distance of the fixture surface."""

MIN_SWEEP_DEG = 90.0
"""The cable must sweep at least this far around the fixture (so an end that only stops next
to a fixture is not a pass)."""

SLOT_TOLERANCE_M = 0.0015
"""Lateral tolerance of a seated cable in a slot (contact penetration)."""

RESAMPLE_M = 0.001


@dataclasses.dataclass(frozen=True)
class RoutedCheck:
    """The outcome of a routed check: the verdict and a one-line reason."""

    routed: bool
    detail: str


def _as_xyz(cable_xyz: npt.ArrayLike) -> Array:
    p = np.asarray(cable_xyz, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or len(p) < 2:
        raise ValueError("cable_xyz must be an (N, 3) polyline with N >= 2")
    if p.shape[1] == 2:
        p = np.concatenate([p, np.zeros((len(p), 1))], axis=1)
    return p


def check_wrap(
    cable_xyz: npt.ArrayLike,
    center_xy_m: npt.ArrayLike,
    radius_m: float,
    top_m: float,
    sign: int,
    cable_radius_m: float,
) -> RoutedCheck:
    """A signed wrap about a vertical axis (peg, or C-clip post).

    Args:
        cable_xyz: cable polyline, board frame.
        center_xy_m: the axis position.
        radius_m: the radius the cable wraps (peg radius, C-clip post radius).
        top_m: the cable must touch below this height (peg top, C-clip ring underside).
        sign: +1 clockwise, -1 counter-clockwise (seen from above).
        cable_radius_m: the cable's radius.
    """
    if sign not in (1, -1):
        raise ValueError("a wrap needs sign +1 or -1")
    p = resample(_as_xyz(cable_xyz), RESAMPLE_M * 2)
    c = np.asarray(center_xy_m, dtype=float)[:2]
    dist = np.linalg.norm(p[:, :2] - c, axis=1)
    touch_r = radius_m + cable_radius_m + CONTACT_TOLERANCE_M
    best: tuple[float, float] | None = None  # (sweep_deg, gap_m) of the best-matching pass
    for a, b in true_runs(dist <= radius_m + WINDOW_M):
        if b - a < 2:
            continue
        seg = p[a:b]
        w_deg = math.degrees(winding_angle(seg, c))
        low = seg[:, 2] <= top_m
        gap = float(np.min(dist[a:b][low])) - radius_m - cable_radius_m if np.any(low) else math.inf
        wanted = -sign * w_deg  # positive when the pass is on the signed side
        if gap <= touch_r - radius_m - cable_radius_m and wanted >= MIN_SWEEP_DEG:
            return RoutedCheck(
                True,
                f"wrapped {'+' if sign > 0 else '-'} with winding {w_deg:+.0f}°, gap {gap * 1000:.1f} mm",
            )
        if best is None or wanted > best[0]:
            best = (wanted, gap)
    if best is None:
        return RoutedCheck(False, "the cable does not come near the fixture")
    wanted, gap = best
    if gap > CONTACT_TOLERANCE_M:
        where = "above the top" if math.isinf(gap) else f"{gap * 1000:.0f} mm away"
        return RoutedCheck(False, f"the cable passes the fixture without touching it ({where})")
    if wanted < 0:
        return RoutedCheck(False, "the cable passes the fixture on the wrong side")
    return RoutedCheck(False, f"the cable sweeps only {wanted:.0f}° around the fixture")


def _local(p: Array, center_xy: Array, yaw_rad: float) -> Array:
    """Points in a fixture's frame: a along the yaw, b across, z unchanged."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    dx = p[:, 0] - center_xy[0]
    dy = p[:, 1] - center_xy[1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, p[:, 2]], axis=1)


def check_slot(
    cable_xyz: npt.ArrayLike,
    center_xy_m: npt.ArrayLike,
    yaw_rad: float,
    geometry: FixtureGeometry,
    cable_radius_m: float,
    *,
    end_may_stop_inside: bool = False,
) -> RoutedCheck:
    """The cable seated in a slot (U-clip, Y-clip) along ``yaw_rad``.

    Args:
        end_may_stop_inside: also accept the free end inserted at least half the slot deep
            (a Y-clip as the route's end).
    """
    p = resample(_as_xyz(cable_xyz), RESAMPLE_M)
    q = _local(p, np.asarray(center_xy_m, dtype=float), yaw_rad)
    hl = geometry.length_m / 2.0
    half_w = geometry.slot_width_m / 2.0
    footprint = (np.abs(q[:, 0]) <= hl) & (np.abs(q[:, 1]) <= geometry.radius_m + cable_radius_m)
    reasons: list[str] = []
    for a, b in true_runs(footprint):
        seg = q[a:b]
        spans = seg[:, 0].min() <= -0.8 * hl and seg[:, 0].max() >= 0.8 * hl
        is_end = b == len(q)
        inserted = end_may_stop_inside and is_end and (seg[:, 0].max() - seg[:, 0].min() >= hl)
        if not (spans or inserted):
            reasons.append("the cable only grazes the clip")
            continue
        off = float(np.max(np.abs(seg[:, 1])))
        top = float(np.max(seg[:, 2]))
        if off > half_w + SLOT_TOLERANCE_M:
            reasons.append(f"the cable lies {(off - half_w) * 1000:.1f} mm outside the slot")
            continue
        if top > geometry.height_m:
            reasons.append("the cable rests on top of the walls, not in the slot")
            continue
        how = "runs through the slot" if spans else "end is inserted in the slot"
        return RoutedCheck(True, f"the cable {how} (offset {off * 1000:.1f} mm)")
    if not reasons:
        return RoutedCheck(False, "the cable does not pass through the clip")
    return RoutedCheck(False, reasons[0])


def check_connector(
    cable_xyz: npt.ArrayLike,
    center_xy_m: npt.ArrayLike,
    yaw_rad: float,
    geometry: FixtureGeometry,
    cable_radius_m: float,
) -> RoutedCheck:
    """The free end inserted into a connector's socket (open along ``yaw_rad``)."""
    p = _as_xyz(cable_xyz)
    q = _local(p, np.asarray(center_xy_m, dtype=float), yaw_rad)
    hl = geometry.length_m / 2.0
    end = q[-1]
    inside = (-0.5 * hl - cable_radius_m <= end[0] <= hl) and abs(
        end[1]
    ) <= geometry.slot_width_m / 2.0 + SLOT_TOLERANCE_M
    if not inside or end[2] > geometry.height_m:
        gap = math.hypot(
            max(end[0] - hl, 0.0, -0.5 * hl - end[0]),
            max(abs(end[1]) - geometry.slot_width_m / 2.0, 0.0),
        )
        return RoutedCheck(False, f"the free end is not in the socket ({gap * 1000:.0f} mm off)")
    tail = resample(q, RESAMPLE_M)
    back = tail[max(len(tail) - 20, 0)]
    direction = end[:2] - back[:2]
    heading = math.degrees(math.atan2(direction[1], direction[0]))
    # Inserted means pointing into the socket, i.e. along -a.
    off_deg = abs(((heading - 180.0) + 180.0) % 360.0 - 180.0)
    if off_deg > 40.0:
        return RoutedCheck(False, f"the free end is in the socket but {off_deg:.0f}° off its axis")
    return RoutedCheck(True, f"the free end is inserted ({end[0] * 1000:+.0f} mm along the socket)")


def check_item(
    cable_xyz: npt.ArrayLike,
    fixture: Fixture,
    center_xy_m: npt.ArrayLike,
    geometry: FixtureGeometry,
    sign: int,
    cable_radius_m: float,
) -> RoutedCheck:
    """The routed check of one route item, by fixture type (see the module docstring)."""
    t = fixture.type
    if t is FixtureType.PEG:
        return check_wrap(
            cable_xyz, center_xy_m, geometry.radius_m, geometry.height_m, sign, cable_radius_m
        )
    if t is FixtureType.C_CLIP:
        return check_wrap(
            cable_xyz,
            center_xy_m,
            c_clip_post_radius(geometry),
            c_clip_ring_underside(geometry),
            sign,
            cable_radius_m,
        )
    if t is FixtureType.U_CLIP:
        return check_slot(cable_xyz, center_xy_m, fixture.yaw_rad, geometry, cable_radius_m)
    if t is FixtureType.Y_CLIP:
        return check_slot(
            cable_xyz,
            center_xy_m,
            fixture.yaw_rad,
            geometry,
            cable_radius_m,
            end_may_stop_inside=True,
        )
    return check_connector(cable_xyz, center_xy_m, fixture.yaw_rad, geometry, cable_radius_m)


def check_fixture(
    board: Board, fixture_id: int, sign: int, cable_xyz: npt.ArrayLike
) -> RoutedCheck:
    """The routed check of the board's fixture ``fixture_id`` (route item sign ``sign``) on
    a cable (board frame): :func:`check_item` at its hole, with its type's geometry and the
    board's cable."""
    f = board.fixtures.by_id(fixture_id)
    return check_item(
        cable_xyz,
        f,
        board.grid.xy_of_hole(f.hole),
        board.fixture_geometry[f.type],
        sign,
        board.cable.radius_m,
    )
