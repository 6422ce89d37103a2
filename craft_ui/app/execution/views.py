"""What the execution panel shows: snapshots of the session (:class:`ExecutionView`), its
log lines (:func:`event_line` for the run's events), and the backend's overhead view handed
to the GUI on connect."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from craft_ui.board import Camera
from craft_ui.planner.plan import Plan
from craft_ui.robot.backend import RobotState
from craft_ui.robot.runner import RunResult
from craft_ui.robot.supervisor import EventKind, SupervisorEvent, SupervisorSnapshot

if TYPE_CHECKING:
    from craft_ui.robot.real.camera import OverheadImage
    from craft_ui.robot.real.motion import ReadyMove

ConnectionState = Literal["disconnected", "connecting", "connected", "failed"]


@dataclasses.dataclass(frozen=True)
class LogLine:
    """One line of the execution log: seconds since the session started, level, text."""

    time_s: float
    level: Literal["info", "warn", "error"]
    text: str


@dataclasses.dataclass(frozen=True)
class ExecutionView:
    """What the panel shows, at one moment.

    Attributes:
        backend_kind: the backend connected or being connected, or None.
        connection: the connection's state.
        problem: why the last connect or request failed, or None.
        supervisor: the supervisor's progress, None before a connect.
        plan: the plan the supervisor runs, or None.
        robot: the latest ``Backend.state()``, or None.
        log: the newest log lines, oldest first.
        armed: the backend accepts steps (False after STOP until the next connect).
        result: the run's outcome once it has ended (done, failed or stopped), with its
            failure category; None before.
        ready_move: the move to the ready pose the next run starts with (a robot standing
            elsewhere, ABB's home pose included), or None where none is needed.
        camera: the newest image of the backend's overhead camera, or None.
    """

    backend_kind: str | None
    connection: ConnectionState
    problem: str | None
    supervisor: SupervisorSnapshot | None
    plan: Plan | None
    robot: RobotState | None
    log: tuple[LogLine, ...]
    armed: bool
    result: RunResult | None = None
    ready_move: ReadyMove | None = None
    camera: OverheadImage | None = None


@dataclasses.dataclass(frozen=True, eq=False)
class BackendView:
    """What the connected backend's overhead camera saw when it connected: the image (RGB)
    and the camera that took it (its homography from the board)."""

    kind: str
    rgb: npt.NDArray[np.uint8]
    camera: Camera


def event_line(e: SupervisorEvent) -> tuple[Literal["info", "warn", "error"], str] | None:
    """The log line of a supervisor event (level, text), or None for one not logged."""
    if e.kind is EventKind.STEP_STARTED:
        return None
    where = (
        f"step {e.step_index}: "
        if e.step_index is not None and e.kind is not EventKind.FAILED
        else ""
    )
    if e.kind is EventKind.STEP_DONE:
        r = e.result
        if r is not None and r.ok:
            return "info", f"step {e.step_index} done in {r.duration_s:.2f} s"
        if r is not None and not r.stopped:
            return "error", f"step {e.step_index} failed: {r.failure}"
        return None
    level: Literal["info", "warn", "error"] = "info"
    if e.kind is EventKind.FAILED or (e.kind is EventKind.ITEM_CHECKED and e.routed is False):
        level = "error"
    elif e.kind is EventKind.STOPPED:
        level = "warn"
    text = e.reason or e.kind.value.replace("_", " ")
    if e.is_transition:
        text = f"{e.from_state.value} → {e.to_state.value}: {text}"
    return level, where + text
