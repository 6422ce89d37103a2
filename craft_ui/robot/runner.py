"""The one runner: a plan executed through the supervisor on a backend, with its perception.

What the GUI's execution panel and ``craft-ui run`` share: the supervisor with the grasp
refiner (the follower's bimanual grasp from a fresh overhead image) and the free-end
replanner (a final connector planned again from the cable as it lies), the move to the
ready pose and the preflight before the first motion, and the result of the run as one
frozen :class:`RunResult`.

Perception is passed in as :class:`Perception` hooks, so the runner does not care whether
the image comes from the simulator's render or the real robot's overhead camera
(:func:`sim_perception`, :func:`camera_perception`).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Camera
from craft_ui.errors import CraftError
from craft_ui.planner.plan import Arm, Plan, Pose, Step
from craft_ui.robot.backend import Backend, BackendError, Preflights
from craft_ui.robot.failure import FailureCategory, FailureFacts, FailureStage, classify_failure
from craft_ui.robot.supervisor import (
    EventKind,
    GraspRefiner,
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

ImageCapture = Callable[[], tuple[npt.NDArray[np.uint8], Camera]]
"""A fresh overhead image of the board and the camera that took it."""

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
    """

    capture: ImageCapture | None = None
    cable: CableLook | None = None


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


@dataclasses.dataclass(frozen=True)
class RunResult:
    """The outcome of one run (the ``craft-ui run --json`` object).

    Attributes:
        routed: per route item after F0: its routed check; None where the item was reached
            but nothing could look; False for items the run did not reach.
        completion_ratio: routed items up to the first failure, over the items after F0;
            None when an item before the first failure was reached but nothing could look.
        execution_time_s: robot time spent in the plan's steps (simulated time in sim).
        wall_time_s: wall-clock time from the first step to the end.
        failure: why the run ended early (failed, stopped), or None.
        failure_category: the kind of that failure (:mod:`craft_ui.robot.failure`), or None.
        steps_done: steps that ran to the end.
        steps_total: steps in the plan (as replanned).
        state: the supervisor's final state.
        fault: the controller's fault, when the backend reports one (a real robot).
        ready_s: robot time of the move to the ready pose before the plan (0 if none).
    """

    routed: tuple[bool | None, ...]
    completion_ratio: float | None
    execution_time_s: float
    wall_time_s: float
    failure: str | None
    failure_category: FailureCategory | None
    steps_done: int
    steps_total: int
    state: SupervisorState
    fault: str | None = None
    ready_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {
            "routed": list(self.routed),
            "completion_ratio": self.completion_ratio,
            "execution_time_s": self.execution_time_s,
            "wall_time_s": self.wall_time_s,
            "failure": self.failure,
            "failure_category": self.failure_category,
            "steps_done": self.steps_done,
            "steps_total": self.steps_total,
        }


def run_failure_category(
    routed: Sequence[bool | None], failure: str | None, state: SupervisorState
) -> FailureCategory | None:
    """The category of a run that ended early, from the supervisor's per-item checks
    (``item_routed``: False where a routed check failed, None where none was made): a check
    that came back False is where it stopped, otherwise a step (STOP counts as stopped)."""
    if failure is None:
        return None
    stage = FailureStage.CHECK if False in routed else FailureStage.STEP
    return classify_failure(FailureFacts(stage, failure, state is SupervisorState.STOPPED))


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
        g = select(np.array([first.x_m, first.y_m]))
        (x, y), yaw = g.xy_board_m, g.cable_yaw_rad
        return [
            dataclasses.replace(
                s, pose=Pose(x, y, s.pose.z_m, s.pose.yaw_rad + _mod_pi(yaw - s.pose.yaw_rad))
            )
            for s in steps
        ]

    return refine


def _mod_pi(angle_rad: float) -> float:
    """``angle_rad`` plus a multiple of π, in [−π/2, π/2)."""
    return (angle_rad + math.pi / 2.0) % math.pi - math.pi / 2.0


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


def sim_perception(backend: Any, width: int = 1280, height: int = 720) -> Perception:
    """The simulator's camera: its overhead render with the arms drawn and masked from their
    poses, as over a real board (:func:`craft_ui.robot.looks.sim_capture`), and its cable
    once at rest."""
    from craft_ui.robot.looks import sim_capture

    capture = sim_capture(backend, backend.board, size_px=(width, height))
    return Perception(capture=capture, cable=backend.settled_cable)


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
        self.supervisor = Supervisor(
            backend,
            board,
            limits=limits,
            refine_grasp=None if p.capture is None else overhead_grasp_refiner(board, p.capture),
            replan=None if p.cable is None else free_end_replanner(board, p.cable),
        )
        self._completed: set[int] = set()
        self._lock = threading.Lock()
        self._ready_s = 0.0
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
        routed = tuple(r if (k + 1) in completed else False for k, r in enumerate(snap.item_routed))
        ratio: float | None = 0.0
        ok = 0
        for r in routed:
            if r is None:
                ratio = None
                break
            if not r:
                break
            ok += 1
        if ratio is not None:
            ratio = ok / len(routed) if routed else 0.0
        failed = snap.state in (SupervisorState.FAILED, SupervisorState.STOPPED)
        fault = self.backend.fault if isinstance(self.backend, ReportsFault) else None
        failure = (snap.reason or snap.state.value) if failed else None
        return RunResult(
            routed=routed,
            completion_ratio=ratio,
            execution_time_s=snap.robot_time_s,
            wall_time_s=snap.elapsed_s,
            failure=failure,
            failure_category=run_failure_category(snap.item_routed, failure, snap.state),
            steps_done=snap.next_step,
            steps_total=snap.n_steps,
            state=snap.state,
            fault=fault,
            ready_s=self._ready_s,
        )

    def close(self) -> None:
        """Stop the supervisor's worker (not the backend)."""
        self.supervisor.close()

    def _on_event(self, e: SupervisorEvent) -> None:
        if e.kind is EventKind.STEP_DONE and e.result is not None and e.result.ok:
            steps = self.supervisor.steps
            if e.step_index is not None and e.step_index < len(steps):
                step = steps[e.step_index]
                if step.completes_item:
                    with self._lock:
                        self._completed.add(step.item)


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


__all__ = [
    "BackendError",
    "CableLook",
    "ImageCapture",
    "MovesToReady",
    "Perception",
    "ReportsFault",
    "RunError",
    "RunResult",
    "Runner",
    "camera_perception",
    "free_end_replanner",
    "overhead_grasp_refiner",
    "run_plan",
    "sim_perception",
]
