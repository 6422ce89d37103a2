"""The follower's look before its grasp for a U/Y-clip insertion (the paper's IV-B.2 (c)).

The follower's grasp steps arrive at the plan's predicted grasp P̃_l; a fresh overhead
image's cable nearest to it gives the grasp point and yaw (:func:`overhead_grasp_refiner`,
which the GUI's supervisor uses as it is). The runner's look (:func:`follower_look`) adds
what a run needs where the robot itself is in the picture: the open follower moved aside and
back for a second look where it hid P̃_l (:mod:`~craft_ui.robot.aside`), P̃_l taken at
another point of eq. 7's line where the leader's arm still hides it
(:mod:`~craft_ui.robot.look_line`), and a look that finds no cable where nothing hid it as
the run's failure.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Camera
from craft_ui.errors import CraftError
from craft_ui.planner.plan import Step
from craft_ui.robot.aside import aside_moves
from craft_ui.robot.backend import Backend, GripperState
from craft_ui.robot.failure import FailureStage
from craft_ui.robot.look_line import LINE_MAX_OFF_M, grasp_steps, line_candidates, line_height_m
from craft_ui.robot.supervisor import AbortRun, GraspRefiner

log = logging.getLogger(__name__)

ImageCapture = Callable[[], tuple[npt.NDArray[np.uint8], Camera]]
"""A fresh overhead image of the board and the camera that took it."""

Abort = Callable[[FailureStage, str], AbortRun]
"""The runner's failure: records why (stage, reason) and gives the error that ends the run."""


@runtime_checkable
class HidesPoints(Protocol):
    """A capture that knows where the robot hid the board in its last image
    (:class:`~craft_ui.robot.looks.MaskedCapture`)."""

    def hides(self, xy_m: npt.ArrayLike, within_m: float = 0.0) -> bool: ...


def overhead_grasp_refiner(board: Board, capture: ImageCapture) -> GraspRefiner:
    """The paper's run-time follower grasp: perception on a fresh overhead image.

    The follower's grasp steps arrive at the plan's predicted grasp P̃_l; the image's cable
    nearest to it (threshold, BFS, RANSAC line; :func:`craft_ui.annotate.image_grasp_selector`)
    gives the grasp point and yaw, which every grasp step takes (heights unchanged). The
    image gives the cable's direction only modulo π (the jaws are symmetric); each step keeps
    the half turn its plan chose (the one nearest its planned yaw), which the plan picked
    for the wrist's room on the turn ahead.

    Raises (from the refiner): perception errors (no cable near P̃_l, bad image), which the
    supervisor reports before keeping the planned grasp.
    """

    def refine(steps: Sequence[Step]) -> Sequence[Step]:
        from craft_ui.annotate import image_grasp_selector

        image, camera = capture()
        select = image_grasp_selector(image, camera, board=board)
        first = steps[0].pose
        return grasp_steps(steps, select(np.array([first.x_m, first.y_m])))

    return refine


def follower_look(
    board: Board, backend: Backend, capture: ImageCapture, abort: Abort
) -> GraspRefiner:
    """The paper's IV-B.2 (c), :func:`overhead_grasp_refiner`; a look that finds no
    cable near P̃_l fails the run (``abort``), unless the robot hid the board at P̃_l or
    close enough to it to have cut the cable there short of what the image keeps as cable
    (:data:`~craft_ui.annotate.SPECK_EXTENT_WIDTHS` cable widths: the leader's own
    forearm over the cable it has just pulled, the stretch left between it and a
    fixture dropped as a speck).

    A look whose nearest cable in view lies farther from P̃_l than the board the robot
    hid around it is treated as one that found none there.

    Then the open follower moves aside and back (:func:`look_aside`) and the look is
    taken again. Its grasp is taken where it shows a cable and the robot hid nothing
    nearer P̃_l than that cable; else, where the leader's arm still hides P̃_l, at
    another point of eq. 7's line whose nearest cable is in view (the grasp's
    ``look_line_m``, :mod:`~craft_ui.robot.look_line`); otherwise nothing says the
    cable is elsewhere, and the planned grasp stands."""
    from craft_ui.annotate import SPECK_EXTENT_WIDTHS, GraspError

    refine = overhead_grasp_refiner(board, capture)
    width_m = 2.0 * board.cable.radius_m
    unseen_within_m = SPECK_EXTENT_WIDTHS * width_m

    def hidden_within(at: tuple[float, float], r_m: float) -> bool:
        """Whether the last image's robot hid the board within ``r_m`` of ``at``."""
        return isinstance(capture, HidesPoints) and capture.hides(at, r_m)

    def hid_nearer(at: tuple[float, float], off_m: float) -> bool:
        """Whether the robot hid the board nearer ``at`` than the cable in view ``off_m``
        from it. The cable in view nearest a point is the nearest cable only where it did
        not: a stretch hidden closer (under the leader's arm) may be the one the leader
        holds, and the one in view another span."""
        return off_m > unseen_within_m and hidden_within(at, off_m - width_m)

    def look(steps: Sequence[Step]) -> Sequence[Step]:
        item, q = steps[0].item, steps[0].pose
        p_l = (q.x_m, q.y_m)

        try:
            seen = refine(steps)
            off_m = math.hypot(seen[0].pose.x_m - p_l[0], seen[0].pose.y_m - p_l[1])
            # As on the second look (t4 s2155: the tail 39 mm off taken, the leader's
            # stretch 7 mm from P̃_l hidden; the jaws closed on nothing).
            if not hid_nearer(p_l, off_m):
                return seen
            hidden = GraspError(
                f"the cable in view nearest P̃_l lies {1000 * off_m:.0f} mm from it, "
                "and the robot hid the board nearer"
            )
        except GraspError as err:
            if not hidden_within(p_l, unseen_within_m):
                reason = f"item {item}: perception lost: looking for the follower's grasp: {err}"  # fmt: skip
                raise abort(FailureStage.LOOK, reason) from None
            hidden = err
        except CraftError as err:
            raise abort(FailureStage.LOOK, f"item {item}: {err}") from None
        try:
            again = look_aside(board, backend, steps[0], lambda: in_view(steps), abort)
        except AbortRun:
            raise  # the arm did not come back: already the run's failure
        except CraftError as err:
            raise abort(FailureStage.LOOK, f"item {item}: {err}") from None
        if again is not None:
            return again
        log.debug("item %d: the robot hid the cable at P̃_l, planned grasp kept (%s)", item, hidden)  # fmt: skip
        raise hidden  # the caller's signal to keep the planned grasp, not a failure

    def in_view(steps: Sequence[Step]) -> Sequence[Step] | None:
        """One image's grasp: the cable nearest P̃_l, else nearest the look line's
        other points (:mod:`~craft_ui.robot.look_line`), nearest τ first, at the line's
        height there; None where the image shows neither."""
        from craft_ui.annotate import image_grasp_selector

        image, camera = capture()
        select = image_grasp_selector(image, camera, board=board)
        q = steps[0].pose
        points = [(np.array([q.x_m, q.y_m]), False)]
        points += [(c.xy_m, True) for c in line_candidates(steps)]
        for p, slid in points:
            try:
                g = select(p)
            except GraspError:
                continue
            off_m = float(np.linalg.norm(g.xy_board_m - p))
            if hid_nearer((float(p[0]), float(p[1])), off_m):
                continue
            if not slid:
                return grasp_steps(steps, g)
            if off_m <= LINE_MAX_OFF_M:
                log.debug("item %d: P̃_l hidden; the look line's point at %s shows the cable", steps[0].item, np.round(p, 4))  # fmt: skip
                return grasp_steps(steps, g, z_m=line_height_m(steps[0], g.xy_board_m))
        return None

    return look


def look_aside(
    board: Board,
    backend: Backend,
    step: Step,
    look: Callable[[], Sequence[Step] | None],
    abort: Abort,
) -> Sequence[Step] | None:
    """``look`` taken again with ``step``'s arm, open, moved aside and then back where it
    stood (:func:`~craft_ui.robot.aside.aside_moves`): the plan's grasp then starts from
    the pose, and the joints, the plan left the arm in. Where the arm is not open or
    has nowhere to go, ``look`` is taken again where it stands; None where its move
    aside fails. An arm that does not come back fails the run (``abort``)."""
    arm = backend.state().arms[step.arm]
    moves = aside_moves(board, step, arm.tcp) if arm.gripper is GripperState.OPEN else None
    if moves is None:
        return look()
    there, back = moves
    result = backend.execute(there)
    log.debug("item %d: %s arm moved aside for the follower's look, to %s (%s)", step.item, step.arm, there.pose, result.failure or "ok")  # fmt: skip
    if not result.ok:
        return None
    try:
        return look()
    finally:
        result = backend.execute(back)
        if not result.ok:
            reason = f"item {step.item}: moving the {step.arm} arm back from aside: {result.failure}"  # fmt: skip
            raise abort(FailureStage.STEP, reason) from None
