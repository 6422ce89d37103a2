"""The arms' reach on the board, from the planner's own reach model (``Reach``: the
workspace box and how far each arm reaches past the robot's mid-plane), so the overlay and
the out-of-reach warning agree with what planning will refuse."""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from craft_ui.board import Z0_M, Board
from craft_ui.planner._steps import Reach
from craft_ui.planner.plan import Arm

ARMS: tuple[Arm, Arm] = ("left", "right")
SAMPLE_M = 0.004
"""Grid step of the outline's sampling."""


def out_of_reach(board: Board) -> tuple[int, ...]:
    """Ids of the fixtures that neither arm reaches (on the board plane)."""
    reach = Reach(board)
    out = []
    for f in board.fixtures:
        x, y = board.xy_of(f.id)
        if not any(reach.arm_contains(a, float(x), float(y), Z0_M) for a in ARMS):
            out.append(f.id)
    return tuple(out)


def reach_outline(
    board: Board, arm: Arm, extent_xy_m: tuple[float, float, float, float]
) -> npt.NDArray[np.float64]:
    """The outline of ``arm``'s reach over the board plane within ``extent`` (x0, y0, x1,
    y1, board frame): line segments (N, 2, 2) in board metres."""
    x0, y0, x1, y1 = extent_xy_m
    xs = np.arange(x0, x1 + SAMPLE_M, SAMPLE_M)
    ys = np.arange(y0, y1 + SAMPLE_M, SAMPLE_M)
    reach = Reach(board)
    mask = np.zeros((len(ys), len(xs)), np.uint8)
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            mask[j, i] = reach.arm_contains(arm, float(x), float(y), Z0_M)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    segs = []
    for c in contours:
        pts = c[:, 0, :].astype(float)
        xy = np.stack([x0 + pts[:, 0] * SAMPLE_M, y0 + pts[:, 1] * SAMPLE_M], axis=1)
        segs.append(np.stack([xy, np.roll(xy, -1, axis=0)], axis=1))
    return np.concatenate(segs) if segs else np.zeros((0, 2, 2))
