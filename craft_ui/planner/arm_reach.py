"""Whether one YuMi arm reaches a tool-down pose: the table of
:mod:`craft_ui.planner.arm_reach_data`, which the simulator's IK of the one YuMi model made.

The workspace box (``Board.workspace``) holds the points at least one arm reaches at every
yaw; an arm sent across into the other's half reaches some yaws there and not others (the
left arm at robot (0.25, −0.25) m on the board: yaws 45°–150°, not 165°–30°), so a
waypoint is checked against the arm that takes it at its yaw.

The table holds, for each x of its grid, height and yaw, the stretches of y the arm
reaches, their edges found to a millimetre. A pose's depth is its signed distance in y to
the nearest edge (positive inside), interpolated linearly across x and height, where the
edges move smoothly. Across yaw an edge jumps (a joint at its limit takes a band of yaws
at once), so a pose near a table yaw (within :data:`YAW_NEAR_STEPS` of a step) is read at
that yaw, and one further from both the shallower of the two counts: it may lie on either
side of a jump. Taking the shallower at every yaw between table yaws refused poses the arm
takes next to a table yaw it reaches (tier4_long's free end, taken at 88° beside 90°),
where the other yaw's stretch was short only for the branch the IK takes from the ready
pose (from 90°'s solution it reaches on to 75°). A pose is reached where its depth is at least
:data:`MARGIN_M`. Reading the grid leniently instead (reached where any grid point
around the pose was) accepted poses up to a grid step past the edge, which the arm then
failed in simulation. The right arm is the left mirrored in the robot's x–z plane (y and
yaw change sign).
"""

from __future__ import annotations

import math

from craft_ui.planner import arm_reach_data as data
from craft_ui.planner.plan import Arm

MARGIN_M = 0.002
"""How deep inside the interpolated edge a pose must lie: what interpolating across x and
height between edges that bend may miss (``python -m craft_ui.robot.yumi.reach_table
--check`` measures it)."""

YAW_NEAR_STEPS = 0.25
"""A pose within this many yaw steps of a table yaw is read at that yaw alone; further from
both, the shallower of the two counts."""

_FAR_M = 1.0
"""The depth of a row where the arm reaches no y at all."""


def _axis(lo: float, hi: float, step: float) -> tuple[float, int]:
    return lo, round((hi - lo) / step) + 1


_X0, _NX = _axis(*data.X_M)
_Y0, _NY = _axis(*data.Y_M)
_DX = data.X_M[2]
_Y_LAST = _Y0 + (_NY - 1) * data.Y_M[2]
_NYAW = 180 // data.YAW_STEP_DEG
_Z = data.Z_M


def _open(v: float) -> float:
    """A stretch's end, unbounded where it lies on the grid's edge (the arm may reach on)."""
    if abs(v - _Y0) < 1e-6:
        return -math.inf
    if abs(v - _Y_LAST) < 1e-6:
        return math.inf
    return v


_SPANS: tuple[tuple[tuple[float, float], ...], ...] = tuple(
    tuple((_open(r[k]), _open(r[k + 1])) for k in range(0, len(r), 2)) for r in data.SPANS
)


def _depth(spans: tuple[tuple[float, float], ...], y: float) -> float:
    """Signed distance from ``y`` to the edge of a row's reached stretches (+ inside)."""
    best = -_FAR_M
    for a, b in spans:
        d = y - a if y - a < b - y else b - y
        if d > best:
            best = d
    return best


def _weights(f: float, n: int) -> tuple[tuple[int, float], ...]:
    """Linear-interpolation weights of grid index ``f`` (clamped into 0 … n − 1)."""
    f = min(max(f, 0.0), n - 1.0)
    lo = min(math.floor(f), n - 1)
    t = f - lo
    return ((lo, 1.0),) if t < 1e-9 else ((lo, 1.0 - t), (lo + 1, t))


def _z_weights(z: float) -> tuple[tuple[int, float], ...]:
    if z <= _Z[0]:
        return ((0, 1.0),)
    for k in range(1, len(_Z)):
        if z <= _Z[k]:
            t = (z - _Z[k - 1]) / (_Z[k] - _Z[k - 1])
            return ((k - 1, 1.0 - t), (k, t))
    return ((len(_Z) - 1, 1.0),)


def reach_depth_m(
    x_robot_m: float, y_robot_m: float, z_robot_m: float, yaw_robot_rad: float
) -> float:
    """How far inside the left arm's reach the tool-down pose lies in y, metres (negative:
    outside; robot frame, the yaw modulo π). ``math.inf`` outside the table's x range."""
    f = (x_robot_m - _X0) / _DX
    if f < -1e-9 or f > _NX - 1 + 1e-9:
        return math.inf
    xs = _weights(f, _NX)
    zs = _z_weights(z_robot_m)
    g = (math.degrees(yaw_robot_rad) % 180.0) / data.YAW_STEP_DEG
    if abs(g - round(g)) <= YAW_NEAR_STEPS:
        yaws: tuple[int, ...] = (round(g) % _NYAW,)
    else:
        lo = math.floor(g) % _NYAW
        yaws = (lo, (lo + 1) % _NYAW)
    depth = math.inf
    for iw in yaws:
        d = 0.0
        for iz, wz in zs:
            base = (iz * _NYAW + iw) * _NX
            for ix, wx in xs:
                d += wz * wx * _depth(_SPANS[base + ix], y_robot_m)
        if d < depth:
            depth = d
    return depth


def arm_reaches(
    arm: Arm, x_robot_m: float, y_robot_m: float, z_robot_m: float, yaw_robot_rad: float
) -> bool:
    """Whether ``arm`` reaches the tool-down pose (robot frame; the yaw modulo π): its depth
    in the table is at least :data:`MARGIN_M`. Poses outside the table's x range are left
    to the workspace box."""
    y, yaw = (y_robot_m, yaw_robot_rad) if arm == "left" else (-y_robot_m, -yaw_robot_rad)
    return reach_depth_m(x_robot_m, y, z_robot_m, yaw) >= MARGIN_M
