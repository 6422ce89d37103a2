"""Whether one YuMi arm reaches a tool-down pose: the table of
:mod:`craft_ui.planner.arm_reach_data`, which the simulator's IK of the one YuMi model made.

The workspace box (``Board.workspace``) holds the points at least one arm reaches at every
yaw; an arm sent across into the other's half reaches some yaws there and not others (the
left arm at robot (0.25, −0.25) m on the board: yaws 45°–150°, not 165°–30°), so a
waypoint is checked against the arm that takes it at its yaw. The table is read
leniently: a pose counts as out of reach only where every grid point around it (x, y and
yaw, at the nearest of the table's heights) is, so that a pose is not refused for the
grid's coarseness. The
right arm is the left mirrored in the robot's x–z plane (y and yaw change sign).
"""

from __future__ import annotations

import math

from craft_ui.planner import arm_reach_data as data
from craft_ui.planner.plan import Arm


def _axis(lo: float, hi: float, step: float) -> tuple[float, int]:
    return lo, round((hi - lo) / step) + 1


_X0, _NX = _axis(*data.X_M)
_Y0, _NY = _axis(*data.Y_M)
_DX, _DY = data.X_M[2], data.Y_M[2]
_NYAW = 180 // data.YAW_STEP_DEG


def _around(v: float, v0: float, step: float, n: int) -> list[int] | None:
    """The grid indices either side of ``v`` (one on a grid line); None outside the grid."""
    f = (v - v0) / step
    if f < -1e-9 or f > n - 1 + 1e-9:
        return None
    lo = min(max(math.floor(f + 1e-9), 0), n - 1)
    return [lo] if abs(f - lo) < 1e-9 or lo == n - 1 else [lo, lo + 1]


def _height(z: float) -> int:
    """The table's height nearest ``z``."""
    return min(range(len(data.Z_M)), key=lambda k: abs(data.Z_M[k] - z))


def arm_reaches(
    arm: Arm, x_robot_m: float, y_robot_m: float, z_robot_m: float, yaw_robot_rad: float
) -> bool:
    """Whether ``arm`` may reach the tool-down pose (robot frame; the yaw modulo π): False
    only where the table says no grid point around it is reached. Poses outside the table's
    grid are left to the workspace box."""
    y, yaw = (y_robot_m, yaw_robot_rad) if arm == "left" else (-y_robot_m, -yaw_robot_rad)
    ix = _around(x_robot_m, _X0, _DX, _NX)
    iy = _around(y, _Y0, _DY, _NY)
    if ix is None or iy is None:
        return True
    f = (math.degrees(yaw) % 180.0) / data.YAW_STEP_DEG
    lo = math.floor(f + 1e-9) % _NYAW
    iyaws = [lo] if abs(f - round(f)) < 1e-9 else [lo, (lo + 1) % _NYAW]
    iz = _height(z_robot_m)
    for iw in iyaws:
        for i in ix:
            row = data.ROWS[(iz * _NYAW + iw) * _NX + i]
            if any(row[j] == "1" for j in iy):
                return True
    return False
