"""The execution session: a backend and the run on it, driven off the GUI's threads.

:class:`ExecutionSession` is the logic, without viser: it owns the backend and, per run,
the one :class:`~craft_ui.robot.runner.Runner` that ``craft-ui run`` uses too (the
supervisor with the backend's perception, the move to the ready pose and the preflight
from there, the result with its failure category). Requests (connect, run, step…) go
through a :class:`~craft_ui.app.loop.SerialLoop` of their own, so a slow ``connect`` never
blocks a viser callback nor the GUI's loop; the supervisor's worker thread is the only one
that calls ``execute``. ``stop()`` does not queue: it calls the run's STOP (and so
``Backend.stop``, of a backend still connecting too) on the caller's thread at once,
whatever is queued or running.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Literal

from craft_ui.board import Board
from craft_ui.errors import CraftError
from craft_ui.planner.plan import Plan
from craft_ui.robot.backend import Backend, BackendError, Describes, RobotState
from craft_ui.robot.runner import MovesToReady, Perception, RunError, Runner
from craft_ui.robot.supervisor import (
    Supervisor,
    SupervisorEvent,
    SupervisorState,
)

from ..loop import SerialLoop
from .connected import close_backend, hand_over_view, offer_ready_move, poll_state
from .intents import Connect, Disconnect, Go, Intent
from .views import BackendView, ConnectionState, ExecutionView, LogLine, event_line
from .wiring import DEFAULT_FACTORIES, BackendFactory, PerceptionFactory, backend_perception

if TYPE_CHECKING:
    from craft_ui.robot.real.camera import OverheadImage
    from craft_ui.robot.real.motion import ReadyMove


log = logging.getLogger(__name__)


class ExecutionError(CraftError):
    """An execution request that cannot be carried out now (the message says why)."""


def same_layout(a: Board, b: Board) -> bool:
    """Whether two boards put the same fixtures at the same places (their photos, cameras
    and saved routes aside): a backend connected for one can run plans made on the other."""
    return a.with_(image=None, camera=None, routes={}) == b.with_(
        image=None, camera=None, routes={}
    )


_ACTIVE = frozenset({SupervisorState.RUNNING, SupervisorState.STEPPING})
_ENDED = frozenset({SupervisorState.DONE, SupervisorState.FAILED, SupervisorState.STOPPED})


class ExecutionSession:
    """A backend and the run on it, driven off the GUI's threads (see the module docstring).

    Args:
        factories: backend builders by kind.
        perceptions: what a connected backend's runs can see (its camera, or none).
        poll_hz: how often the robot state is read while connected.
        camera_hz: how often a live overhead camera is read for display.
        log_lines: how many log lines are kept.
    """

    def __init__(
        self,
        factories: Mapping[str, BackendFactory] = DEFAULT_FACTORIES,
        *,
        perceptions: PerceptionFactory = backend_perception,
        poll_hz: float = 20.0,
        camera_hz: float = 2.0,
        log_lines: int = 200,
    ) -> None:
        self.factories = dict(factories)
        self.perceptions = perceptions
        self.poll_s = 1.0 / poll_hz
        self.camera_s = 1.0 / camera_hz
        self._t0 = time.monotonic()
        self._lock = threading.Lock()
        self._log: deque[LogLine] = deque(maxlen=log_lines)
        self._queue: SerialLoop[Intent] = SerialLoop("execution", self._run_batch)
        self._backend: Backend | None = None
        self._connecting: Backend | None = None
        self._board: Board | None = None
        self._kind: str | None = None
        self._perception = Perception()
        self._runner: Runner | None = None
        self._ready: ReadyMove | None = None
        self._connection: ConnectionState = "disconnected"
        self._problem: str | None = None
        self._robot: RobotState | None = None
        self._camera: OverheadImage | None = None
        self._armed = False
        # STOPs so far: a connect that sees the count change while it ran stops at once.
        self._stops = 0
        self._closing = threading.Event()
        self._listeners: list[Callable[[LogLine], None]] = []
        self._view_listeners: list[Callable[[BackendView], None]] = []
        self._queue.start()
        self._poller = threading.Thread(
            target=poll_state,
            args=(self._closing, self.poll_s, self.camera_s, self._connected, self._publish),
            name="execution-state",
            daemon=True,
        )
        self._poller.start()

    # -- intents (any thread) ---------------------------------------------------------

    def connect(self, kind: str, board: Board, address: str = "127.0.0.1") -> None:
        """Connect a backend of ``kind`` for ``board`` (replacing the current one)."""
        self._queue.put(Connect(kind, board, address))

    def disconnect(self) -> None:
        self._queue.put(Disconnect())

    def run(self, plan: Plan | None, board: Board) -> None:
        """Run ``plan`` from its start (or go on with the loaded one where it paused)."""
        self._queue.put(Go("run", plan, board))

    def step(self, plan: Plan | None, board: Board) -> None:
        """Send one step of ``plan`` (the first, or the next one of a paused run)."""
        self._queue.put(Go("step", plan, board))

    def resume(self) -> None:
        self._queue.put(Go("resume", None, None))

    def pause(self) -> None:
        self._queue.put(Go("pause", None, None))

    def stop(self, reason: str = "STOP pressed") -> None:
        """STOP now, on this thread: nothing is sent to the robot after this returns.

        A connect under way is given up at once (the panel shows it so before the backend
        has finished giving up): the backend is stopped, and closed when its connect ends.
        """
        with self._lock:
            runner, backend, connecting = self._runner, self._backend, self._connecting
            self._armed = False
            self._stops += 1
            if self._connection == "connecting":
                self._connection = "failed"
                self._problem = "STOP was pressed while connecting: press Connect to try again"
        if runner is not None:
            runner.stop(reason)
        elif backend is not None:
            backend.stop()
        if connecting is not None:
            connecting.stop()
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
        sup = self.supervisor
        if sup is not None and sup.state in _ACTIVE:
            self.stop("the GUI is closing")
        self._closing.set()
        self._queue.close(join_s=10.0)
        self._poller.join(timeout=2.0)
        self._teardown()

    # -- observation ------------------------------------------------------------------

    def view(self) -> ExecutionView:
        with self._lock:
            runner = self._runner
            sup = runner.supervisor if runner is not None else None
            snap = sup.snapshot() if sup is not None else None
            result = (
                runner.result() if runner is not None and snap and snap.state in _ENDED else None
            )
            return ExecutionView(
                backend_kind=self._kind,
                connection=self._connection,
                problem=self._problem,
                supervisor=snap,
                plan=sup.plan if sup is not None else None,
                robot=self._robot,
                log=tuple(self._log),
                armed=self._armed,
                result=result,
                ready_move=self._ready,
                camera=self._camera,
            )

    @property
    def backend(self) -> Backend | None:
        return self._backend

    @property
    def runner(self) -> Runner | None:
        """The current (or last) run, None before the first one since connecting."""
        return self._runner

    @property
    def supervisor(self) -> Supervisor | None:
        runner = self._runner
        return runner.supervisor if runner is not None else None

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

    def _run_batch(self, intents: Sequence[Intent]) -> None:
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

    def _apply(self, intent: Intent) -> None:
        match intent:
            case Connect(kind=kind, board=board, address=address):
                self._do_connect(kind, board, address)
            case Disconnect():
                self._teardown()
                self._add_log("info", "disconnected")
            case Go(mode="pause"):
                self._require_supervisor().pause()
            case Go(mode="resume"):
                self._require_armed()
                self._require_supervisor().resume()
            case Go(mode=mode, plan=plan, board=board):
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
            stops_before = self._stops
        where = f" at {address}" if kind == "real" else ""
        self._add_log("info", f"connecting the {kind} backend{where}…")
        try:
            backend = factory(board, address)
        except (CraftError, BackendError) as err:
            with self._lock:
                self._connection, self._problem = "failed", str(err)
            raise ExecutionError(f"{kind} backend not connected: {err}") from None
        with self._lock:
            self._connecting = backend
        try:
            if self._stops == stops_before:
                backend.connect()
            # A backend may finish connecting just as the STOP comes: it still counts.
            if self._stops != stops_before:
                raise ExecutionError("STOP was pressed while connecting: not connected")
        except (CraftError, BackendError) as err:
            stopped = self._stops != stops_before
            with self._lock:
                self._connecting = None
                self._connection = "failed"
                self._problem = (
                    "STOP was pressed while connecting: press Connect to try again"
                    if stopped
                    else f"{kind} backend not connected: {err}"
                )
            if not stopped:
                close_backend(backend, self._add_log)
                raise ExecutionError(f"{kind} backend not connected: {err}") from None
            # Closing logs RWS out, and a controller that hangs would hold the session for
            # its timeout: the operator gets control back now, the close follows.
            threading.Thread(
                target=close_backend,
                args=(backend, self._add_log),
                name="close-stopped",
                daemon=True,
            ).start()
            self._add_log("warn", "STOP came while connecting: not connected; press Connect again")
            return
        perception = self.perceptions(kind, backend)
        with self._lock:
            self._connecting = None
            # Checked under the lock STOP takes: one that came after the check above is
            # not undone by arming here.
            stopped = self._stops != stops_before
            self._backend, self._board, self._perception = backend, board, perception
            self._connection, self._armed = "connected", not stopped
        if stopped:
            backend.stop()
            self._add_log("warn", "STOP came as the connect ended: press Connect to re-arm")
        detail = f" ({backend.describe()})" if isinstance(backend, Describes) else ""
        self._add_log("info", f"connected: {backend.name} backend{detail}")
        ready = offer_ready_move(backend, self._add_log)
        with self._lock:
            self._ready = ready
        hand_over_view(kind, perception, self._view_listeners, self._add_log)

    def _do_go(self, mode: str, plan: Plan | None, board: Board | None) -> None:
        backend = self._require_backend()
        self._require_armed()
        if board is not None and (self._board is None or not same_layout(board, self._board)):
            raise ExecutionError("the board changed since connecting: connect again to use it")
        runner = self._runner
        sup = runner.supervisor if runner is not None else None
        state = sup.state if sup is not None else SupervisorState.IDLE
        if state in _ACTIVE:
            raise ExecutionError("a run is in progress: pause or STOP it first")
        if state is SupervisorState.PAUSED:
            assert sup is not None
            if plan is not None and sup.plan is not plan:
                # The robot is mid-route: starting another plan from its first step would
                # move from wherever the cable now is. Make that a deliberate choice.
                raise ExecutionError(
                    "the plan changed during the paused run: press Resume to finish the old "
                    "plan, or STOP and Connect to start the new one"
                )
            if mode == "run":
                sup.resume()
            else:
                sup.step()
            return
        if plan is None:
            raise ExecutionError("no plan to run: press Plan in the Route & plan tab first")
        runner = self._new_runner(backend)
        self._prepare(runner, plan)
        self._require_armed()  # a STOP may have come during the preparation
        if mode == "run":
            runner.supervisor.run()
        else:
            runner.supervisor.step()

    def _new_runner(self, backend: Backend) -> Runner:
        """A fresh run: the runner's progress and routed items start from nothing."""
        assert self._board is not None
        runner = Runner(self._board, backend, perception=self._perception)
        runner.subscribe(self._on_event)
        with self._lock:
            old, self._runner = self._runner, runner
        if old is not None:
            old.close()
        return runner

    def _prepare(self, runner: Runner, plan: Plan) -> None:
        """The runner's preparation: the move to the ready pose and every step's joint path
        from there checked before anything moves, then the move."""
        backend = runner.backend
        n = len(plan.steps)
        if isinstance(backend, MovesToReady):
            self._add_log(
                "info", f"preflight: planning the joint paths of {n} steps from the ready pose…"
            )
        try:
            runner.prepare(plan)
        except RunError as err:
            raise ExecutionError(str(err)) from None
        if isinstance(backend, MovesToReady):
            with self._lock:
                self._ready = None
            ready_s = runner.result().ready_s
            moved = f"; both arms moved to the ready pose in {ready_s:.1f} s" if ready_s else ""
            self._add_log("info", f"preflight: every step is reachable{moved}")

    def _require_backend(self) -> Backend:
        if self._backend is None:
            raise ExecutionError("no robot connected: choose a backend and press Connect")
        return self._backend

    def _require_supervisor(self) -> Supervisor:
        sup = self.supervisor
        if sup is None:
            self._require_backend()
            raise ExecutionError("no run yet: press Run or Step first")
        return sup

    def _require_armed(self) -> None:
        if not self._armed:
            raise ExecutionError("STOP was pressed: press Connect to re-arm the robot")

    def _on_event(self, e: SupervisorEvent) -> None:
        line = event_line(e)
        if line is not None:
            self._add_log(*line)

    def _teardown(self) -> None:
        with self._lock:
            runner, backend = self._runner, self._backend
            self._runner, self._backend, self._board = None, None, None
            self._perception, self._ready, self._camera = Perception(), None, None
            self._connection, self._kind, self._robot, self._armed = (
                "disconnected",
                None,
                None,
                False,
            )
        if runner is not None:
            if runner.supervisor.state in _ACTIVE:
                runner.stop("disconnecting")
            runner.close()
        if backend is not None:
            close_backend(backend, self._add_log)

    def _connected(self) -> Backend | None:
        """The backend whose state is shown: the one connected, none while connecting."""
        backend = self._backend
        return backend if backend is not None and self._connection == "connected" else None

    def _publish(
        self, backend: Backend, st: RobotState | None, image: OverheadImage | None
    ) -> None:
        with self._lock:
            if self._backend is backend:
                self._robot = st
                if image is not None:
                    self._camera = image
