"""Where a follower's look may take P̃_l, and the grasp steps that take what it saw.

Eq. 7 puts P̃_l at τ of the straight cable from P_i to the leader's G2, and the follower
grasps the image's cable nearest it. The leader holds the cable at G2 with its arm reaching
over the board from the robot, so its forearm often lies over that line, P̃_l under it: the
camera cannot see the cable there, even with the follower moved aside. The planned grasp
then stands, on the straight cable the plan assumed, where the cable seldom is once the
leader has pulled it round a peg or across a clip (random tier-4 boards, seeds 2089, 2094 and
2096: the jaws closed on nothing, on 2089 27 mm from the cable). Any τ in (0, 1)
serves the paper's construction; :func:`line_candidates` gives the line's other points,
nearest the planned τ first, so the look takes P̃_l where the camera sees the cable and
the grasp's height from the same line there (:func:`grasp_steps`).

F1's clip has no G̃3 and so no line: G_F keeps the cable there and slides to G̃4
(:meth:`craft_ui.planner.craft._Craft.bimanual`). On 36 development trials (seeds
2086–2097, tiers 2–4) no later clip's look needed the line; on 2089 the cable bows more
than :data:`LINE_MAX_OFF_M` off it and the planned grasp still stands.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from craft_ui.geometry import Grasp
from craft_ui.planner.hold import half_turn_delta
from craft_ui.planner.plan import LookLine, Pose, Step

LINE_TAU_RANGE = (0.15, 0.85)
"""The τ a look may take on the line: short of P_i, where the cable bends round the previous
fixture (a peg's jaws-width from it), and of G2, where it rises into the leader's jaws."""

LINE_TAU_STEP = 0.05
"""The spacing of the τ tried (about 5 mm on a 10 cm line)."""

LINE_MAX_OFF_M = 0.02
"""A cable the look finds farther than this from a point of the line taken at another τ is
not taken: the plan's line is the cable's straight run, and a stretch found that far from
it is more likely another one (the tail lying across) than the run bowed that far."""


class LinePoint(NamedTuple):
    """A point of a grasp's look line: its xy (board frame, metres) and the fraction τ
    along the line from P_i (0) to G2 (1)."""

    xy_m: npt.NDArray[np.float64]
    tau: float


def _tau_of(line: LookLine, xy: Sequence[float]) -> float:
    a, b = np.array(line[0][:2]), np.array(line[1][:2])
    ab = b - a
    n2 = float(ab @ ab)
    return 0.0 if n2 < 1e-12 else float((np.asarray(xy, dtype=float)[:2] - a) @ ab / n2)


def line_candidates(steps: Sequence[Step]) -> list[LinePoint]:
    """The look line's points other than the planned P̃_l, nearest its τ first (none
    where the grasp has no line)."""
    line = steps[0].look_line_m
    if line is None:
        return []
    q = steps[0].pose
    tau0 = _tau_of(line, (q.x_m, q.y_m))
    lo, hi = LINE_TAU_RANGE
    n = round((hi - lo) / LINE_TAU_STEP)
    taus = [lo + k * LINE_TAU_STEP for k in range(n + 1)]
    taus = sorted(
        (t for t in taus if abs(t - tau0) > LINE_TAU_STEP / 2.0), key=lambda t: abs(t - tau0)
    )
    a, b = np.array(line[0][:2]), np.array(line[1][:2])
    return [LinePoint(a + t * (b - a), t) for t in taus]


def line_height_m(step: Step, xy: Sequence[float]) -> float | None:
    """The height of the step's look line at the foot of ``xy`` (clamped to the line), or
    None where the step has no line."""
    line = step.look_line_m
    if line is None:
        return None
    t = min(max(_tau_of(line, xy), 0.0), 1.0)
    return line[0][2] + t * (line[1][2] - line[0][2])


def grasp_steps(steps: Sequence[Step], g: Grasp, *, z_m: float | None = None) -> list[Step]:
    """A follower's grasp phase taking the grasp ``g``: every step at its point, each keeping
    the half turn of the jaws its plan chose (the one nearest its planned yaw, which the plan
    picked for the wrist's room on the turn ahead: the image gives the cable's direction
    only modulo π). With ``z_m``, the grasp is taken at that height: the steps at the plan's
    grasp height go to it, the approach above no lower than it."""
    (x, y), yaw = g.xy_board_m, g.cable_yaw_rad
    grasp_z = steps[-1].pose.z_m
    out = []
    for s in steps:
        z = s.pose.z_m
        if z_m is not None:
            z = z_m if abs(z - grasp_z) < 1e-9 else max(z, z_m)
        yaw_s = s.pose.yaw_rad + half_turn_delta(yaw, s.pose.yaw_rad)
        out.append(dataclasses.replace(s, pose=Pose(float(x), float(y), z, yaw_s)))
    return out
