"""The execution panel: choose a backend, connect, step / run / pause / resume, STOP; live progress.

Layers, as in the rest of the GUI:

- :class:`ExecutionSession` is the logic, without viser: it owns the backend and the
  :class:`~craft_ui.robot.supervisor.Supervisor`. Intents (connect, run, step…) go through a
  queue to the session's own thread, so a slow ``connect`` never blocks a viser callback;
  the supervisor's worker thread is the only one that calls ``execute``. ``stop()`` does
  not queue: it calls the supervisor's STOP (and so ``Backend.stop``) on the caller's
  thread at once, whatever is queued or running.
- :class:`ExecutionPanel` builds the widgets in the app's "Execution" tab (the extension
  point of :mod:`craft_ui.app.app`), turns clicks into session intents, and a refresh
  thread draws :meth:`ExecutionSession.view` snapshots at ``refresh_hz`` (10 Hz or more):
  the widgets, and under ``/execution`` the live robot, the cable and a status marker per
  route item.

STOP is a big red button, always enabled, and the Escape key (a viser command hotkey) in
every browser. Only the browser that holds control may connect or move the robot; anyone
may STOP.
"""

from __future__ import annotations

import argparse
import atexit
import dataclasses
import itertools
import logging
import queue
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Camera
from craft_ui.errors import CraftError
from craft_ui.planner.plan import ARMS, Plan, Pose, Step
from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.backend import (
    Backend,
    BackendError,
    Describes,
    Preflights,
    RobotState,
    SeesSettledCable,
)
from craft_ui.robot.supervisor import (
    EventKind,
    GraspRefiner,
    Replanner,
    Supervisor,
    SupervisorEvent,
    SupervisorSnapshot,
    SupervisorState,
)

if TYPE_CHECKING:
    from .app import OperatorApp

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

RefinerFactory = Callable[[str, Backend, Board], "GraspRefiner | None"]
"""The grasp refiner for a connected backend (kind, backend, board), or None."""

ImageCapture = Callable[[], tuple[npt.NDArray[np.uint8], Camera]]
"""A fresh overhead image of the board and the camera that took it."""


def overhead_grasp_refiner(board: Board, capture: ImageCapture) -> GraspRefiner:
    """The paper's run-time follower grasp: perception on a fresh overhead image.

    The follower's grasp steps arrive at the plan's predicted grasp P̃_l; the image's cable
    nearest to it (threshold, BFS, RANSAC line; :func:`craft_ui.annotate.image_grasp_selector`)
    gives the grasp point and yaw, which every grasp step takes (heights unchanged).

    Raises (from the refiner): perception errors (no cable near P̃_l, bad image), which the
    supervisor reports before keeping the planned grasp.
    """

    def refine(steps: Sequence[Step]) -> Sequence[Step]:
        from craft_ui.annotate import image_grasp_selector
        from craft_ui.planner.grasp import GraspPoint, pose_yaw_of

        image, camera = capture()
        select = image_grasp_selector(image, camera, board=board)
        first = steps[0].pose
        g = select(np.array([first.x_m, first.y_m]))
        yaw = pose_yaw_of(GraspPoint(g.xy_m, g.yaw_rad))
        return [
            dataclasses.replace(s, pose=Pose(g.xy_m[0], g.xy_m[1], s.pose.z_m, yaw)) for s in steps
        ]

    return refine


def default_refiner(kind: str, backend: Backend, board: Board) -> GraspRefiner | None:
    """The simulator refines grasps from its own overhead render; the real robot has no
    camera interface in this project, so its follower grasps stay as planned."""
    if kind != "sim":
        return None

    def capture() -> tuple[npt.NDArray[np.uint8], Camera]:
        from craft_ui.robot.sim import render_overhead

        w, h = 1280, 720
        rgb, H = render_overhead(backend, w, h)
        rows = tuple(tuple(float(v) for v in row) for row in H)
        return rgb, Camera(H_pixel_from_board=rows, image_size_px=(w, h))  # type: ignore[arg-type]

    return overhead_grasp_refiner(board, capture)


def free_end_replanner(backend: Backend, board: Board) -> Replanner:
    """Plans a final connector's steps again from the cable as the backend sees it when the
    route reaches them (the simulator sees its cable; the real robot, without a camera
    interface in this project, sees none, and its plan runs as previewed)."""
    from craft_ui.planner import free_end_step, replan_free_end

    def replan(plan: Plan, index: int) -> Plan | None:
        if index != free_end_step(plan):
            return None
        # The simulator can wait for the cable to come to rest before it looks.
        if isinstance(backend, SeesSettledCable):
            cable = backend.settled_cable()
        else:
            cable = backend.state().cable_xyz_m
        if cable is None:
            return None
        return replan_free_end(board, plan, np.asarray(cable, dtype=np.float64)[:, :2])

    return replan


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


@dataclasses.dataclass(frozen=True)
class _Barrier:
    done: threading.Event


_Intent = _Connect | _Disconnect | _Go | _Barrier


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
        poll_hz: float = 20.0,
        log_lines: int = 200,
    ) -> None:
        self.factories = dict(factories)
        self.refiners = refiners
        self.poll_s = 1.0 / poll_hz
        self._t0 = time.monotonic()
        self._lock = threading.Lock()
        self._log: deque[LogLine] = deque(maxlen=log_lines)
        self._queue: queue.Queue[_Intent | None] = queue.Queue()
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
        self._thread = threading.Thread(target=self._loop, name="execution", daemon=True)
        self._thread.start()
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

    def wait_idle(self, timeout_s: float = 30.0) -> None:
        """Block until every intent queued so far has been applied (tests)."""
        done = threading.Event()
        self._queue.put(_Barrier(done))
        if not done.wait(timeout_s):
            raise TimeoutError("the execution session did not finish its queue in time")

    def close(self) -> None:
        """STOP, close the backend and end the session's threads."""
        if self._supervisor is not None and self._supervisor.state in (
            SupervisorState.RUNNING,
            SupervisorState.STEPPING,
        ):
            self.stop("the GUI is closing")
        self._closing.set()
        self._queue.put(None)
        self._thread.join(timeout=10.0)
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

    def _loop(self) -> None:
        while not self._closing.is_set():
            intent = self._queue.get()
            if intent is None:
                continue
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
            case _Barrier(done=done):
                done.set()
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

    def _do_go(self, mode: str, plan: Plan | None, board: Board | None) -> None:
        sup = self._require_supervisor()
        self._require_armed()
        if board is not None and board != self._board:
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
# Drawing


class LiveRobot:
    """The YuMi drawn from measured joints under ``/execution/robot``.

    Uses the simulator's model geometry (one mesh per geom, posed by MuJoCo's forward
    kinematics) when MuJoCo and the model are available; otherwise a stick figure through
    the joint origins from :mod:`craft_ui.robot.yumi_kinematics`.
    """

    def __init__(self, scene: Any, root: str = "/execution/robot") -> None:
        self.scene = scene
        self.root = root
        self._mj: Any = None
        self._handles: list[Any] = []
        self._qadr: dict[str, list[int]] = {}
        self._last_q: tuple[float, ...] | None = None
        self._visible = False
        try:
            self._build_mujoco()
        except Exception as err:  # no MuJoCo or no model: draw sticks
            log.info("live robot drawn as sticks: %s", err)
            self._mj = None

    def _build_mujoco(self) -> None:
        import mujoco as _mujoco

        from craft_ui.app.robot_model import geom_mesh
        from craft_ui.robot.sim import yumi

        mujoco: Any = _mujoco
        frag = yumi.yumi_mjcf()
        xml = (
            '<mujoco model="yumi_live"><compiler angle="radian"/>'
            f"<worldbody>{frag.worldbody}</worldbody></mujoco>"
        )
        model = mujoco.MjModel.from_xml_string(xml)
        data = mujoco.MjData(model)
        for arm in frag.arms:
            adr = []
            for k in range(7):
                jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, yumi.joint_name(arm, k))
                adr.append(int(model.jnt_qposadr[jid]) if jid >= 0 else -1)
            self._qadr[arm] = adr
        self._mj = (mujoco, model, data)
        for g in range(model.ngeom):
            mesh = geom_mesh(int(model.geom_type[g]), model.geom_size[g], mujoco)
            if mesh is None:
                self._handles.append(None)
                continue
            rgba = model.geom_rgba[g]
            self._handles.append(
                self.scene.add_mesh_simple(
                    f"{self.root}/g{g}",
                    np.asarray(mesh.vertices, np.float32),
                    np.asarray(mesh.faces, np.int32),
                    color=(int(rgba[0] * 255), int(rgba[1] * 255), int(rgba[2] * 255)),
                    flat_shading=False,
                    visible=False,
                )
            )

    def update(self, robot: RobotState | None) -> None:
        """Pose the robot at ``robot``'s joints; hide it when None."""
        if robot is None:
            if self._visible:
                self._set_visible(False)
            return
        q_all = tuple(v for arm in ARMS for v in robot.arms[arm].joints_rad)
        if q_all == self._last_q and self._visible:
            return
        self._last_q = q_all
        if self._mj is None:
            self._draw_sticks(robot)
        else:
            self._pose_mujoco(robot)
        if not self._visible:
            self._set_visible(True)

    def _set_visible(self, visible: bool) -> None:
        self._visible = visible
        for h in self._handles:
            if h is not None:
                h.visible = visible

    def _pose_mujoco(self, robot: RobotState) -> None:
        mujoco, model, data = self._mj
        for arm, adr in self._qadr.items():
            q = robot.arms[arm].joints_rad  # type: ignore[index]
            for a, v in zip(adr, q, strict=True):
                if a >= 0:
                    data.qpos[a] = v
        mujoco.mj_kinematics(model, data)
        quat = np.empty(4)
        for g, h in enumerate(self._handles):
            if h is None:
                continue
            mujoco.mju_mat2Quat(quat, data.geom_xmat[g])
            h.position = tuple(float(v) for v in data.geom_xpos[g])
            h.wxyz = tuple(float(v) for v in quat)

    def _draw_sticks(self, robot: RobotState) -> None:
        segments = []
        for arm in ARMS:
            frames = yk.joint_frames(arm, robot.arms[arm].joints_rad)
            pts = [f[:3, 3] for f in frames]
            segments.extend(np.stack([a, b]) for a, b in itertools.pairwise(pts))
        h = self.scene.add_line_segments(
            f"{self.root}/sticks",
            np.asarray(segments, np.float32),
            colors=(60, 60, 70),
            thickness=0.02,
        )
        self._handles = [h]


def _status_color(routed: bool | None, current: bool) -> tuple[int, int, int]:
    if routed is True:
        return (40, 170, 70)
    if routed is False:
        return (220, 40, 40)
    return (240, 170, 30) if current else (150, 150, 150)


def fixture_status_md(view: ExecutionView) -> str:
    """Per route item: fixture and status (routed, not routed, working, pending, unchecked)."""
    sup, plan = view.supervisor, view.plan
    if sup is None or plan is None:
        return "No run yet."
    fixtures: dict[int, int] = {}
    for s in plan.steps:
        fixtures.setdefault(s.item, s.fixture)
    current_item = plan.steps[sup.next_step].item if sup.next_step < len(plan.steps) else None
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
        lines.append(f"**{sup.state.value}**: {sup.reason}")
    return "\n\n".join(lines)


def log_md(view: ExecutionView, lines: int = 12) -> str:
    """The newest log lines, newest first."""
    marks = {"info": "", "warn": "**warning** ", "error": "**error** "}
    shown = view.log[-lines:][::-1]  # newest first: the latest line is the one wanted
    if not shown:
        return "Log is empty."
    return "\n".join(f"`{ln.time_s:7.1f} s` {marks[ln.level]}{ln.text}  " for ln in shown)


class ExecutionPanel:
    """The "Execution" tab of the operator GUI (see the module docstring).

    Args:
        app: the running GUI.
        backend_kind: the backend preselected in the dropdown.
        controller: the controller address preselected (real backend).
        factories: backend builders by kind.
        refresh_hz: redraw rate of the panel and the live robot.
        refiners: picks the grasp refiner for bimanual items per backend.
    """

    def __init__(
        self,
        app: OperatorApp,
        *,
        backend_kind: str = "sim",
        controller: str = "127.0.0.1",
        factories: Mapping[str, BackendFactory] = DEFAULT_FACTORIES,
        refresh_hz: float = 15.0,
        refiners: RefinerFactory = default_refiner,
    ) -> None:
        self.app = app
        self.session = ExecutionSession(factories, refiners=refiners)
        self.refresh_s = 1.0 / max(refresh_hz, 10.0)
        gui = app.server.gui
        kinds = [k for k in BACKEND_KINDS if k == "none" or k in factories]
        with app.extension_tab("Execution"):
            self.stop_button = gui.add_button(
                "STOP (Esc)",
                color="red",
                icon=None,
                hint="Halt the robot now; works from every browser",
            )
            self.status = gui.add_markdown("")
            self.progress = gui.add_progress_bar(0.0, color="blue")
            with gui.add_folder("Robot"):
                self.kind = gui.add_dropdown(
                    "Backend",
                    tuple(kinds),
                    initial_value=backend_kind if backend_kind in kinds else kinds[0],
                )
                self.address = gui.add_text(
                    "Controller", initial_value=controller, visible=backend_kind == "real"
                )
                self.connect_button = gui.add_button(
                    "Connect", color="green", hint="Connect (or, after STOP, re-arm) the backend"
                )
                self.disconnect_button = gui.add_button(
                    "Disconnect", hint="Stop any run and release the robot"
                )
            with gui.add_folder("Run"):
                self.step_button = gui.add_button("Step", hint="Send the next step, then pause")
                self.run_button = gui.add_button(
                    "Run", color="blue", hint="Send the plan's steps one after another"
                )
                self.pause_button = gui.add_button(
                    "Pause", hint="Pause after the current step (the arms hold still)"
                )
                self.resume_button = gui.add_button("Resume", hint="Go on with the paused run")
            with gui.add_folder("Fixtures"):
                self.fixtures = gui.add_markdown("No run yet.")
            with gui.add_folder("Log"):
                self.log = gui.add_markdown("Log is empty.")
        # Escape triggers STOP in every browser (viser command-palette hotkey).
        self.stop_command = gui.add_command(
            "STOP the robot", description="Halt the robot now", hotkey="escape"
        )
        self.stop_command.on_trigger(lambda _e: self.session.stop("STOP (Escape key)"))
        self.stop_button.on_click(
            lambda e: self.session.stop(f"STOP pressed in browser #{e.client_id}")
        )
        self.kind.on_update(lambda _e: setattr(self.address, "visible", self.kind.value == "real"))
        self.connect_button.on_click(self._guarded(self._connect))
        self.disconnect_button.on_click(self._guarded(lambda _c: self.session.disconnect()))
        self.step_button.on_click(
            self._guarded(lambda _c: self.session.step(app.state.plan, app.state.board))
        )
        self.run_button.on_click(
            self._guarded(lambda _c: self.session.run(app.state.plan, app.state.board))
        )
        self.pause_button.on_click(self._guarded(lambda _c: self.session.pause()))
        self.resume_button.on_click(self._guarded(lambda _c: self.session.resume()))
        self.session.subscribe_log(self._notify_errors)
        self.robot = LiveRobot(app.server.scene)
        self._status_nodes: dict[int, Any] = {}
        self._cable: Any = None
        self._last: dict[str, Any] = {}
        self._closing = threading.Event()
        self._thread = threading.Thread(
            target=self._refresh_loop, name="execution-draw", daemon=True
        )
        self._thread.start()

    # -- callbacks (viser's thread pool): check, forward, return ----------------------

    def _guarded(self, fn: Callable[[int | None], None]) -> Callable[[Any], None]:
        """Only the browser holding control (or anyone while nobody does) may drive."""

        def cb(event: Any) -> None:
            cid = getattr(event, "client_id", None)
            holder = self.app.state.controller
            if holder is not None and cid is not None and cid != holder:
                self.app.notify(
                    cid,
                    "Not yours to drive",
                    f"browser #{holder} holds control; STOP works for everyone",
                    "yellow",
                )
                return
            fn(cid)

        return cb

    def _connect(self, _client_id: int | None) -> None:
        self.session.connect(str(self.kind.value), self.app.state.board, str(self.address.value))

    def _notify_errors(self, line: LogLine) -> None:
        if line.level == "error":
            self.app.notify(None, "Execution", line.text, "red")

    # -- drawing ----------------------------------------------------------------------

    def _refresh_loop(self) -> None:
        while not self._closing.is_set():
            t = time.monotonic()
            try:
                self.draw(self.session.view())
            except Exception:
                log.exception("execution panel redraw failed")
            self._closing.wait(max(0.0, self.refresh_s - (time.monotonic() - t)))

    def _set(self, key: str, handle: Any, attr: str, value: Any) -> None:
        if self._last.get(key) != value:
            self._last[key] = value
            setattr(handle, attr, value)

    def draw(self, view: ExecutionView) -> None:
        """Mirror a view into the widgets and the scene (called by the refresh thread)."""
        sup = view.supervisor
        connected = view.connection == "connected"
        active = sup is not None and sup.state in (
            SupervisorState.RUNNING,
            SupervisorState.STEPPING,
        )
        self._set("status", self.status, "content", status_md(view))
        self._set("fixtures", self.fixtures, "content", fixture_status_md(view))
        self._set("log", self.log, "content", log_md(view))
        pct = (
            0.0
            if sup is None or sup.n_steps == 0
            else 100.0 * min(sup.next_step, sup.n_steps) / sup.n_steps
        )
        self._set("progress", self.progress, "value", round(pct, 1))
        self._set("progress_anim", self.progress, "animated", active)
        can_go = connected and view.armed and not active
        self._set("step", self.step_button, "disabled", not can_go)
        self._set("run", self.run_button, "disabled", not can_go)
        self._set(
            "pause",
            self.pause_button,
            "disabled",
            not (sup is not None and sup.state is SupervisorState.RUNNING),
        )
        self._set(
            "resume",
            self.resume_button,
            "disabled",
            not (view.armed and sup is not None and sup.state is SupervisorState.PAUSED),
        )
        self._set(
            "connect", self.connect_button, "disabled", view.connection == "connecting" or active
        )
        self._set("disconnect", self.disconnect_button, "disabled", view.connection != "connected")
        self._set("kind", self.kind, "disabled", connected)
        self._set("address", self.address, "disabled", connected)
        with self.app.server.atomic():
            self.robot.update(view.robot if connected else None)
            self._draw_home_robot(visible=not connected or view.robot is None)
            self._draw_cable(view)
            self._draw_item_status(view)

    def _draw_home_robot(self, *, visible: bool) -> None:
        if self._last.get("home_visible") == visible:
            return
        handle = self.app.server.scene.get_handle_by_name("/robot")
        if handle is not None:
            handle.visible = visible
            self._last["home_visible"] = visible

    def _draw_cable(self, view: ExecutionView) -> None:
        robot = view.robot
        board = self.app.state.board
        cable = robot.cable_xyz_m if robot is not None and view.connection == "connected" else None
        if cable is None:
            if self._cable is not None:
                self._cable.remove()
                self._cable = None
            return
        key = (cable.shape, float(cable.sum()))
        if self._last.get("cable") == key:
            return
        self._last["cable"] = key
        pts = board.placement.robot_from_board(cable)
        self._cable = self.app.server.scene.add_spline_catmull_rom(
            "/execution/cable", pts, color=(30, 90, 230), thickness=0.005
        )

    def _draw_item_status(self, view: ExecutionView) -> None:
        sup, plan = view.supervisor, view.plan
        board = self.app.state.board
        if sup is None or plan is None:
            for h in self._status_nodes.values():
                h.remove()
            self._status_nodes.clear()
            self._last.pop("item_status", None)
            return
        current = plan.steps[sup.next_step].item if sup.next_step < len(plan.steps) else None
        key = (id(plan), sup.item_routed, current)
        if self._last.get("item_status") == key:
            return
        self._last["item_status"] = key
        fixture_of: dict[int, int] = {}
        for s in plan.steps:
            fixture_of.setdefault(s.item, s.fixture)
        for k, routed in enumerate(sup.item_routed, start=1):
            fid = fixture_of.get(k)
            if fid is None or fid not in board.fixtures:
                continue
            x, y = board.xy_of(fid)
            h = board.geometry_of(fid).height_m
            xyz = board.placement.robot_from_board((float(x), float(y), h + 0.03))
            self._status_nodes[k] = self.app.server.scene.add_icosphere(
                f"/execution/status/item{k}",
                radius=0.008,
                color=_status_color(routed, k == current),
                position=np.asarray(xyz, dtype=float),
            )

    def close(self) -> None:
        """Stop redrawing, STOP a run in progress, close the backend (idempotent)."""
        if self._closing.is_set():
            return
        self._closing.set()
        self._thread.join(timeout=2.0)
        self.session.close()


def install_execution(
    app: OperatorApp,
    *,
    backend_kind: str = "sim",
    controller: str = "127.0.0.1",
    factories: Mapping[str, BackendFactory] = DEFAULT_FACTORIES,
    refiners: RefinerFactory = default_refiner,
) -> ExecutionPanel:
    """Add the execution panel to a running app (and close it with the app's server)."""
    panel = ExecutionPanel(
        app,
        backend_kind=backend_kind,
        controller=controller,
        factories=factories,
        refiners=refiners,
    )
    # The GUI has no shutdown hook for extensions; a real robot must not be left streaming.
    atexit.register(panel.close)
    return panel


def execution_extension(args: argparse.Namespace) -> Callable[[OperatorApp], None]:
    """The extension ``craft-ui serve --backend sim|real [--controller ADDR]`` installs."""
    kind = getattr(args, "backend", "sim")
    controller = getattr(args, "controller", "127.0.0.1")

    def install(app: OperatorApp) -> None:
        install_execution(app, backend_kind=kind, controller=controller)

    return install
