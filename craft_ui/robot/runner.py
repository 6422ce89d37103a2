"""The one runner: a plan executed through the supervisor on a backend, with its perception.

``craft-ui sim``, the bench's trials and ``craft-ui run --backend sim|real`` go through it
(:func:`run_route`: look, plan, run): the supervisor with the grasp refiner (the follower's
bimanual grasp from a fresh overhead image) and the free-end replanner (a final connector
planned again from the cable as it lies), the move to the ready pose and the preflight
before the first motion, and the result of the run as one frozen :class:`RunResult`, the
``craft-ui sim`` / ``craft-ui run`` JSON. The GUI's execution panel runs each plan through
a :class:`Runner` too (:meth:`Runner.prepare`, then the supervisor's run or step).

Perception is passed in as :class:`Perception` hooks, so the runner does not care whether
the image comes from the simulator's render or the real robot's overhead camera
(:func:`sim_perception`, :func:`camera_perception`, and the simulator's looks of
:mod:`craft_ui.robot.sim.harness`). A look that finds nothing to use fails the run for its
own reason (perception lost; :class:`~craft_ui.robot.supervisor.AbortRun`), except a
follower's grasp at a point the robot itself hid from the camera, which takes the cable in
view at another point of eq. 7's line or keeps the planned grasp
(:mod:`craft_ui.robot.follower_look`). Why a run failed is recorded where it happened (:class:`FailureFacts`: a look, a
step, a routed check, planning) and classified by :mod:`craft_ui.robot.failure`.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Camera
from craft_ui.errors import CraftError, PlanError
from craft_ui.planner.params import PlannerParams
from craft_ui.planner.plan import Arm, Plan, Step
from craft_ui.robot.backend import (
    Backend,
    BackendError,
    ExplainsChecks,
    Preflights,
)
from craft_ui.robot.failure import FailureFacts, FailureStage, classify_failure
from craft_ui.robot.follower_look import (
    HidesPoints,
    ImageCapture,
    follower_look,
    overhead_grasp_refiner,
)
from craft_ui.robot.run_result import RunResult, completion_ratio, run_failure_category
from craft_ui.robot.supervisor import (
    AbortRun,
    EventKind,
    Replanner,
    Supervisor,
    SupervisorEvent,
    SupervisorLimits,
    SupervisorState,
)

if TYPE_CHECKING:
    from craft_ui.robot.real.backend import ReadyResult
    from craft_ui.robot.real.camera import OverheadView
    from craft_ui.robot.real.motion import ReadyMove

log = logging.getLogger(__name__)

CableLook = Callable[[], npt.NDArray[np.float64]]
"""The cable as it lies now, board frame, (N, 2) or (N, 3), F0 first."""

_TERMINAL = frozenset({SupervisorState.DONE, SupervisorState.FAILED, SupervisorState.STOPPED})


class RunError(CraftError):
    """The run cannot start: the move to ready or the preflight refuses (nothing was sent)."""


@dataclasses.dataclass(frozen=True)
class Perception:
    """What the run can see.

    Attributes:
        capture: a fresh overhead image, for the follower's bimanual grasp; None: grasps
            stay as planned.
        cable: the cable as it lies now, for planning a final connector again; None: the
            plan runs as previewed.
        initial: the look before the initial grasps, the cable the route is planned on;
            None: ``cable``'s (and without either, the board's annotated cable).
        free_end_after_release: where the free end's look is wanted right before the leader
            lets go of the cable at the last fixture, take it right after instead: that arm
            then lies over the cable it has just routed, and the release is the same step in
            every plan of the free end (a camera's look; the simulator's cable is seen
            through the arm).
    """

    capture: ImageCapture | None = None
    cable: CableLook | None = None
    initial: CableLook | None = None
    free_end_after_release: bool = False


@runtime_checkable
class MovesToReady(Protocol):
    """A backend that brings its arms to the ready pose from wherever they stand."""

    def ready_move(self) -> ReadyMove:
        """The checked move, for a preview (raises a one-line error where it is unsafe)."""
        ...

    def move_to_ready(self, move: ReadyMove | None = None) -> ReadyResult: ...

    def preflight(
        self, steps: Sequence[Step], *, start_rad: Mapping[Arm, Sequence[float]] | None = None
    ) -> str | None:
        """As :meth:`Preflights.preflight`, from ``start_rad`` (the ready pose) if given."""
        ...


@runtime_checkable
class ReportsFault(Protocol):
    """A backend that can say whether the controller has faulted (a real robot)."""

    @property
    def fault(self) -> str | None: ...


def free_end_replanner(board: Board, cable: CableLook) -> Replanner:
    """Plans a final connector's steps again from the cable as it lies when the route
    reaches them (a look right before the step the plan marks)."""
    from craft_ui.planner import free_end_step, replan_free_end

    def replan(plan: Plan, index: int) -> Plan | None:
        if index != free_end_step(plan):
            return None
        xy = np.asarray(cable(), dtype=np.float64)[:, :2]
        return replan_free_end(board, plan, xy)

    return replan


def sim_perception(backend: Any) -> Perception:
    """The simulator's camera, as a run over a real board sees: its overhead render with
    the arms drawn and masked from their poses (:func:`craft_ui.robot.looks.sim_capture`),
    for the follower's grasps and, traced once the cable is at rest, the free end
    (:func:`craft_ui.robot.sim.harness.image_looks`; the plan is made elsewhere)."""
    from craft_ui.robot.sim.harness import image_looks

    return image_looks(backend, backend.board)


def camera_perception(view: OverheadView) -> Perception:
    """The real robot's overhead camera: the same looks on its images."""

    def capture() -> tuple[npt.NDArray[np.uint8], Camera]:
        image = view.capture()
        return image.rgb, image.camera

    return Perception(capture=capture, cable=lambda: view.look().cable_xyz_m)


class Runner:
    """A plan through the supervisor on a connected backend (see the module docstring).

    Args:
        board: the board.
        backend: a connected backend (the runner never connects or closes it).
        perception: what the run can see (nothing by default).
        limits: the supervisor's step limits.
    """

    def __init__(
        self,
        board: Board,
        backend: Backend,
        *,
        perception: Perception | None = None,
        limits: SupervisorLimits | None = None,
    ) -> None:
        self.board = board
        self.backend = backend
        p = perception or Perception()
        self.perception = p
        self.supervisor = Supervisor(
            backend,
            board,
            limits=limits,
            refine_grasp=None
            if p.capture is None
            else follower_look(board, backend, p.capture, self._abort),
            replan=None if p.cable is None else self._free_end_look(p.cable),
        )
        self._completed: set[int] = set()
        self._lock = threading.Lock()
        self._facts: FailureFacts | None = None
        self._ready_s = 0.0
        self._clock0: tuple[float | None, float] | None = None  # (robot, CPU) at the first step
        self._stopped = threading.Event()
        self.supervisor.subscribe(self._on_event)

    def subscribe(self, callback: Callable[[SupervisorEvent], None]) -> Callable[[], None]:
        """Every supervisor event of this run (see :meth:`Supervisor.subscribe`)."""
        return self.supervisor.subscribe(callback)

    def prepare(self, plan: Plan) -> None:
        """Load the plan; check the move to the ready pose and plan every step's joint path
        from there; then bring the arms to the ready pose. Nothing moves unless all of it
        can run.

        Raises:
            RunError: the move to ready is unsafe or fails, or a step is infeasible from
                the ready pose (nothing of the plan was sent).
            BackendError: the backend is not connected or was stopped.
        """
        self.supervisor.load_plan(plan)
        with self._lock:
            self._completed.clear()
            self._facts = None
        backend = self.backend
        if isinstance(backend, MovesToReady):
            try:
                move = backend.ready_move()
            except CraftError as err:
                raise RunError(str(err)) from None
            reason = backend.preflight(self.supervisor.steps, start_rad=move.q_goal_rad)
            if reason is not None:
                raise RunError(f"preflight: {reason}; nothing was sent")
            if move.needed:
                log.info("moving both arms to the ready pose (%.1f s)", move.duration_s)
            result = backend.move_to_ready(move)
            self._ready_s = result.duration_s
            if self._stopped.is_set() or result.stopped:
                raise RunError("STOP pressed during the move to the ready pose")
            if not result.ok:
                raise RunError(f"move to ready: {result.failure}")
        elif isinstance(backend, Preflights):
            reason = backend.preflight(self.supervisor.steps)
            if reason is not None:
                raise RunError(f"preflight: {reason}; nothing was sent")

    def run(self, plan: Plan, *, timeout_s: float = 3600.0) -> RunResult:
        """:meth:`prepare`, then send every step and wait for the end (or ``timeout_s``,
        after which the run is stopped)."""
        self.prepare(plan)
        if self._stopped.is_set():
            raise RunError("STOP pressed before the first step")
        self._clock0 = (self._robot_clock(), time.process_time())
        self.supervisor.run()
        if self.supervisor.wait(_TERMINAL, timeout_s=timeout_s) not in _TERMINAL:
            self.stop(f"the run took longer than {timeout_s:g} s")
            self.supervisor.wait(_TERMINAL, timeout_s=10.0)
        return self.result()

    def stop(self, reason: str = "STOP pressed") -> None:
        """STOP: halt the robot now (any thread, any time, the move to ready included)."""
        self._stopped.set()
        self.supervisor.stop(reason)

    def result(self) -> RunResult:
        snap = self.supervisor.snapshot()
        with self._lock:
            completed = set(self._completed)
            facts = self._facts
        routed = tuple(r if (k + 1) in completed else False for k, r in enumerate(snap.item_routed))
        failed = snap.state in (SupervisorState.FAILED, SupervisorState.STOPPED)
        if not failed:
            failure, category = None, None
        elif snap.state is SupervisorState.STOPPED or facts is None:
            # STOP, a timeout, or a step the supervisor refused to send: its own reason.
            failure = snap.reason or snap.state.value
            category = run_failure_category(snap.item_routed, failure, snap.state)
        else:
            failure, category = facts.reason, classify_failure(facts)
        execution_s, cpu_s = snap.robot_time_s, 0.0
        if self._clock0 is not None:
            robot0, cpu0 = self._clock0
            robot1 = self._robot_clock()
            if robot0 is not None and robot1 is not None:
                execution_s = robot1 - robot0
            cpu_s = time.process_time() - cpu0
        return RunResult(
            routed=routed,
            completion_ratio=completion_ratio(routed),
            execution_time_s=execution_s,
            wall_time_s=snap.elapsed_s,
            failure=failure,
            failure_category=category,
            steps_done=snap.next_step,
            steps_total=snap.n_steps,
            state=snap.state,
            fault=self.backend.fault if isinstance(self.backend, ReportsFault) else None,
            ready_s=self._ready_s,
            cpu_time_s=cpu_s,
        )

    def close(self) -> None:
        """Stop the supervisor's worker (not the backend)."""
        self.supervisor.close()

    # -- internals --------------------------------------------------------------------------

    def _robot_clock(self) -> float | None:
        """The backend's robot time (simulated time in sim), or None where it cannot say."""
        try:
            return self.backend.state().time_s
        except (BackendError, CraftError):
            return None

    def _abort(self, stage: FailureStage, reason: str) -> AbortRun:
        """The error a hook raises to fail the run, its facts recorded for the result."""
        with self._lock:
            self._facts = FailureFacts(stage, reason)
        return AbortRun(reason)

    def _free_end_look(self, cable: CableLook) -> Replanner:
        """:func:`free_end_replanner`, taken after the release where the perception asks
        (:attr:`Perception.free_end_after_release`); a look or a plan that fails fails the
        run."""
        from craft_ui.annotate import PerceptionError
        from craft_ui.planner import free_end_step

        replan = free_end_replanner(self.board, cable)
        after_release = self.perception.free_end_after_release

        def look(plan: Plan, index: int) -> Plan | None:
            at = index
            if after_release:
                k = free_end_step(plan)
                if k is not None and plan.steps[k].action == "release":
                    if index == k:
                        return None
                    if index == k + 1:
                        at = k  # the release has run; the look it was wanted before
            try:
                return replan(plan, at)
            except CraftError as err:
                n_items = len(self.supervisor.snapshot().item_routed)
                stage = FailureStage.LOOK if isinstance(err, PerceptionError) else FailureStage.PLAN
                reason = f"item {n_items}: planning the free end from the cable as it lies: {err}"
                raise self._abort(stage, reason) from None

        return look

    def _on_event(self, e: SupervisorEvent) -> None:
        if e.kind is EventKind.STEP_DONE and e.result is not None:
            if e.result.ok:
                steps = self.supervisor.steps
                if e.step_index is not None and e.step_index < len(steps):
                    step = steps[e.step_index]
                    if step.completes_item:
                        with self._lock:
                            self._completed.add(step.item)
            elif e.to_state is not SupervisorState.STOPPED:
                reason = e.result.failure or "the step failed"
                with self._lock:
                    self._facts = FailureFacts(FailureStage.STEP, reason, e.result.stopped)
        elif e.kind is EventKind.ITEM_CHECKED and e.routed is False and e.step_index is not None:
            step = self.supervisor.steps[e.step_index]
            check = self.backend.last_check if isinstance(self.backend, ExplainsChecks) else None
            why = check.detail if check is not None else "not routed"
            reason = f"item {step.item} (fixture {step.fixture}) not routed: {why}"
            with self._lock:
                self._facts = FailureFacts(FailureStage.CHECK, reason)


def run_plan(
    board: Board,
    plan: Plan,
    backend: Backend,
    *,
    perception: Perception | None = None,
    limits: SupervisorLimits | None = None,
    timeout_s: float = 3600.0,
) -> RunResult:
    """Run ``plan`` on a connected ``backend`` through the supervisor; see :class:`Runner`.

    Raises:
        RunError: the move to ready or the preflight refuses (nothing was sent).
        BackendError: the backend is not connected.
    """
    runner = Runner(board, backend, perception=perception, limits=limits)
    try:
        return runner.run(plan, timeout_s=timeout_s)
    finally:
        runner.close()


def _failed_before_motion(n_items: int, facts: FailureFacts) -> RunResult:
    return RunResult(
        routed=(False,) * (n_items - 1),
        completion_ratio=0.0,
        execution_time_s=0.0,
        wall_time_s=0.0,
        failure=facts.reason,
        failure_category=classify_failure(facts),
        steps_done=0,
        steps_total=0,
        state=SupervisorState.FAILED,
    )


def run_route(
    board: Board,
    route_text: str | None,
    backend: Backend,
    perception: Perception,
    *,
    planner: str = "craft",
    params: PlannerParams | None = None,
    timeout_s: float = 3600.0,
    max_steps: int | None = None,
    speed_scale: float = 1.0,
    on_runner: Callable[[Runner], None] | None = None,
) -> RunResult:
    """Look at the cable (:attr:`Perception.initial`), plan the route from it, and run the
    plan (or its first ``max_steps`` steps, every speed scaled by ``speed_scale``) on a
    connected ``backend`` through a :class:`Runner`. A failed look is a failed run
    (perception lost, nothing sent).

    Raises:
        CraftError: a bad route, or a plan that cannot be made from the board file alone
            (what to fix is in the message); a plan refused for where the looked-at cable
            lies is a failed run (planning stage), not an error.
        RunError: the move to ready or the preflight refuses (nothing was sent).
        BackendError: the backend is not connected.
    """
    from craft_ui.planner import build_plan_for_board

    route = board.route(route_text)
    look = perception.initial or perception.cable
    cable = None
    if look is not None:
        try:
            cable = np.asarray(look(), dtype=np.float64)[:, :2]
        except CraftError as err:  # a look's error: perception lost before anything moved
            return _failed_before_motion(
                len(route), FailureFacts(FailureStage.LOOK, f"item 1: {err}")
            )
    try:
        plan = build_plan_for_board(
            board, route, params=params or PlannerParams(), planner=planner, initial_cable=cable
        )
    except PlanError as err:
        if cable is None:
            raise  # planned from the board file alone: the board or route is what to fix
        # Planned from this run's look at the cable: where the cable lies now makes the plan
        # infeasible (a grasp out of the taking arm's reach), a failure of the run, not bad input.
        return _failed_before_motion(len(route), FailureFacts(FailureStage.PLAN, str(err)))
    if max_steps is not None:
        plan = dataclasses.replace(plan, steps=plan.steps[:max_steps])
    if speed_scale != 1.0:
        slower = tuple(
            dataclasses.replace(s, speed_m_s=s.speed_m_s * speed_scale) for s in plan.steps
        )
        plan = dataclasses.replace(plan, steps=slower)
    runner = Runner(board, backend, perception=perception)
    if on_runner is not None:
        on_runner(runner)
    try:
        return runner.run(plan, timeout_s=timeout_s)
    finally:
        runner.close()


__all__ = [
    "BackendError",
    "CableLook",
    "ExplainsChecks",
    "HidesPoints",
    "ImageCapture",
    "MovesToReady",
    "Perception",
    "ReportsFault",
    "RunError",
    "RunResult",
    "Runner",
    "camera_perception",
    "completion_ratio",
    "free_end_replanner",
    "overhead_grasp_refiner",
    "run_failure_category",
    "run_plan",
    "run_route",
    "sim_perception",
]
