"""The execution session: a backend and its supervisor, driven off the GUI's threads.

:class:`ExecutionSession` is the logic, without viser: it owns the backend and the
:class:`~craft_ui.robot.supervisor.Supervisor`. Requests (connect, run, step…) go through a
:class:`~craft_ui.app.loop.SerialLoop` of their own, so a slow ``connect`` never blocks a
viser callback nor the GUI's loop; the supervisor's worker thread is the only one that
calls ``execute``. ``stop()`` does not queue: it calls the supervisor's STOP (and so
``Backend.stop``) on the caller's thread at once, whatever is queued or running.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import Literal

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Camera
from craft_ui.errors import CraftError
from craft_ui.planner.plan import Plan
from craft_ui.robot.backend import Backend, BackendError, Describes, Preflights, RobotState
from craft_ui.robot.supervisor import (
    EventKind,
    Supervisor,
    SupervisorEvent,
    SupervisorSnapshot,
    SupervisorState,
)

from ..loop import SerialLoop
from .wiring import (
    OverheadFactory,
    RefinerFactory,
    default_refiner,
    free_end_replanner,
    overhead_camera,
)

log = logging.getLogger(__name__)

BackendKind = Literal["sim", "real", "none"]
BACKEND_KINDS: tuple[BackendKind, ...] = ("sim", "real", "none")
ConnectionState = Literal["disconnected", "connecting", "connected", "failed"]
BackendFactory = Callable[[Board, str], Backend]
"""Builds a backend for a board; the string is the controller address (real backend)."""


def _make_sim(board: Board, _address: str) -> Backend:
    from craft_ui.robot.sim import SimBackend

    return SimBackend(board, seed=0, realtime=True)


def _make_real(board: Board, address: str) -> Backend:
    from craft_ui.robot.real import YuMiBackend, YuMiConfig

    return YuMiBackend(board, YuMiConfig.from_address(address))


DEFAULT_FACTORIES: Mapping[str, BackendFactory] = {"sim": _make_sim, "real": _make_real}
"""The backends the panel offers; each imports its package only when chosen."""


class ExecutionError(CraftError):
    """An execution request that cannot be carried out now (the message says why)."""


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
    """

    backend_kind: str | None
    connection: ConnectionState
    problem: str | None
    supervisor: SupervisorSnapshot | None
    plan: Plan | None
    robot: RobotState | None
    log: tuple[LogLine, ...]
    armed: bool


@dataclasses.dataclass(frozen=True, eq=False)
class BackendView:
    """What the connected backend's overhead camera saw when it connected: the image (RGB)
    and the camera that took it (its homography from the board)."""

    kind: str
    rgb: npt.NDArray[np.uint8]
    camera: Camera


def same_layout(a: Board, b: Board) -> bool:
    """Whether two boards put the same fixtures at the same places (their photos, cameras
    and saved routes aside): a backend connected for one can run plans made on the other."""
    return a.with_(image=None, camera=None, routes={}) == b.with_(
        image=None, camera=None, routes={}
    )


@dataclasses.dataclass(frozen=True)
class _Connect:
    kind: str
    board: Board
    address: str


@dataclasses.dataclass(frozen=True)
class _Disconnect:
    pass


@dataclasses.dataclass(frozen=True)
class _Go:
    mode: Literal["run", "step", "resume", "pause"]
    plan: Plan | None
    board: Board | None


_Intent = _Connect | _Disconnect | _Go


class ExecutionSession:
    """A backend and its supervisor, driven off the GUI's threads (see the module docstring).

    Args:
        factories: backend builders by kind.
        refiners: picks the supervisor's grasp refiner for each connected backend.
        poll_hz: how often the robot state is read while connected.
        log_lines: how many log lines are kept.
    """

    def __init__(
        self,
        factories: Mapping[str, BackendFactory] = DEFAULT_FACTORIES,
        *,
        refiners: RefinerFactory = default_refiner,
        overheads: OverheadFactory = overhead_camera,
        poll_hz: float = 20.0,
        log_lines: int = 200,
    ) -> None:
        self.factories = dict(factories)
        self.refiners = refiners
        self.overheads = overheads
        self.poll_s = 1.0 / poll_hz
        self._t0 = time.monotonic()
        self._lock = threading.Lock()
        self._log: deque[LogLine] = deque(maxlen=log_lines)
        self._queue: SerialLoop[_Intent] = SerialLoop("execution", self._run_batch)
        self._backend: Backend | None = None
        self._board: Board | None = None
        self._kind: str | None = None
        self._supervisor: Supervisor | None = None
        self._connection: ConnectionState = "disconnected"
        self._problem: str | None = None
        self._robot: RobotState | None = None
        self._armed = False
        # STOPs so far: a connect that sees the count change while it ran stops at once.
        self._stops = 0
        self._closing = threading.Event()
        self._listeners: list[Callable[[LogLine], None]] = []
        self._view_listeners: list[Callable[[BackendView], None]] = []
        self._queue.start()
        self._poller = threading.Thread(target=self._poll, name="execution-state", daemon=True)
        self._poller.start()

    # -- intents (any thread) ---------------------------------------------------------

    def connect(self, kind: str, board: Board, address: str = "127.0.0.1") -> None:
        """Connect a backend of ``kind`` for ``board`` (replacing the current one)."""
        self._queue.put(_Connect(kind, board, address))

    def disconnect(self) -> None:
        self._queue.put(_Disconnect())

    def run(self, plan: Plan | None, board: Board) -> None:
        """Run ``plan`` from its start (or go on with the loaded one where it paused)."""
        self._queue.put(_Go("run", plan, board))

    def step(self, plan: Plan | None, board: Board) -> None:
        """Send one step of ``plan`` (the first, or the next one of a paused run)."""
        self._queue.put(_Go("step", plan, board))

    def resume(self) -> None:
        self._queue.put(_Go("resume", None, None))

    def pause(self) -> None:
        self._queue.put(_Go("pause", None, None))

    def stop(self, reason: str = "STOP pressed") -> None:
        """STOP now, on this thread: nothing is sent to the robot after this returns."""
        with self._lock:
            sup, backend = self._supervisor, self._backend
            self._armed = False
            self._stops += 1
        if sup is not None:
            sup.stop(reason)
        elif backend is not None:
            backend.stop()
        self._add_log("warn", f"STOP: {reason}")

    def subscribe_log(self, fn: Callable[[LogLine], None]) -> None:
        """Call ``fn`` with every new log line (on the thread that logged it)."""
        self._listeners.append(fn)

    def subscribe_view(self, fn: Callable[[BackendView], None]) -> None:
        """Call ``fn`` with the backend's overhead view each time one connects (on the
        session's thread), where the backend has a camera."""
        self._view_listeners.append(fn)

    def wait_idle(self, timeout_s: float = 30.0) -> None:
        """Block until every intent queued so far has been applied (tests)."""
        self._queue.wait_idle(timeout_s, "the execution session")

    def close(self) -> None:
        """STOP, close the backend and end the session's threads."""
        if self._supervisor is not None and self._supervisor.state in (
            SupervisorState.RUNNING,
            SupervisorState.STEPPING,
        ):
            self.stop("the GUI is closing")
        self._closing.set()
        self._queue.close(join_s=10.0)
        self._poller.join(timeout=2.0)
        self._teardown()

    # -- observation ------------------------------------------------------------------

    def view(self) -> ExecutionView:
        with self._lock:
            sup = self._supervisor
            return ExecutionView(
                backend_kind=self._kind,
                connection=self._connection,
                problem=self._problem,
                supervisor=sup.snapshot() if sup is not None else None,
                plan=sup.plan if sup is not None else None,
                robot=self._robot,
                log=tuple(self._log),
                armed=self._armed,
            )

    @property
    def backend(self) -> Backend | None:
        return self._backend

    @property
    def supervisor(self) -> Supervisor | None:
        return self._supervisor

    # -- the session's thread ---------------------------------------------------------

    def _add_log(self, level: Literal["info", "warn", "error"], text: str) -> None:
        line = LogLine(time.monotonic() - self._t0, level, " ".join(text.split()))
        with self._lock:
            self._log.append(line)
        for fn in list(self._listeners):
            try:
                fn(line)
            except Exception:
                log.exception("execution log listener failed")

    def _run_batch(self, intents: Sequence[_Intent]) -> None:
        for intent in intents:
            if self._closing.is_set():
                return  # closing: what is still queued is dropped
            try:
                self._apply(intent)
            except (CraftError, BackendError) as err:
                with self._lock:
                    self._problem = str(err)
                self._add_log("error", str(err))
            except Exception as err:
                log.exception("execution request %r failed", intent)
                self._add_log("error", f"internal error: {err!r} (see the server log)")

    def _apply(self, intent: _Intent) -> None:
        match intent:
            case _Connect(kind=kind, board=board, address=address):
                self._do_connect(kind, board, address)
            case _Disconnect():
                self._teardown()
                self._add_log("info", "disconnected")
            case _Go(mode="pause"):
                self._require_supervisor().pause()
            case _Go(mode="resume"):
                self._require_armed()
                self._require_supervisor().resume()
            case _Go(mode=mode, plan=plan, board=board):
                self._do_go(mode, plan, board)

    def _do_connect(self, kind: str, board: Board, address: str) -> None:
        self._teardown()
        if kind == "none":
            self._add_log("info", "no backend: plan preview only")
            return
        factory = self.factories.get(kind)
        if factory is None:
            raise ExecutionError(
                f"unknown backend {kind!r}; choose one of {', '.join(sorted(self.factories))}"
            )
        with self._lock:
            self._connection, self._kind, self._problem = "connecting", kind, None
        where = f" at {address}" if kind == "real" else ""
        self._add_log("info", f"connecting the {kind} backend{where}…")
        with self._lock:
            stops_before = self._stops
        try:
            backend = factory(board, address)
            backend.connect()
        except (CraftError, BackendError) as err:
            with self._lock:
                self._connection, self._problem = "failed", str(err)
            raise ExecutionError(f"{kind} backend not connected: {err}") from None
        sup = Supervisor(
            backend,
            board,
            refine_grasp=self.refiners(kind, backend, board),
            replan=free_end_replanner(backend, board),
        )
        sup.subscribe(self._on_event)
        with self._lock:
            self._backend, self._board, self._supervisor = backend, board, sup
            stopped_meanwhile = self._stops != stops_before
            self._connection, self._armed = "connected", not stopped_meanwhile
        if stopped_meanwhile:
            # STOP was pressed while connecting: it still counts.
            sup.stop("STOP pressed while connecting")
            self._add_log("warn", "STOP came while connecting: the robot stays stopped")
        detail = f" ({backend.describe()})" if isinstance(backend, Describes) else ""
        self._add_log("info", f"connected: {backend.name} backend{detail}")
        self._look(kind, backend)

    def _look(self, kind: str, backend: Backend) -> None:
        """Hand the backend's overhead view to the listeners: the simulator's cable lies
        where the simulator settled it, not where the board's photo shows a cable, so the
        GUI must see, trace and plan from this view for the run to find the cable."""
        capture = self.overheads(kind, backend)
        if capture is None or not self._view_listeners:
            return
        try:
            rgb, camera = capture()
        except (CraftError, BackendError) as err:
            self._add_log(
                "warn",
                f"no overhead view from the {kind} backend ({err}): the plan stays made from "
                "the photo, whose cable may not lie where the backend's does",
            )
            return
        view = BackendView(kind, rgb, camera)
        for fn in list(self._view_listeners):
            try:
                fn(view)
            except Exception:
                log.exception("backend view listener failed")

    def _do_go(self, mode: str, plan: Plan | None, board: Board | None) -> None:
        sup = self._require_supervisor()
        self._require_armed()
        if board is not None and (self._board is None or not same_layout(board, self._board)):
            raise ExecutionError("the board changed since connecting: connect again to use it")
        state = sup.state
        fresh = state in (
            SupervisorState.IDLE,
            SupervisorState.DONE,
            SupervisorState.FAILED,
            SupervisorState.STOPPED,
        )
        if plan is None and (fresh or sup.plan is None):
            raise ExecutionError("no plan to run: press Plan in the Route & plan tab first")
        if plan is not None and (fresh or sup.plan is not plan):
            if state in (SupervisorState.RUNNING, SupervisorState.STEPPING):
                raise ExecutionError("a run is in progress: pause or STOP it first")
            if state is SupervisorState.PAUSED:
                # The robot is mid-route: starting another plan from its first step would
                # move from wherever the cable now is. Make that a deliberate choice.
                raise ExecutionError(
                    "the plan changed during the paused run: press Resume to finish the old "
                    "plan, or STOP and Connect to start the new one"
                )
            sup.load_plan(plan)
        self._preflight(sup)
        self._require_armed()  # a STOP may have come during the preflight
        if mode == "run":
            if sup.state is SupervisorState.PAUSED:
                sup.resume()
            else:
                sup.run()
        else:
            sup.step()

    def _preflight(self, sup: Supervisor) -> None:
        """Where the backend can plan every remaining step without moving (the real robot's
        IK), do so before the first motion, so an unreachable step stops the run before it
        starts rather than halfway through the route."""
        backend = self._backend
        if not isinstance(backend, Preflights) or sup.state is not SupervisorState.PLANNED:
            return
        remaining = sup.steps[sup.snapshot().next_step :]
        self._add_log("info", f"preflight: planning the joint paths of {len(remaining)} steps…")
        reason = backend.preflight(remaining)
        if reason is not None:
            raise ExecutionError(f"preflight: {reason}; nothing was sent")
        self._add_log("info", "preflight: every step is reachable")

    def _require_supervisor(self) -> Supervisor:
        if self._supervisor is None:
            raise ExecutionError("no robot connected: choose a backend and press Connect")
        return self._supervisor

    def _require_armed(self) -> None:
        if not self._armed:
            raise ExecutionError("STOP was pressed: press Connect to re-arm the robot")

    def _on_event(self, e: SupervisorEvent) -> None:
        if e.kind is EventKind.STEP_STARTED:
            return
        where = (
            f"step {e.step_index}: "
            if e.step_index is not None and e.kind is not EventKind.FAILED
            else ""
        )
        if e.kind is EventKind.STEP_DONE:
            r = e.result
            if r is not None and r.ok:
                self._add_log("info", f"step {e.step_index} done in {r.duration_s:.2f} s")
            elif r is not None and not r.stopped:
                self._add_log("error", f"step {e.step_index} failed: {r.failure}")
            return
        level: Literal["info", "warn", "error"] = "info"
        if e.kind is EventKind.FAILED or (e.kind is EventKind.ITEM_CHECKED and e.routed is False):
            level = "error"
        elif e.kind is EventKind.STOPPED:
            level = "warn"
        text = e.reason or e.kind.value.replace("_", " ")
        if e.is_transition:
            text = f"{e.from_state.value} → {e.to_state.value}: {text}"
        self._add_log(level, where + text)

    def _teardown(self) -> None:
        with self._lock:
            sup, backend = self._supervisor, self._backend
            self._supervisor, self._backend, self._board = None, None, None
            self._connection, self._kind, self._robot, self._armed = (
                "disconnected",
                None,
                None,
                False,
            )
        if sup is not None:
            if sup.state in (SupervisorState.RUNNING, SupervisorState.STEPPING):
                sup.stop("disconnecting")
            sup.close()
        if backend is not None:
            try:
                backend.close()
            except (CraftError, BackendError) as err:
                self._add_log("warn", f"on close: {err}")

    def _poll(self) -> None:
        while not self._closing.is_set():
            backend = self._backend
            if backend is not None and self._connection == "connected":
                try:
                    st = backend.state()
                except (CraftError, BackendError):
                    st = None
                with self._lock:
                    if self._backend is backend:
                        self._robot = st
            self._closing.wait(self.poll_s)


# ---------------------------------------------------------------------------------------
