"""The supervisor: a state machine that feeds plan steps to a backend on its own worker thread.

States and their edges (:data:`ALLOWED_TRANSITIONS`)::

    idle ──load──► planned ──run──► running ──(pause, step ends)──► paused ──resume──► running
                      │                │                               │
                      └──step──► stepping ──(step ends)──► paused ◄────┘ step
    running / stepping ──► done (last step) | failed (bad step, failed step, unrouted item)
    any state ──STOP──► stopped;   done / failed / stopped ──load──► planned

Intents (:meth:`Supervisor.load_plan`, :meth:`~Supervisor.run`, :meth:`~Supervisor.step`,
:meth:`~Supervisor.pause`, :meth:`~Supervisor.resume`, :meth:`~Supervisor.stop`) may come from
any thread; only the worker thread calls :meth:`Backend.execute`. :meth:`~Supervisor.stop`
calls :meth:`Backend.stop` on the caller's thread at once, and after it returns no step is
sent: the worker checks the state under the lock right before sending, and a backend refuses
``execute`` after ``stop`` (the Backend contract), which closes the gap in between.

Every step is checked before it is sent: workspace (:meth:`Board.in_reach`), height
(0 ≤ z ≤ the workspace top, board frame) and speed (0 < v ≤ the limit); a violation fails
the run with a reason and nothing is sent. The whole remaining plan is checked when a run
or a step starts, so a bad step stops a run before its first motion.

Routed checks (``StepResult.routed``) give each route item a status; the run fails at the
first item not routed, as in the paper's protocol (completion ratio counts up to it).

A perception hook (:data:`GraspRefiner`, :data:`Replanner`) that raises keeps the plan and
the run goes on, except with :class:`AbortRun`: the hook saw that the run cannot go on (a
look with nothing to use), and the run fails with its reason before the step is sent.
"""

from __future__ import annotations

import collections
import dataclasses
import enum
import logging
import math
import threading
import time
from collections.abc import Callable, Sequence

from craft_ui.board import Board
from craft_ui.errors import CraftError
from craft_ui.planner.plan import Plan, Step
from craft_ui.robot.backend import Backend, BackendError, StepResult

log = logging.getLogger(__name__)


class SupervisorError(CraftError):
    """An intent that the supervisor's current state does not allow (the message says which)."""


class AbortRun(CraftError):
    """Raised by a perception hook (:data:`GraspRefiner`, :data:`Replanner`): the run cannot
    go on, and fails with this message before the step is sent (any other error keeps the
    plan)."""


class SupervisorState(enum.StrEnum):
    IDLE = "idle"
    PLANNED = "planned"
    RUNNING = "running"
    PAUSED = "paused"
    STEPPING = "stepping"
    DONE = "done"
    FAILED = "failed"
    STOPPED = "stopped"


S = SupervisorState

ALLOWED_TRANSITIONS: dict[SupervisorState, frozenset[SupervisorState]] = {
    S.IDLE: frozenset({S.PLANNED, S.STOPPED}),
    S.PLANNED: frozenset({S.PLANNED, S.RUNNING, S.STEPPING, S.FAILED, S.STOPPED}),
    S.RUNNING: frozenset({S.PAUSED, S.DONE, S.FAILED, S.STOPPED}),
    S.PAUSED: frozenset({S.RUNNING, S.STEPPING, S.FAILED, S.STOPPED, S.PLANNED}),
    S.STEPPING: frozenset({S.PAUSED, S.DONE, S.FAILED, S.STOPPED}),
    S.DONE: frozenset({S.PLANNED, S.STOPPED}),
    S.FAILED: frozenset({S.PLANNED, S.STOPPED}),
    S.STOPPED: frozenset({S.PLANNED}),
}
"""Every edge the state machine may take (a self-loop only for reloading a plan)."""

ACTIVE_STATES = frozenset({S.RUNNING, S.STEPPING})
"""States in which the worker sends steps."""


class EventKind(enum.StrEnum):
    PLAN_LOADED = "plan_loaded"
    RUN = "run"
    STEP = "step"
    PAUSE_REQUESTED = "pause_requested"
    PAUSED = "paused"
    RESUME = "resume"
    STEP_STARTED = "step_started"
    STEP_DONE = "step_done"
    ITEM_CHECKED = "item_checked"
    GRASP_REFINED = "grasp_refined"
    REPLANNED = "replanned"
    DONE = "done"
    FAILED = "failed"
    STOPPED = "stopped"


@dataclasses.dataclass(frozen=True)
class SupervisorEvent:
    """One thing that happened. Transitions have ``from_state != to_state`` (or a plan reload);
    progress events (step started/done, item checked, grasp refined) keep the state.

    Attributes:
        kind: what happened.
        from_state: state before.
        to_state: state after.
        reason: one line for the operator (why it failed, which item was routed…), or "".
        step_index: the step concerned, or None.
        time: ``time.monotonic()`` when it happened, seconds.
        result: the step's result for ``step_done``, else None.
        item: the route item for ``item_checked``, else None.
        routed: the item's routed check for ``item_checked``, else None.
    """

    kind: EventKind
    from_state: SupervisorState
    to_state: SupervisorState
    reason: str
    step_index: int | None
    time: float
    result: StepResult | None = None
    item: int | None = None
    routed: bool | None = None

    @property
    def is_transition(self) -> bool:
        return self.from_state != self.to_state or self.kind is EventKind.PLAN_LOADED


@dataclasses.dataclass(frozen=True, kw_only=True)
class SupervisorLimits:
    """Limits every step is checked against before it is sent.

    Attributes:
        max_speed_m_s: fastest Cartesian speed a step may ask for.
        min_z_m: lowest TCP height above the board top (board frame), metres.
    """

    max_speed_m_s: float = 0.25
    min_z_m: float = 0.0


GraspRefiner = Callable[[Sequence[Step]], Sequence[Step]]
"""Refines a bimanual item's follower grasp from a fresh overhead image.

Called on the worker thread once per bimanual item, right before the follower's first step
(after the leader has laid the cable), with the steps of that first follower phase: the
grasp's approach, descent and close, all at the predicted grasp. Returns them with their
poses moved to the grasp found in the image (same length, indices, arms and actions).
Raising keeps the planned grasp (the supervisor reports it and the run goes on), except
:class:`AbortRun`, which fails the run.
"""


def is_follower_grasp(step: Step) -> bool:
    """Whether ``step`` belongs to a bimanual item's follower grasp G̃3, the phase that takes
    the cable again, refined from an image (:data:`GraspRefiner`). At F1's clip the
    follower holds the cable from the initial stage on and has none."""
    return step.primitive == "bimanual" and step.role == "follow" and step.phase == "Gt3"


def follower_grasp_phase(steps: Sequence[Step], index: int) -> list[int]:
    """The indices of the follower's grasp phase starting at ``index`` (approach, descent
    and close: the steps of the same item, arm and phase that follow it)."""
    first = steps[index]
    positions = [index]
    for k in range(index + 1, len(steps)):
        s = steps[k]
        if s.item != first.item or s.arm != first.arm or s.phase != first.phase:
            break
        positions.append(k)
    return positions


Replanner = Callable[[Plan, int], "Plan | None"]
"""Plans the rest of a run again from a fresh view of the cable.

Called on the worker thread right before each step is sent, with the loaded plan (or the
plan it last returned) and the step's index. Returns None to go on as planned, or a plan
whose steps from that index on replace the remaining ones (the steps before it are the ones
that ran). Raising keeps the plan (the supervisor reports it and the run goes on), except
:class:`AbortRun`, which fails the run.
"""


@dataclasses.dataclass(frozen=True)
class SupervisorSnapshot:
    """The supervisor's progress at one moment.

    Attributes:
        state: the current state.
        next_step: index of the next step to send.
        n_steps: steps in the plan.
        item_routed: per route item after F0, its routed check (None: not checked yet, or
            the backend cannot check).
        completion_ratio: routed items up to the first failure, over the items after F0.
        robot_time_s: robot time spent in steps so far.
        elapsed_s: wall time since the first run/step of this plan.
        reason: the last failure or stop reason, or "".
    """

    state: SupervisorState
    next_step: int
    n_steps: int
    item_routed: tuple[bool | None, ...]
    completion_ratio: float
    robot_time_s: float
    elapsed_s: float
    reason: str


def check_step(
    board: Board, step: Step, limits: SupervisorLimits = SupervisorLimits()
) -> str | None:
    """Why ``step`` must not be sent (one line), or None if it is within every limit."""
    p = step.pose
    values = (p.x_m, p.y_m, p.z_m, p.yaw_rad, step.speed_m_s)
    if not all(math.isfinite(v) for v in values):
        return f"step {step.index} has a non-finite pose or speed: {p} at {step.speed_m_s} m/s"
    if not step.speed_m_s > 0:
        return f"step {step.index}: speed {step.speed_m_s} m/s must be > 0"
    if step.speed_m_s > limits.max_speed_m_s:
        return (
            f"step {step.index}: speed {step.speed_m_s:.3f} m/s exceeds the limit "
            f"{limits.max_speed_m_s:.3f} m/s"
        )
    if p.z_m < limits.min_z_m:
        return (
            f"step {step.index}: TCP height {p.z_m:.4f} m is below the board top "
            f"(minimum {limits.min_z_m:.4f} m)"
        )
    z_top_m = board.workspace.z_m[1] - board.placement.xyz_m[2]
    if p.z_m > z_top_m:
        return f"step {step.index}: TCP height {p.z_m:.3f} m is above the workspace top {z_top_m:.3f} m"
    if not board.in_reach(p.xyz):
        return (
            f"step {step.index}: target ({p.x_m:.3f}, {p.y_m:.3f}, {p.z_m:.3f}) m (board frame) "
            "is outside the robot's workspace"
        )
    return None


def _route_items(plan: Plan) -> int:
    """Number of route items after F0."""
    items = [s.item for s in plan.steps if s.completes_item]
    return max([*items, max((s.item for s in plan.steps), default=0)], default=0)


class Supervisor:
    """Runs a :class:`Plan` on a :class:`Backend` (see the module docstring for the contract).

    Args:
        backend: the connected (or soon connected) backend; the supervisor never connects it.
        board: the board, for the workspace and height checks.
        limits: step limits.
        refine_grasp: optional :data:`GraspRefiner` for bimanual items.
        replan: optional :data:`Replanner`.
    """

    def __init__(
        self,
        backend: Backend,
        board: Board,
        *,
        limits: SupervisorLimits | None = None,
        refine_grasp: GraspRefiner | None = None,
        replan: Replanner | None = None,
    ) -> None:
        self.backend = backend
        self.board = board
        self.limits = limits or SupervisorLimits()
        self.refine_grasp = refine_grasp
        self.replan = replan
        self._cond = threading.Condition()
        self._state = S.IDLE
        self._plan: Plan | None = None
        self._steps: list[Step] = []
        self._next = 0
        self._pause_requested = False
        self._item_routed: list[bool | None] = []
        self._refined_items: set[int] = set()
        self._revised: Plan | None = None  # the loaded plan as last replanned
        self._robot_time_s = 0.0
        self._t_first_run: float | None = None
        self._t_end: float | None = None
        self._reason = ""
        self._subscribers: list[Callable[[SupervisorEvent], None]] = []
        self._pending: collections.deque[SupervisorEvent] = collections.deque()
        self._emit_lock = threading.Lock()
        self._shutdown = False
        self._worker = threading.Thread(target=self._work, name="supervisor", daemon=True)
        self._worker.start()

    # -- observation ----------------------------------------------------------------------

    @property
    def state(self) -> SupervisorState:
        return self._state

    @property
    def plan(self) -> Plan | None:
        return self._plan

    @property
    def steps(self) -> tuple[Step, ...]:
        """The steps as they are sent (with refined grasps)."""
        with self._cond:
            return tuple(self._steps)

    def snapshot(self) -> SupervisorSnapshot:
        with self._cond:
            routed = tuple(self._item_routed)
            n = len(routed)
            ok = 0
            for r in routed:
                if r is not True:
                    break
                ok += 1
            end = self._t_end if self._t_end is not None else time.monotonic()
            return SupervisorSnapshot(
                state=self._state,
                next_step=self._next,
                n_steps=len(self._steps),
                item_routed=routed,
                completion_ratio=ok / n if n else 0.0,
                robot_time_s=self._robot_time_s,
                elapsed_s=0.0 if self._t_first_run is None else end - self._t_first_run,
                reason=self._reason,
            )

    def subscribe(self, callback: Callable[[SupervisorEvent], None]) -> Callable[[], None]:
        """Deliver every later event to ``callback``, in order (on the thread that caused it,
        or on a thread in :meth:`wait` that got there first).

        Returns:
            A function that unsubscribes.
        """
        with self._cond:
            self._subscribers.append(callback)

        def unsubscribe() -> None:
            with self._cond:
                if callback in self._subscribers:
                    self._subscribers.remove(callback)

        return unsubscribe

    def wait(
        self, states: frozenset[SupervisorState] | None = None, timeout_s: float = 10.0
    ) -> SupervisorState:
        """Block until the state is one of ``states`` (default: paused, done, failed, stopped)
        or ``timeout_s`` passes; returns the state then."""
        wanted = states or frozenset({S.PAUSED, S.DONE, S.FAILED, S.STOPPED})
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self._state not in wanted:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)
            state = self._state
        # Every event up to this state has reached the subscribers when wait() returns.
        self._flush()
        return state

    # -- intents ----------------------------------------------------------------------------

    def load_plan(self, plan: Plan, *, start_at: int = 0) -> None:
        """Take a plan (from idle, planned, paused, done, failed or stopped); progress restarts."""
        if not 0 <= start_at <= len(plan.steps):
            raise SupervisorError(
                f"start_at {start_at} is outside the plan's {len(plan.steps)} steps"
            )
        with self._cond:
            self._require({S.IDLE, S.PLANNED, S.PAUSED, S.DONE, S.FAILED, S.STOPPED}, "load a plan")
            self._plan = plan
            self._steps = list(plan.steps)
            self._next = start_at
            self._pause_requested = False
            self._item_routed = [None] * _route_items(plan)
            self._refined_items = set()
            self._revised = None
            self._robot_time_s = 0.0
            self._t_first_run = None
            self._t_end = None
            self._reason = ""
            self._transition(
                S.PLANNED, EventKind.PLAN_LOADED, f"{len(plan.steps)} steps, route {plan.route}"
            )
        self._flush()

    def run(self) -> None:
        """Send the remaining steps one after another (from planned)."""
        self._start(S.RUNNING, EventKind.RUN, {S.PLANNED})

    def step(self) -> None:
        """Send the next step only, then pause (from planned or paused)."""
        self._start(S.STEPPING, EventKind.STEP, {S.PLANNED, S.PAUSED})

    def resume(self) -> None:
        """Continue a paused run."""
        self._start(S.RUNNING, EventKind.RESUME, {S.PAUSED})

    def pause(self) -> None:
        """Pause a run after the current step (the arms hold still between steps)."""
        with self._cond:
            self._require({S.RUNNING}, "pause")
            if not self._pause_requested:
                self._pause_requested = True
                self._event(EventKind.PAUSE_REQUESTED, "pausing after the current step")
        self._flush()

    def stop(self, reason: str = "STOP pressed") -> None:
        """STOP: halt the robot now and send nothing more. Allowed in every state, any thread."""
        with self._cond:
            # The state flips first: from here on the worker sends nothing.
            previous = self._state
            if previous is not S.STOPPED:
                self._reason = reason
                self._t_end = time.monotonic()
                self._transition(S.STOPPED, EventKind.STOPPED, reason)
        try:
            self.backend.stop()
        finally:
            self._flush()

    def close(self) -> None:
        """Stop the worker thread (does not stop or close the backend)."""
        with self._cond:
            self._shutdown = True
            self._cond.notify_all()
        self._worker.join(timeout=5.0)

    # -- internals ----------------------------------------------------------------------------

    def _require(self, states: set[SupervisorState], what: str) -> None:
        if self._state not in states:
            allowed = ", ".join(sorted(s.value for s in states))
            raise SupervisorError(f"cannot {what} while {self._state.value}: only when {allowed}")

    def _start(self, to: SupervisorState, kind: EventKind, allowed: set[SupervisorState]) -> None:
        with self._cond:
            self._require(allowed, kind.value)
            if self._next >= len(self._steps):
                raise SupervisorError("no steps left to send: load a plan")
            bad = None
            for s in self._steps[self._next :]:
                bad = check_step(self.board, s, self.limits)
                if bad is not None:
                    break
            if bad is not None:
                self._fail(bad)
            else:
                if self._t_first_run is None:
                    self._t_first_run = time.monotonic()
                self._pause_requested = False
                self._transition(to, kind, "")
        self._flush()

    def _transition(
        self, to: SupervisorState, kind: EventKind, reason: str, step_index: int | None = None
    ) -> None:
        # Called with the lock held.
        frm = self._state
        if to not in ALLOWED_TRANSITIONS[frm]:
            raise AssertionError(f"illegal supervisor transition {frm} → {to}")
        self._state = to
        self._pending.append(SupervisorEvent(kind, frm, to, reason, step_index, time.monotonic()))
        self._cond.notify_all()

    def _event(
        self,
        kind: EventKind,
        reason: str,
        step_index: int | None = None,
        *,
        result: StepResult | None = None,
        item: int | None = None,
        routed: bool | None = None,
    ) -> None:
        # Called with the lock held.
        self._pending.append(
            SupervisorEvent(
                kind,
                self._state,
                self._state,
                reason,
                step_index,
                time.monotonic(),
                result,
                item,
                routed,
            )
        )

    def _fail(self, reason: str, step_index: int | None = None) -> None:
        self._reason = reason
        self._t_end = time.monotonic()
        self._transition(S.FAILED, EventKind.FAILED, reason, step_index)

    def _flush(self) -> None:
        """Deliver pending events in order, outside the state lock."""
        with self._emit_lock:
            while True:
                with self._cond:
                    if not self._pending:
                        return
                    event = self._pending.popleft()
                    subscribers = list(self._subscribers)
                for cb in subscribers:
                    try:
                        cb(event)
                    except Exception:
                        log.exception("supervisor subscriber failed on %s", event.kind)

    def _work(self) -> None:
        while True:
            with self._cond:
                while not self._shutdown and not (
                    self._state in ACTIVE_STATES and self._next < len(self._steps)
                ):
                    self._cond.wait()
                if self._shutdown:
                    return
                index = self._next
            self._replan_at(index)
            self._refine_if_bimanual(index)
            self._send(index)
            self._flush()

    def _replan_at(self, index: int) -> None:
        with self._cond:
            loaded, plan = self._plan, self._revised or self._plan
            if self.replan is None or plan is None or self._state not in ACTIVE_STATES:
                return
        try:
            seen = self.replan(plan, index)
        except AbortRun as err:
            self._abort(str(err), index)
            return
        except Exception as err:
            # Perception failing (or a bug in it) must not stop the run: keep the plan.
            if not isinstance(err, CraftError):
                log.exception("replanning from step %d failed", index)
            with self._cond:
                self._event(EventKind.REPLANNED, f"kept the plan from step {index}: {err}", index)
            return
        if seen is None:
            return
        with self._cond:
            if self._next != index or self._plan is not loaded:
                return  # reloaded meanwhile
            if len(seen.steps) <= index:
                self._event(EventKind.REPLANNED, f"kept the plan from step {index}: the new plan ends before it", index)  # fmt: skip
                return
            self._steps[index:] = seen.steps[index:]
            self._revised = seen
            self._event(
                EventKind.REPLANNED,
                f"steps {index}-{len(self._steps) - 1} planned again from the cable as it lies "
                f"(item {self._steps[index].item})",
                index,
            )

    def _refine_if_bimanual(self, index: int) -> None:
        with self._cond:
            step = self._steps[index]
            if (
                self.refine_grasp is None
                or not is_follower_grasp(step)
                or step.item in self._refined_items
                or self._state not in ACTIVE_STATES
            ):
                return
            # Refined once, right before it starts, when the leader has laid the cable.
            self._refined_items.add(step.item)
            positions = follower_grasp_phase(self._steps, index)
            item_steps = [self._steps[k] for k in positions]
        try:
            refined = list(self.refine_grasp(item_steps))
            if [(s.index, s.arm, s.action) for s in refined] != [
                (s.index, s.arm, s.action) for s in item_steps
            ]:
                raise SupervisorError(
                    "the grasp refiner changed the steps' indices, arms or actions"
                )
        except AbortRun as err:
            self._abort(str(err), index)
            return
        except Exception as err:
            # Perception failing (or a bug in it) must not stop the run: keep the plan's grasp.
            if not isinstance(err, CraftError):
                log.exception("the grasp refiner failed on item %d", step.item)
            with self._cond:
                self._event(
                    EventKind.GRASP_REFINED,
                    f"kept the planned grasp for item {step.item}: {err}",
                    index,
                )
            return
        with self._cond:
            for k, s in zip(positions, refined, strict=True):
                self._steps[k] = s
            moved = max(
                (
                    math.dist(a.pose.xyz, b.pose.xyz)
                    for a, b in zip(item_steps, refined, strict=True)
                ),
                default=0.0,
            )
            self._event(
                EventKind.GRASP_REFINED,
                f"follower grasp for item {step.item} refined from the image (moved {1000 * moved:.1f} mm)",
                index,
            )

    def _abort(self, reason: str, index: int) -> None:
        """A hook's :class:`AbortRun`: fail the run unless it was stopped meanwhile."""
        with self._cond:
            if self._state in ACTIVE_STATES:
                self._fail(reason, index)

    def _send(self, index: int) -> None:
        with self._cond:
            if self._state not in ACTIVE_STATES or self._next != index:
                return
            step = self._steps[index]
            bad = check_step(self.board, step, self.limits)
            if bad is not None:
                self._fail(bad, index)
                return
            self._event(
                EventKind.STEP_STARTED,
                f"{step.arm} {step.action} ({step.phase}, F{step.fixture})",
                index,
            )
        self._flush()
        try:
            result = self.backend.execute(step)
        except BackendError as err:
            result = StepResult(index, ok=False, failure=str(err))
        except Exception as err:
            # A bug in a backend must fail the run, not kill the worker and leave it "running".
            log.exception("backend %s raised on step %d", self.backend.name, index)
            result = StepResult(index, ok=False, failure=f"internal error in the backend: {err!r}")
        with self._cond:
            if self._state is S.STOPPED:
                # STOP came while the step ran: it is over; report what the backend said.
                self._event(EventKind.STEP_DONE, "interrupted by STOP", index, result=result)
                return
            self._robot_time_s += result.duration_s
            self._event(EventKind.STEP_DONE, result.failure or "", index, result=result)
            if result.stopped:
                self._reason = "the backend stopped"
                self._t_end = time.monotonic()
                self._transition(
                    S.STOPPED, EventKind.STOPPED, "the backend stopped the step", index
                )
                return
            if not result.ok:
                self._fail(f"step {index} failed: {result.failure or 'no reason given'}", index)
                return
            self._next = index + 1
            if (
                step.completes_item
                and result.routed is not None
                and 1 <= step.item <= len(self._item_routed)
            ):
                self._item_routed[step.item - 1] = result.routed
                what = "routed" if result.routed else "NOT routed"
                self._event(
                    EventKind.ITEM_CHECKED,
                    f"item {step.item} (F{step.fixture}) {what}",
                    index,
                    item=step.item,
                    routed=result.routed,
                )
                if not result.routed:
                    self._fail(f"item {step.item} (F{step.fixture}) was not routed", index)
                    return
            if self._next >= len(self._steps):
                self._t_end = time.monotonic()
                self._transition(
                    S.DONE, EventKind.DONE, f"all {len(self._steps)} steps sent", index
                )
            elif self._state is S.STEPPING:
                self._transition(S.PAUSED, EventKind.PAUSED, f"step {index} done", index)
            elif self._pause_requested:
                self._pause_requested = False
                self._transition(S.PAUSED, EventKind.PAUSED, "paused by the operator", index)
