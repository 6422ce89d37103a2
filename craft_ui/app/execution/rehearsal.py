"""Rehearse in sim: the plan run on a simulated copy of the board, through the one runner,
before (or without) the real robot.

The simulated cable starts where the plan's cable lies (the traced cable it was made
from), so the rehearsal predicts the plan the operator sees. A plan made from no trace
(the straight default lay) has no cable to start from: the simulator then lays its own
seeded cable and the route is planned again on it as its overhead camera shows it, as
``craft-ui run --backend sim`` plans, and the outcome says so.

:func:`rehearse` runs one headless (``craft-ui preview --rehearse``); :class:`Rehearsal`
runs one at a time on a loop of its own for the GUI, with its progress.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board
from craft_ui.errors import CraftError
from craft_ui.planner.plan import Plan
from craft_ui.robot.backend import BackendError
from craft_ui.robot.runner import RunError, Runner, RunResult, sim_perception
from craft_ui.robot.supervisor import EventKind, SupervisorEvent

from .. import state as st
from ..loop import SerialLoop

log = logging.getLogger(__name__)

REHEARSAL_SEED = 0
"""The simulator's seed (the cable's lay where the plan has none, and its physics)."""


@dataclasses.dataclass(frozen=True)
class RehearsalOutcome:
    """A finished rehearsal.

    Attributes:
        plan: the plan rehearsed (the plan given, or the one planned again on the
            simulator's cable).
        result: the runner's result.
        replanned: the plan was made again on the simulator's own cable (the plan given
            was made from no traced cable).
        cable_after_step_m: per step of ``plan``, the simulated cable (board frame,
            (N, 3), F0 first) as that step left it; None for steps that did not end.
    """

    plan: Plan
    result: RunResult
    replanned: bool = False
    cable_after_step_m: tuple[npt.NDArray[np.float64] | None, ...] = ()

    def cable_at(self, step_index: int) -> npt.NDArray[np.float64] | None:
        """The simulated cable as step ``step_index`` left it (the last step that ended,
        for a step beyond it), or None before any step ended."""
        cables = self.cable_after_step_m[: max(step_index, 0) + 1]
        for cable in reversed(cables):
            if cable is not None:
                return cable
        return None

    @property
    def ok(self) -> bool:
        return self.result.failure is None and all(r is True for r in self.result.routed)

    def words(self) -> str:
        """The prediction in plain words, one or two sentences."""
        r = self.result
        n = len(r.routed)
        routed = sum(1 for x in r.routed if x is True)
        source = (
            " (planned again on the simulator's cable: the plan was made from no traced cable)"
            if self.replanned
            else ""
        )
        if r.failure is None:
            if routed == n:
                return (
                    f"Rehearsal: all {n} items routed, {r.steps_done} steps in "
                    f"{r.execution_time_s:.0f} s of simulated time{source}."
                )
            return (
                f"Rehearsal: the plan ran to its end, but only {routed} of {n} items are "
                f"routed{source}."
            )
        where = _where(self.plan, r.steps_done)
        kind = f" ({r.failure_category.label})" if r.failure_category is not None else ""
        return (
            f"Rehearsal predicts a failure at {where}{kind}: {r.failure}. "
            f"{routed} of {n} items routed before it{source}."
        )

    def prediction(self, shown: Plan) -> st.Prediction:
        """The prediction as the timeline showing ``shown`` (the plan given to rehearse)
        tells it: the step predicted to fail, and why."""
        r = self.result
        fail_step = None
        reason = None
        if r.failure is not None and self.plan.steps:
            fail_step = min(r.steps_done, len(self.plan.steps) - 1)
            kind = f" ({r.failure_category.label})" if r.failure_category is not None else ""
            reason = f"{r.failure}{kind}"
        return st.Prediction(shown, fail_step, reason, self.words())


def _where(plan: Plan, index: int) -> str:
    if 0 <= index < len(plan.steps):
        s = plan.steps[index]
        return f"step {index} (item {s.item}, F{s.fixture})"
    return f"step {index}"


def rehearse(
    board: Board,
    plan: Plan,
    *,
    cable_xy_m: npt.ArrayLike | None = None,
    seed: int = REHEARSAL_SEED,
    timeout_s: float = 3600.0,
    on_runner: Callable[[Runner], None] | None = None,
) -> RehearsalOutcome:
    """Run ``plan`` on a simulated copy of ``board`` (see the module docstring).

    Args:
        cable_xy_m: the traced cable the plan was made from; default: the plan's own
            record of it (CRAFT plans keep one). None of either: planned again.
        on_runner: called with the runner before it starts (for progress and STOP).

    Raises:
        CraftError: the simulator cannot build the board, or the plan cannot start (one line).
    """
    from craft_ui.planner import build_plan_for_board
    from craft_ui.planner.params import PlannerParams
    from craft_ui.robot.sim import SimBackend
    from craft_ui.robot.sim.harness import image_looks

    lay = _planned_cable(board, plan, cable_xy_m)
    backend = SimBackend(board, seed=seed, lay_xy_m=lay)
    try:
        backend.connect()
    except BackendError as err:
        raise RehearsalError(f"the simulator cannot build this board: {err}") from None
    try:
        replanned = lay is None
        if replanned:
            # Planned on the cable as the overhead camera shows it, as a run over a real
            # board is (`craft-ui run --backend sim`'s initial look).
            initial = image_looks(backend, board, board.route(plan.route)).initial
            assert initial is not None
            plan = build_plan_for_board(
                board,
                board.route(plan.route),
                params=plan.inputs.params if plan.inputs is not None else PlannerParams(),
                planner=plan.planner,
                initial_cable=initial()[:, :2],
            )
        runner = Runner(board, backend, perception=sim_perception(backend))
        cables: dict[int, npt.NDArray[np.float64]] = {}

        def keep_cable(e: SupervisorEvent) -> None:
            # On the supervisor's worker, between steps: the scene stands still.
            if e.kind is EventKind.STEP_DONE and e.step_index is not None:
                cables[e.step_index] = backend.cable_xyz()

        runner.subscribe(keep_cable)
        if on_runner is not None:
            on_runner(runner)
        try:
            result = runner.run(plan, timeout_s=timeout_s)
        except RunError as err:
            raise RehearsalError(str(err)) from None
        finally:
            runner.close()
        # Steps as sent (a final connector's may have been planned again): the timeline's.
        per_step = tuple(cables.get(k) for k in range(result.steps_total))
        return RehearsalOutcome(plan, result, replanned, per_step)
    finally:
        backend.close()


def _planned_cable(
    board: Board, plan: Plan, given: npt.ArrayLike | None
) -> npt.NDArray[np.float64] | None:
    """The traced cable the plan was made from, or None where it was made from none (the
    straight default lay, which runs through fixtures and is no place to lay a cable)."""
    from craft_ui.planner.build import default_cable_lay

    if given is not None:
        return np.asarray(given, dtype=np.float64)[:, :2]
    if plan.inputs is None or len(plan.inputs.initial_cable_xy_m) < 2:
        return None
    xy = np.asarray(plan.inputs.initial_cable_xy_m, dtype=np.float64)
    default = default_cable_lay(board)
    if xy.shape == default.shape and np.allclose(xy, default):
        return None
    return xy


class RehearsalError(CraftError):
    """A rehearsal that cannot run (the message says why)."""


RehearsalPhase = Literal["idle", "running", "done", "cancelled", "error"]


@dataclasses.dataclass(frozen=True)
class RehearsalView:
    """What the panel shows of the rehearsal, at one moment.

    Attributes:
        phase: none yet, running, finished, cancelled, or could not run.
        steps_done: steps finished so far (of ``steps_total``).
        steps_total: steps of the rehearsed plan (0 before it starts).
        plan: the plan being rehearsed (None before it starts).
        outcome: the finished rehearsal, or None.
        problem: why it could not run, or None.
    """

    phase: RehearsalPhase
    steps_done: int = 0
    steps_total: int = 0
    plan: Plan | None = None
    outcome: RehearsalOutcome | None = None
    problem: str | None = None

    def words(self) -> str:
        if self.phase == "idle":
            return "Not rehearsed yet: **Rehearse in sim** runs the plan in the simulator first."
        if self.phase == "running":
            return f"Rehearsing in the simulator… step {self.steps_done} / {self.steps_total}"
        if self.phase == "cancelled":
            return "Rehearsal cancelled."
        if self.phase == "error":
            return f"Rehearsal could not run: {self.problem}"
        assert self.outcome is not None
        return self.outcome.words()


@dataclasses.dataclass(frozen=True, eq=False)
class _Request:
    generation: int
    board: Board
    plan: Plan
    cable_xy_m: npt.ArrayLike | None


class Rehearsal:
    """One rehearsal at a time, on a loop of its own (for the GUI): :meth:`start` and
    :meth:`cancel` return at once from any thread; a newer request supersedes the one
    under way (stopped) and any still queued.

    Args:
        run: runs one rehearsal (default :func:`rehearse`).
        seed: the simulator's seed.
    """

    def __init__(
        self, run: Callable[..., RehearsalOutcome] = rehearse, *, seed: int = REHEARSAL_SEED
    ) -> None:
        self._run = run
        self.seed = seed
        self._lock = threading.Lock()
        self._runner: Runner | None = None
        self._generation = 0
        self._view = RehearsalView("idle")
        self._loop: SerialLoop[_Request] = SerialLoop("rehearsal", self._run_batch)
        self._loop.start()

    def start(self, board: Board, plan: Plan, cable_xy_m: npt.ArrayLike | None = None) -> None:
        """Rehearse ``plan`` (one under way is cancelled)."""
        with self._lock:
            self._generation += 1
            request = _Request(self._generation, board, plan, cable_xy_m)
            self._view = RehearsalView("running", 0, len(plan.steps), plan)
            runner = self._runner
        if runner is not None:
            runner.stop("a newer rehearsal was asked for")
        self._loop.put(request)

    def cancel(self) -> None:
        """Stop the rehearsal under way (and forget any queued)."""
        with self._lock:
            running = self._view.phase == "running"
            self._generation += 1
            runner = self._runner
            if running:
                self._view = dataclasses.replace(self._view, phase="cancelled")
        if runner is not None:
            runner.stop("rehearsal cancelled")

    def view(self) -> RehearsalView:
        with self._lock:
            v, runner = self._view, self._runner
        if v.phase == "running" and runner is not None:
            snap = runner.supervisor.snapshot()
            return dataclasses.replace(
                v, steps_done=snap.next_step, steps_total=snap.n_steps, plan=runner.supervisor.plan
            )
        return v

    def wait(self, timeout_s: float = 3600.0) -> RehearsalView:
        """Block until every rehearsal asked for so far has ended (tests)."""
        self._loop.wait_idle(timeout_s, "the rehearsal")
        return self.view()

    def close(self) -> None:
        self.cancel()
        self._loop.close(join_s=30.0)

    def _current(self, generation: int) -> bool:
        with self._lock:
            return generation == self._generation

    def _run_batch(self, requests: Sequence[_Request]) -> None:
        if not requests:
            return
        r = requests[-1]  # the newest supersedes the rest
        if not self._current(r.generation):
            return  # cancelled, or superseded while queued

        def attach(runner: Runner) -> None:
            with self._lock:
                self._runner = runner
            if not self._current(r.generation):
                runner.stop("rehearsal cancelled")

        plan = r.plan
        try:
            outcome = self._run(
                r.board, plan, cable_xy_m=r.cable_xy_m, seed=self.seed, on_runner=attach
            )
            res = outcome.result
            view = RehearsalView("done", res.steps_done, res.steps_total, outcome.plan, outcome)
        except CraftError as err:
            view = RehearsalView("error", 0, len(plan.steps), plan, None, str(err))
        except Exception as err:
            log.exception("rehearsal failed")
            view = RehearsalView(
                "error", 0, len(plan.steps), plan, None, f"internal error: {err!r}"
            )
        with self._lock:
            self._runner = None
            if r.generation == self._generation:
                self._view = view
