"""The simulated cable's initial lay: a seeded random lay (:func:`seeded_lay`) that keeps to
where the overhead camera sees the table free of the parked robot (:class:`LayRegion`), or
a traced cable laid as it was seen (:func:`given_lay`).

A run looks at the cable before its first grasp, as over a real board: a lay that runs out
of the camera's view, or under the parked robot (whose arms and torso the look masks), has
a stretch no image shows, and the look loses the cable there however good the tracer. A
real cell's operator lays the cable where the camera sees it; so does the simulator.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board
from craft_ui.geometry import arc_lengths, random_cable_lay
from craft_ui.robot.sim.config import SimError
from craft_ui.robot.sim.world import (
    LOOK_IMAGE_SIZE_PX,
    LOOK_VIEW_MARGIN_M,
    f0_exit,
    overhead_view_m,
)

Array = npt.NDArray[np.float64]

RobotBox = tuple[tuple[float, float], tuple[float, float]]
"""A robot-frame box on the table: ((x_min, x_max), (y_min, y_max)), metres."""

PARKED_ROBOT_FOOTPRINT: tuple[RobotBox, ...] = (
    ((-0.40, 0.045), (-0.21, 0.21)),
    ((-0.20, 0.08), (0.16, 0.39)),
    ((-0.20, 0.08), (-0.39, -0.16)),
    ((-0.15, 0.40), (0.37, 0.66)),
    ((-0.15, 0.40), (-0.66, -0.37)),
)
"""What the parked YuMi hides from the overhead camera, as robot-frame boxes: the torso
(up to x 0.045 m), the shoulders and upper arms beside it (up to x 0.08 m) and each forearm
out to its parking pose beside the board (up to x 0.40 m). Its silhouette in the looks'
robot mask with a few millimetres to spare (tests/robot/sim/test_lay_region.py renders it)."""

LAY_VIEW_INSET_M = 0.0
"""The lay keeps this far inside the edge of the looks' view: the tracer reads nothing on
the image's border, and a cable half cut by it is not followed."""


@dataclasses.dataclass(frozen=True)
class LayRegion:
    """Where a seeded lay may run: inside the looks' view of the board (board frame, inset
    by :data:`LAY_VIEW_INSET_M`) and off the parked robot's footprint.

    Attributes:
        lo_m, hi_m: the view's corners on the board plane (board frame), already inset.
        T_robot_board: the board's placement (board frame to robot frame).
        footprint: the parked robot's footprint, robot-frame boxes.
    """

    lo_m: tuple[float, float]
    hi_m: tuple[float, float]
    T_robot_board: tuple[tuple[float, ...], ...]
    footprint: tuple[RobotBox, ...] = PARKED_ROBOT_FOOTPRINT

    def contains(self, xy_board_m: npt.ArrayLike) -> bool:
        """Whether a board point may carry the lay."""
        x, y = (float(v) for v in np.asarray(xy_board_m, dtype=np.float64)[:2])
        if not (self.lo_m[0] <= x <= self.hi_m[0] and self.lo_m[1] <= y <= self.hi_m[1]):
            return False
        T = self.T_robot_board
        xr = T[0][0] * x + T[0][1] * y + T[0][3]
        yr = T[1][0] * x + T[1][1] * y + T[1][3]
        return not any(bx[0] <= xr <= bx[1] and by[0] <= yr <= by[1] for bx, by in self.footprint)


def lay_region(board: Board) -> LayRegion:
    """The :class:`LayRegion` of ``board`` for the looks' view
    (:data:`~craft_ui.robot.sim.world.LOOK_IMAGE_SIZE_PX`,
    :data:`~craft_ui.robot.sim.world.LOOK_VIEW_MARGIN_M`)."""
    lo, hi = overhead_view_m(board, *LOOK_IMAGE_SIZE_PX, LOOK_VIEW_MARGIN_M)
    lo, hi = lo + LAY_VIEW_INSET_M, hi - LAY_VIEW_INSET_M
    T = board.placement.T_robot_board
    return LayRegion(
        (float(lo[0]), float(lo[1])),
        (float(hi[0]), float(hi[1])),
        tuple(tuple(float(v) for v in row) for row in T),
    )


def seeded_lay(board: Board, seed: int) -> Array:
    """The seeded random lay, kept to :func:`lay_region`; a long cable on a crowded board
    may not fit within the default margin, so it is then allowed to spill further onto the
    table around the board, as a real one does; and where even that fails (a fixture a few
    holes straight ahead of F0's exit blocks every gradual bend), the lay may bend round
    what it runs into tightly (``tight_bends``) and lie against the fixtures, as a real
    cable does. Where no lay fits the view at all, the lay may leave it. The lays that
    fitted before are kept as they were.

    Raises:
        SimError: no lay fits.
    """
    region = lay_region(board)
    last: ValueError | None = None
    loose: dict[str, Any] = {}
    tight: dict[str, Any] = {"tight_bends": True, "clearance_m": board.cable.radius_m}
    for kind in (loose, tight):
        for margin in (0.06, 0.12, 0.2):
            try:
                return random_cable_lay(
                    board,
                    seed,
                    margin_m=margin,
                    within_m=(region.lo_m, region.hi_m),
                    allowed=region.contains,
                    **kind,
                )
            except ValueError as err:
                last = err
    # A cable too long for the view still lies somewhere: as on a real cell, part of it then
    # runs where the camera does not see it, and the look, not the lay, says whether what it
    # saw is enough (a stretch it needs and cannot see ends the run as perception lost).
    for kind in (loose, tight):
        try:
            return random_cable_lay(board, seed, margin_m=0.2, **kind)
        except ValueError as err:
            last = err
    raise SimError(f"{last}; use a shorter cable or fewer fixtures")


def given_lay(board: Board, lay_xy_m: npt.ArrayLike) -> Array:
    """A traced cable as a lay. It starts where the cable leaves F0, as the seeded lays do
    (a trace may begin inside the connector: what lies before its point nearest the exit
    is dropped). A trace ends where the camera lost the cable (or at its free end), so it
    is carried on straight along its last direction to the cable's length; laid shorter,
    the cable's elements would be squeezed together and spring out.

    Raises:
        SimError: not a polyline of board points, or one that ends where it leaves F0.
    """
    xy = np.asarray(lay_xy_m, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[0] < 2 or xy.shape[1] < 2 or not np.all(np.isfinite(xy[:, :2])):
        raise SimError(f"a cable lay must be an (N ≥ 2, 2) array of board points, not {xy.shape}")
    exit_xy, _ = f0_exit(board)
    xy = xy[:, :2]
    k = int(np.argmin(np.linalg.norm(xy - exit_xy, axis=1)))
    xy = np.vstack([exit_xy, xy[k + 1 :]])
    if len(xy) < 2:
        raise SimError("the cable lay ends where it leaves F0")
    s = arc_lengths(xy)
    short = board.cable.length_m - float(s[-1])
    if short > 1e-6:
        d = xy[-1] - xy[-2]
        d = d / max(float(np.linalg.norm(d)), 1e-12)
        xy = np.vstack([xy, xy[-1] + short * d])
    return xy
