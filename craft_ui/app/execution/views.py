"""What the execution panel shows: snapshots of the session (:class:`ExecutionView`), its
log lines (:func:`event_line` for the run's events), the backend's overhead view handed to
the GUI on connect, and their markdown (status, per-item progress, the log, a rehearsal's
per-item prediction)."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from craft_ui.board import Camera
from craft_ui.planner.plan import Plan
from craft_ui.robot.backend import RobotState
from craft_ui.robot.runner import RunResult
from craft_ui.robot.supervisor import (
    EventKind,
    SupervisorEvent,
    SupervisorSnapshot,
    SupervisorState,
)

if TYPE_CHECKING:
    from craft_ui.robot.real.camera import OverheadImage
    from craft_ui.robot.real.motion import ReadyMove

    from .rehearsal import RehearsalOutcome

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


# -- the panel's markdown ---------------------------------------------------------------


def item_fixtures(plan: Plan) -> dict[int, int]:
    """The fixture of each route item the plan's steps work on (items count from 1)."""
    fixtures: dict[int, int] = {}
    for s in plan.steps:
        fixtures.setdefault(s.item, s.fixture)
    return fixtures


def item_at(plan: Plan, step: int) -> int | None:
    """The route item the plan's step ``step`` works on (None: past the last step)."""
    return plan.steps[step].item if step < len(plan.steps) else None


def fixture_status_md(view: ExecutionView) -> str:
    """Per route item: fixture and status (routed, not routed, working, pending, unchecked)."""
    sup, plan = view.supervisor, view.plan
    if sup is None or plan is None:
        return "No run yet."
    fixtures = item_fixtures(plan)
    current_item = item_at(plan, sup.next_step)
    done_items = {s.item for s in plan.steps[: sup.next_step] if s.completes_item}
    rows = ["| item | fixture | status |", "|---|---|---|"]
    for k, routed in enumerate(sup.item_routed, start=1):
        if routed is True:
            status = "✓ routed"
        elif routed is False:
            status = "✗ NOT routed"
        elif k in done_items:
            status = "done, not checked (the backend cannot see the cable)"
        elif k == current_item and sup.state in (SupervisorState.RUNNING, SupervisorState.STEPPING):
            status = "▶ working"
        else:
            status = "· pending"
        rows.append(f"| {k} | F{fixtures.get(k, '?')} | {status} |")
    return "\n".join(rows)


def prediction_md(outcome: RehearsalOutcome) -> str:
    """Per route item: what the rehearsal predicts (routed, fails here, not reached)."""
    plan, r = outcome.plan, outcome.result
    fixtures = item_fixtures(plan)
    failing = item_at(plan, r.steps_done) if r.failure is not None else None
    rows = ["| item | fixture | predicted |", "|---|---|---|"]
    for k, routed in enumerate(r.routed, start=1):
        if routed is True:
            status = "✓ routed"
        elif failing is not None and k == failing:
            status = "✗ fails here"
        elif failing is not None and k > failing:
            status = "· not reached"
        else:
            status = "✗ not routed"
        rows.append(f"| {k} | F{fixtures.get(k, '?')} | {status} |")
    return "\n".join(rows)


def status_md(view: ExecutionView) -> str:
    """The headline: connection, supervisor state, step counter, elapsed and robot time."""
    kind = view.backend_kind or "no backend"
    if view.connection == "connecting":
        head = f"**{kind}**: connecting…"
    elif view.connection == "failed":
        head = f"**{kind}**: not connected: {view.problem}"
    elif view.connection == "disconnected":
        head = "**Not connected.** Choose a backend and press **Connect**."
    else:
        head = f"**{kind}**: connected" + (
            "" if view.armed else " · **STOPPED** (press Connect to re-arm)"
        )
    sup = view.supervisor
    if sup is None:
        return head
    robot_time = view.robot.time_s if view.robot is not None else 0.0
    clock = "simulated" if view.backend_kind == "sim" else "robot"
    checked = any(r is not None for r in sup.item_routed)
    completion = (
        f"completion {100 * sup.completion_ratio:.0f} %"
        if checked or view.backend_kind == "sim"
        else "completion not checked (no view of the cable)"
    )
    lines = [
        head,
        f"State **{sup.state.value}** · step {min(sup.next_step, sup.n_steps)} / {sup.n_steps} done",
        f"elapsed {sup.elapsed_s:.1f} s · {clock} time in steps {sup.robot_time_s:.1f} s "
        f"({clock} clock {robot_time:.1f} s) · {completion}",
    ]
    if sup.reason and sup.state in (SupervisorState.FAILED, SupervisorState.STOPPED):
        result = view.result
        # A STOP needs no category; a failure is named as the benchmark counts it.
        kind = (
            f" ({result.failure_category.label})"
            if result is not None
            and result.failure_category is not None
            and sup.state is SupervisorState.FAILED
            else ""
        )
        lines.append(f"**{sup.state.value}**{kind}: {sup.reason}")
        if result is not None and result.fault is not None:
            lines.append(f"**controller fault**: {result.fault}")
    return "\n\n".join(lines)


def log_md(view: ExecutionView, lines: int = 12) -> str:
    """The newest log lines, newest first."""
    marks = {"info": "", "warn": "**warning** ", "error": "**error** "}
    shown = view.log[-lines:][::-1]  # newest first: the latest line is the one wanted
    if not shown:
        return "Log is empty."
    return "\n".join(f"`{ln.time_s:7.1f} s` {marks[ln.level]}{ln.text}  " for ln in shown)
