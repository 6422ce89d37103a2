"""The overhead camera: the scene rendered straight down, with the homography from the board
plane to its pixels, and where the arms lie in its image."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from craft_ui.robot.sim.config import SimError
from craft_ui.robot.sim.scene import SimScene
from craft_ui.robot.sim.world import BOARD_MARGIN_M, OVERHEAD_CAMERA_HEIGHT_M, overhead_view_m

Array = npt.NDArray[np.float64]


class _View(NamedTuple):
    fovy_deg: float
    H_pixel_from_board: Array


def _scene(sim: Any) -> SimScene:
    return sim if isinstance(sim, SimScene) else sim.scene


def _overhead_view(
    sc: SimScene, width: int, height: int, margin_m: float = BOARD_MARGIN_M
) -> _View:
    """The overhead camera's field of view for an image size (the whole board and
    ``margin_m`` around it in frame) and its homography from the board plane."""
    if not (16 <= width <= 1920 and 16 <= height <= 1440):
        raise SimError(f"render size {width}×{height} is out of range; at most 1920×1440")
    if not 0.0 <= margin_m <= 1.0:
        raise SimError(f"view margin {margin_m:g} m is out of range; 0 to 1 m")
    nx, ny = sc.board.grid.size_m
    cx, cy = nx / 2.0, ny / 2.0
    Z = OVERHEAD_CAMERA_HEIGHT_M
    lo, hi = overhead_view_m(sc.board, width, height, margin_m)
    half_v = float(hi[1] - lo[1]) / 2.0  # vertical half-extent on the board plane
    fovy_rad = 2.0 * math.atan(half_v / Z)
    f = (height / 2.0) / math.tan(fovy_rad / 2.0)
    u0, v0 = width / 2.0, height / 2.0
    H = np.array([[f / Z, 0.0, u0 - f * cx / Z], [0.0, -f / Z, v0 + f * cy / Z], [0.0, 0.0, 1.0]])
    return _View(math.degrees(fovy_rad), H)


def render_overhead(
    sim: Any,
    width: int = 1280,
    height: int = 720,
    *,
    show_robot: bool = False,
    margin_m: float = BOARD_MARGIN_M,
) -> tuple[npt.NDArray[np.uint8], Array]:
    """Render the scene straight down from above the board centre.

    Args:
        sim: a :class:`SimScene`, or anything with a ``scene`` attribute holding one (the
            :class:`~craft_ui.robot.sim.backend.SimBackend`).
        width, height: image size in pixels (at most 1920 × 1440).
        show_robot: draw the arms too (by default they are left out, as if the camera saw the
            board between two arm motions, so the cable is not hidden under them; a look
            at the cable draws them, as a real camera sees them, and masks them with
            :func:`overhead_robot_mask`).
        margin_m: how much of the table around the board is in frame.

    Returns:
        (rgb, H_pixel_from_board): the image (height × width × 3, uint8) and the 3×3
        homography mapping board-frame metres (x, y, 1) on the board plane z = 0 to pixels
        (u, v, 1), origin top-left.

    Raises:
        SimError: no offscreen OpenGL (set MUJOCO_GL=egl or osmesa before starting).
    """
    sc = _scene(sim)
    view = _overhead_view(sc, width, height, margin_m)
    rgb = sc.render_overhead_camera(width, height, view.fovy_deg, show_robot=show_robot)
    return rgb, view.H_pixel_from_board


def overhead_robot_mask(
    sim: Any, width: int = 1280, height: int = 720, *, margin_m: float = BOARD_MARGIN_M
) -> npt.NDArray[np.bool_]:
    """Where the arms and grippers lie, at their present poses, in the image
    :func:`render_overhead` takes at this size and margin (height × width, True on the
    robot).

    Raises:
        SimError: no offscreen OpenGL.
    """
    sc = _scene(sim)
    view = _overhead_view(sc, width, height, margin_m)
    return sc.robot_pixels_overhead(width, height, view.fovy_deg)
