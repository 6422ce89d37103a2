"""Looks at the cable through the overhead camera, as a run on a real board takes them (the
paper's IV-B): before the initial grasps, before the follower's grasp of every U/Y-clip
insertion, and before a final connector takes the free end.

A look takes a fresh image with the arms in it, as a camera over a real board sees them.
Where the arms and grippers lie in that image is known from their poses
(:data:`RobotPixels`); those pixels are painted the plate's colour before anything reads
the image (:func:`mask_robot`), so no tracer takes a dark gripper or a shadowed link for
cable. The cable under an arm becomes a gap, which the tracer, told which pixels were painted,
bridges as it bridges one under a fixture.
The image is then traced by a :data:`Tracer` (annotate's :func:`trace_cable` by default; a
learned one plugs in the same way), or the follower's grasp is chosen in it by the
refiner the GUI's supervisor and the runner use
(:func:`craft_ui.robot.follower_look.overhead_grasp_refiner`).

A look that finds nothing to use raises :class:`LookError`, whose message starts with
"perception lost": the run stops there for its own reason instead of grasping where the
cable is not.

The hooks are the runner's ``Perception``: :class:`MaskedCapture` is an ``ImageCapture`` (a
fresh image and its camera), :func:`cable_look` makes a ``CableLook`` (the cable as it lies
now, board frame, F0 first).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from typing import Any, NamedTuple, Protocol

import cv2
import numpy as np
import numpy.typing as npt

from craft_ui.annotate import PerceptionError, TraceResult, trace_cable
from craft_ui.board import Board, Camera
from craft_ui.geometry import resample
from craft_ui.planner.hold import half_turn_delta
from craft_ui.robot.runner import CableLook, ImageCapture

log = logging.getLogger(__name__)

Array = npt.NDArray[np.float64]


class Tracer(Protocol):
    """Traces the cable from F0 in an overhead image (image, board, camera), the pixels
    painted out of it ``hidden`` (:func:`craft_ui.annotate.trace_cable`'s arguments)."""

    def __call__(
        self,
        image: npt.NDArray[np.uint8],
        board: Board,
        camera: Camera,
        /,
        *,
        hidden: npt.NDArray[np.bool_] | None = None,
    ) -> TraceResult: ...


RobotPixels = Callable[[], npt.NDArray[np.bool_]]
"""Where the arms and grippers lie, at their present poses, in the image about to be taken
(height × width, True on the robot)."""

ROBOT_MASK_GROW_M = 0.003
"""The robot's mask is grown by this much on the board: the anti-aliased rim of a light
link against the plate is darker than either and would read as a thin dark line."""


class LookError(PerceptionError):
    """A look at the cable found nothing to use (perception lost): no trace from F0, a
    trace that stops short of what the step needs, or no cable near the predicted grasp."""


@dataclasses.dataclass(frozen=True, eq=False)
class CableSeen:
    """One look that traced the cable.

    Attributes:
        trace: the tracer's result on the masked image.
        camera: the camera that took the image.
    """

    trace: TraceResult
    camera: Camera

    @property
    def cable_xy_m(self) -> Array:
        """The traced centreline, board frame, (N, 2), F0 first."""
        return self.trace.points_board_m


class GraspOffset(NamedTuple):
    """How far a grasp chosen from an image is from the cable as it really lies.

    Attributes:
        off_cable_m: distance (board plane) from the grasp point to the true centreline.
        yaw_error_deg: angle between the grasp's cable direction and the true cable's
            direction at its nearest point, folded into [0, 90] (the jaws are symmetric).
    """

    off_cable_m: float
    yaw_error_deg: float


def grow_px(camera: Camera, board: Board, grow_m: float = ROBOT_MASK_GROW_M) -> int:
    """``grow_m`` on the board in pixels of ``camera`` (at the board's centre)."""
    centre = np.array(board.grid.size_m) / 2.0
    a, b = camera.pixel_from_board(np.stack([centre, centre + np.array([grow_m, 0.0])]))
    return max(1, math.ceil(float(np.linalg.norm(b - a))))


def mask_robot(
    rgb: npt.NDArray[np.uint8], robot: npt.NDArray[np.bool_], grow: int
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.bool_]]:
    """``rgb`` with the robot's pixels (grown by ``grow`` px) painted the plate's colour:
    the median of the brightest half of the pixels not on the robot (the plate is the
    brightest large surface in view). Returns the image and the pixels painted."""
    if robot.shape != rgb.shape[:2]:
        raise LookError(
            f"the robot mask is {robot.shape[1]}×{robot.shape[0]} px but the image is "
            f"{rgb.shape[1]}×{rgb.shape[0]} px; take both at the same size"
        )
    if not np.any(robot):
        return rgb, robot.copy()
    k = 2 * grow + 1
    grown = cv2.dilate(robot.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    covered = grown > 0
    free = rgb[~covered].reshape(-1, rgb.shape[2] if rgb.ndim == 3 else 1)
    if len(free) == 0:
        raise LookError("perception lost: the arms cover the whole image")
    lum = free.astype(np.float64).mean(axis=1)
    fill = np.median(free[lum >= np.median(lum)], axis=0).astype(np.uint8)
    out = rgb.copy()
    out[covered] = fill.reshape(out[covered].shape[1:]) if rgb.ndim == 3 else fill[0]
    return out, covered


class MaskedCapture:
    """An :data:`ImageCapture` whose images have the robot masked out (:func:`mask_robot`),
    where ``robot_pixels`` says it is when the image is taken; it remembers where the
    robot hid the board in its last image (:meth:`hides`)."""

    def __init__(
        self,
        take: ImageCapture,
        robot_pixels: RobotPixels,
        board: Board,
        grow_m: float = ROBOT_MASK_GROW_M,
    ) -> None:
        self._take = take
        self._robot_pixels = robot_pixels
        self._board = board
        self._grow_m = grow_m
        self._last: tuple[npt.NDArray[np.bool_], Camera] | None = None

    def __call__(self) -> tuple[npt.NDArray[np.uint8], Camera]:
        rgb, camera = self._take()
        out, covered = mask_robot(
            rgb, self._robot_pixels(), grow_px(camera, self._board, self._grow_m)
        )
        self._last = (covered, camera)
        log.debug("look: %d px of %d masked as robot", int(covered.sum()), covered.size)
        return out, camera

    @property
    def painted(self) -> npt.NDArray[np.bool_] | None:
        """The pixels painted out of the last image (the robot, grown), or None before the
        first."""
        return None if self._last is None else self._last[0]

    def hides(self, xy_m: npt.ArrayLike, within_m: float = 0.0) -> bool:
        """Whether the robot hid the board point ``xy_m``, or any board point within
        ``within_m`` of it, in the last image (False before the first, or off the image)."""
        if self._last is None:
            return False
        covered, camera = self._last
        u, v = camera.pixel_from_board(np.asarray(xy_m, dtype=np.float64)[:2])
        h, w = covered.shape
        iu, iv = round(float(u)), round(float(v))
        r = grow_px(camera, self._board, within_m) if within_m > 0.0 else 0
        if not (-r <= iu < w + r and -r <= iv < h + r):
            return False
        lo_u, lo_v = max(0, iu - r), max(0, iv - r)
        win = covered[lo_v : min(h, iv + r + 1), lo_u : min(w, iu + r + 1)]
        vv, uu = np.nonzero(win)
        return bool(np.any((uu + lo_u - iu) ** 2 + (vv + lo_v - iv) ** 2 <= r * r))


def sim_capture(
    sim: Any,
    board: Board,
    *,
    size_px: tuple[int, int] | None = None,
    margin_m: float | None = None,
) -> MaskedCapture:
    """The simulator's overhead camera as a real one sees the board: the scene rendered from
    its present state with the arms drawn, and the arms masked from their poses.

    Args:
        sim: the :class:`~craft_ui.robot.sim.backend.SimBackend` (or its scene).
        board: the board.
        size_px: (width, height) of the image; None: the looks' own
            (:data:`~craft_ui.robot.sim.world.LOOK_IMAGE_SIZE_PX`).
        margin_m: how much of the table around the board is in view; None: the looks' own
            (:data:`~craft_ui.robot.sim.world.LOOK_VIEW_MARGIN_M`).
    """
    from craft_ui.robot.sim.render import overhead_robot_mask, render_overhead
    from craft_ui.robot.sim.world import LOOK_IMAGE_SIZE_PX, LOOK_VIEW_MARGIN_M

    w, h = size_px or LOOK_IMAGE_SIZE_PX
    margin_m = LOOK_VIEW_MARGIN_M if margin_m is None else margin_m

    def take() -> tuple[npt.NDArray[np.uint8], Camera]:
        rgb, H = render_overhead(sim, w, h, show_robot=True, margin_m=margin_m)
        rows = tuple(tuple(float(v) for v in row) for row in H)
        return rgb, Camera(H_pixel_from_board=rows, image_size_px=(w, h))  # type: ignore[arg-type]

    return MaskedCapture(take, lambda: overhead_robot_mask(sim, w, h, margin_m=margin_m), board)


def look_at_cable(
    capture: ImageCapture,
    board: Board,
    *,
    tracer: Tracer = trace_cable,
    reach_m: float | None = None,
    what: str = "the cable",
) -> CableSeen:
    """Take an image and trace the cable in it.

    Args:
        capture: the camera (its images already masked, :class:`MaskedCapture`).
        board: the board.
        tracer: the tracer.
        reach_m: the arc length from F0 the trace must reach (the initial grasps); None:
            the whole cable (the free end).
        what: what the look is for, for the error message.

    Raises:
        LookError: no trace, or one that stops short of ``reach_m`` (perception lost).
    """
    rgb, camera = capture()
    # The cable runs on under the arms painted out: the tracer bridges there as under a
    # fixture (an arm over a bend hides more of it than a straight gap's reach).
    hidden = capture.painted if isinstance(capture, MaskedCapture) else None
    try:
        trace = tracer(rgb, board, camera, hidden=hidden)
    except PerceptionError as err:
        raise LookError(f"perception lost: looking for {what}: {err}") from None
    need = reach_m if reach_m is not None else trace.expected_length_m
    if trace.status == "lost" and (reach_m is None or trace.length_m < need):
        raise LookError(
            f"perception lost: looking for {what}, the trace of the cable is lost "
            f"{trace.length_m:.3f} m from F0, short of the {need:.3f} m it must reach"
        )
    if len(trace.points_board_m) < 2:
        raise LookError(f"perception lost: looking for {what}, the trace is a single point")
    return CableSeen(trace=trace, camera=camera)


def cable_look(
    capture: ImageCapture,
    board: Board,
    *,
    tracer: Tracer = trace_cable,
    settle: Callable[[], object] | None = None,
) -> CableLook:
    """A :data:`CableLook` from images: wait for the cable to come to rest (``settle``, if
    given), then trace the whole cable (:func:`look_at_cable`).

    Raises (from the look): :class:`LookError`.
    """

    def look() -> Array:
        if settle is not None:
            settle()
        return look_at_cable(capture, board, tracer=tracer, what="the free end").cable_xy_m

    return look


def grasp_offset(
    cable_xyz: npt.ArrayLike, xy_m: npt.ArrayLike, cable_yaw_rad: float
) -> GraspOffset:
    """The :class:`GraspOffset` of a grasp at ``xy_m`` across a cable running at
    ``cable_yaw_rad`` (the plan's pose yaw), against the cable as it lies (``cable_xyz``,
    (N, 2) or (N, 3), board frame)."""
    c = np.asarray(cable_xyz, dtype=np.float64)[:, :2]
    fine = resample(c, 0.0005)
    d = np.linalg.norm(fine - np.asarray(xy_m, dtype=np.float64)[:2], axis=1)
    k = int(np.argmin(d))
    a, b = fine[max(0, k - 4)], fine[min(len(fine) - 1, k + 4)]
    true_yaw = math.atan2(b[1] - a[1], b[0] - a[0])
    diff = abs(half_turn_delta(cable_yaw_rad, true_yaw))
    return GraspOffset(off_cable_m=float(d[k]), yaw_error_deg=math.degrees(diff))


def end_offset(
    cable_xyz: npt.ArrayLike, seen_xy: npt.ArrayLike, tail_m: float = 0.02
) -> GraspOffset:
    """How far a traced cable's free end is from the true one: the distance between the two
    ends, and the angle between their last ``tail_m`` of cable, folded into [0, 90]."""
    true_xy = np.asarray(cable_xyz, dtype=np.float64)[:, :2]
    seen = np.asarray(seen_xy, dtype=np.float64)[:, :2]

    def tail_yaw(c: Array) -> float:
        fine = resample(c, 0.0005)
        k = max(0, len(fine) - 1 - round(tail_m / 0.0005))
        d = fine[-1] - fine[k]
        return math.atan2(d[1], d[0])

    diff = abs(half_turn_delta(tail_yaw(seen), tail_yaw(true_xy)))
    return GraspOffset(
        off_cable_m=float(np.linalg.norm(seen[-1] - true_xy[-1])), yaw_error_deg=math.degrees(diff)
    )
