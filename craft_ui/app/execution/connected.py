"""What the execution session does with a connected backend besides running plans on it:
offer the move to the ready pose, hand its overhead view to the GUI, read its state and
camera for display, and close it (with the camera its factory opened)."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Literal

from craft_ui.errors import CraftError
from craft_ui.robot.backend import Backend, BackendError, HasCamera, RobotState
from craft_ui.robot.runner import MovesToReady, Perception

from .views import BackendView
from .wiring import live_camera

if TYPE_CHECKING:
    from craft_ui.robot.real.camera import OverheadImage
    from craft_ui.robot.real.motion import ReadyMove

log = logging.getLogger(__name__)

AddLog = Callable[[Literal["info", "warn", "error"], str], None]
"""The session's log: a level and a line."""


def offer_ready_move(backend: Backend, add_log: AddLog) -> ReadyMove | None:
    """Where the arms stand away from the ready pose (a real YuMi after power-on stands
    at ABB's home pose), say so and return the move: the next run moves them there first,
    checked before. None where they stand there, or the backend has no such move."""
    if not isinstance(backend, MovesToReady):
        return None
    try:
        move = backend.ready_move()
    except CraftError as err:
        add_log("error", f"the arms cannot move to the ready pose from here: {err}")
        return None
    if move.needed:
        add_log(
            "info",
            f"the arms stand away from the ready pose: Run or Step moves both there first "
            f"({move.duration_s:.1f} s, drawn in orange), then preflights the plan from there",
        )
    return move if move.needed else None


def hand_over_view(
    kind: str,
    perception: Perception,
    listeners: Sequence[Callable[[BackendView], None]],
    add_log: AddLog,
) -> None:
    """Hand the backend's overhead view to the listeners: the simulator's cable lies
    where the simulator settled it (and a real one where the camera shows it), not where
    the board's photo shows a cable, so the GUI must see, trace and plan from this view
    for the run to find the cable."""
    capture = perception.capture
    if capture is None or not listeners:
        return
    try:
        rgb, camera = capture()
    except (CraftError, BackendError) as err:
        add_log(
            "warn",
            f"no overhead view from the {kind} backend ({err}): the plan stays made from "
            "the photo, whose cable may not lie where the backend's does",
        )
        return
    view = BackendView(kind, rgb, camera)
    for fn in list(listeners):
        try:
            fn(view)
        except Exception:
            log.exception("backend view listener failed")


def close_backend(backend: Backend, add_log: AddLog) -> None:
    """Close the backend and the camera its factory opened (a device held open would
    refuse the next connect)."""
    try:
        backend.close()
    except (CraftError, BackendError) as err:
        add_log("warn", f"on close: {err}")
    if isinstance(backend, HasCamera) and backend.view is not None:
        backend.view.source.close()


def poll_state(
    closing: threading.Event,
    poll_s: float,
    camera_s: float,
    connected: Callable[[], Backend | None],
    publish: Callable[[Backend, RobotState | None, OverheadImage | None], None],
) -> None:
    """Until ``closing``, read the ``connected`` backend's state every ``poll_s`` and a live
    camera's image every ``camera_s``, and ``publish`` them."""
    next_frame = 0.0
    while not closing.is_set():
        backend = connected()
        if backend is not None:
            try:
                st = backend.state()
            except (CraftError, BackendError):
                st = None
            take = time.monotonic() >= next_frame
            if take:
                next_frame = time.monotonic() + camera_s
            publish(backend, st, camera_frame(backend, take=take))
        closing.wait(poll_s)


def camera_frame(backend: Backend, *, take: bool) -> OverheadImage | None:
    """The newest overhead image: a fresh one from a live camera when ``take`` (at
    ``camera_hz``), else the last one the run's looks took."""
    if not isinstance(backend, HasCamera) or backend.view is None:
        return None
    view = backend.view
    if take and live_camera(view):
        try:
            return view.capture()
        except CraftError as err:
            log.debug("live camera frame: %s", err)
    return view.latest()
