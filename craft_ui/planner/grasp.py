"""Grasp points for the following gripper (the paper's step 2.2 (c), also used by the hand swap).

A :data:`GraspSelector` turns the seed point P̃_l = P_i + τ(G2 − P_i) of eq. 7 into a grasp on
the cable. At run time the image-based selector (``craft_ui.annotate.image_grasp_selector``)
does what the paper describes (threshold the overhead image, BFS to the cable pixel nearest
P̃_l, RANSAC line in a small window, grasp perpendicular to it). At plan time, without an image, the planner predicts the
grasp with :func:`segment_grasp`: P̃_l itself, perpendicular to the straight segment the cable
is assumed to follow.

Both give a :class:`craft_ui.geometry.Grasp`, whose ``cable_yaw_rad`` is the plan's
:class:`~craft_ui.planner.plan.Pose` yaw (the yaw convention is documented there).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from craft_ui.geometry import Grasp, wrap_pi

GraspSelector = Callable[[npt.NDArray[np.float64]], Grasp]
"""P̃_l (board-frame xy, shape (2,)) → the follower's grasp on the cable."""


def segment_grasp(p_tilde_l: npt.ArrayLike, start: npt.ArrayLike, end: npt.ArrayLike) -> Grasp:
    """The plan-time prediction: P̃_l itself, the jaws closing perpendicular to
    ``start → end``.

    A zero-length segment gives the closing axis along +y (cable along +x).
    """
    p = np.asarray(p_tilde_l, dtype=np.float64)
    a = np.asarray(start, dtype=np.float64)
    b = np.asarray(end, dtype=np.float64)
    dx, dy = float(b[0] - a[0]), float(b[1] - a[1])
    return Grasp.across((float(p[0]), float(p[1])), wrap_pi(math.atan2(dy, dx) + math.pi / 2.0))


def segment_grasp_selector(start: npt.ArrayLike, end: npt.ArrayLike) -> GraspSelector:
    """A :data:`GraspSelector` that predicts grasps on the segment ``start → end``."""
    a = np.array(start, dtype=np.float64)
    b = np.array(end, dtype=np.float64)

    def select(p_tilde_l: npt.NDArray[np.float64]) -> Grasp:
        return segment_grasp(p_tilde_l, a, b)

    return select
