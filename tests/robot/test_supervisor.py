"""The supervisor's state machine: runs, steps, pauses, STOP, limits, routed checks, grasp refinement."""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Iterator, Sequence

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from craft_ui.board import Board, load_board
from craft_ui.errors import CraftError
from craft_ui.planner.plan import Plan, Pose, Step
from craft_ui.robot.backend import StepResult
from craft_ui.robot.supervisor import (
    ALLOWED_TRANSITIONS,
    AbortRun,
    EventKind,
    Supervisor,
    SupervisorError,
    SupervisorEvent,
    SupervisorState,
    check_step,
)
from tests.robot.fakes import RecordingBackend, make_plan

S = SupervisorState


@pytest.fixture(scope="module")
def board() -> Board:
    return load_board(None)


@pytest.fixture
def backend() -> Iterator[RecordingBackend]:
    b = RecordingBackend()
    b.connect()
    yield b
    b.close()


def _supervisor(
    backend: RecordingBackend, board: Board, **kw: object
) -> tuple[Supervisor, list[SupervisorEvent]]:
    sup = Supervisor(backend, board, **kw)  # type: ignore[arg-type]
    events: list[SupervisorEvent] = []
    sup.subscribe(events.append)
    return sup, events


def _assert_valid_chain(events: list[SupervisorEvent]) -> None:
    state = S.IDLE
    for e in events:
        assert e.from_state == state, f"{e.kind}: from {e.from_state}, but the state was {state}"
        if e.is_transition:
            assert e.to_state in ALLOWED_TRANSITIONS[e.from_state], f"{e.from_state} → {e.to_state}"
        state = e.to_state


def test_run_sends_every_step_in_order_and_ends_done(
    backend: RecordingBackend, board: Board
) -> None:
    sup, events = _supervisor(backend, board)
    plan = make_plan(board)
    sup.load_plan(plan)
    sup.run()
    assert sup.wait(timeout_s=5) is S.DONE
    assert [i for _, i in backend.accepted] == list(range(len(plan.steps)))
    snap = sup.snapshot()
    assert snap.item_routed == (True, True, True)
    assert snap.completion_ratio == 1.0
    assert snap.robot_time_s == pytest.approx(backend.step_s * len(plan.steps))
    _assert_valid_chain(events)
    kinds = [e.kind for e in events if e.is_transition]
    assert kinds == [EventKind.PLAN_LOADED, EventKind.RUN, EventKind.DONE]
    assert sum(e.kind is EventKind.ITEM_CHECKED for e in events) == 3
    sup.close()


def test_step_sends_one_step_then_pauses(backend: RecordingBackend, board: Board) -> None:
    sup, events = _supervisor(backend, board)
    sup.load_plan(make_plan(board, n_items=1, steps_per_item=3))
    sup.step()
    assert sup.wait(timeout_s=5) is S.PAUSED
    assert [i for _, i in backend.accepted] == [0]
    sup.step()
    assert sup.wait(timeout_s=5) is S.PAUSED
    sup.resume()
    assert sup.wait(frozenset({S.DONE}), timeout_s=5) is S.DONE
    assert [i for _, i in backend.accepted] == [0, 1, 2]
    _assert_valid_chain(events)
    sup.close()


def test_pause_takes_effect_after_the_current_step(board: Board) -> None:
    backend = RecordingBackend(step_s=0.05)
    backend.connect()
    sup, events = _supervisor(backend, board)
    sup.load_plan(make_plan(board))
    sup.run()
    time.sleep(0.02)
    sup.pause()
    assert sup.wait(timeout_s=5) is S.PAUSED
    sent = len(backend.accepted)
    assert 1 <= sent < 9
    time.sleep(0.1)
    assert len(backend.accepted) == sent, "a paused supervisor sent a step"
    sup.resume()
    assert sup.wait(frozenset({S.DONE}), timeout_s=5) is S.DONE
    _assert_valid_chain(events)
    sup.close()


def test_stop_mid_run_halts_the_backend_and_sends_nothing_more(board: Board) -> None:
    backend = RecordingBackend(step_s=0.05)
    backend.connect()
    sup, events = _supervisor(backend, board)
    sup.load_plan(make_plan(board))
    sup.run()
    time.sleep(0.07)
    sup.stop()
    t_stop = time.monotonic()
    assert sup.state is S.STOPPED
    assert len(backend.stop_calls) == 1
    time.sleep(0.15)
    assert all(t < t_stop for t, _ in backend.accepted)
    assert 1 <= len(backend.accepted) < 9
    with pytest.raises(SupervisorError, match="stopped"):
        sup.run()
    _assert_valid_chain(events)
    assert events[-1].kind in (EventKind.STOPPED, EventKind.STEP_DONE)
    sup.close()


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        ({"pose": Pose(0.15, 0.2, -0.01)}, "below the board top"),
        ({"pose": Pose(0.15, 0.2, 0.5)}, "above the workspace top"),
        ({"pose": Pose(1.5, 0.2, 0.05)}, "outside the robot's workspace"),
        ({"speed_m_s": 0.9}, "exceeds the limit"),
        ({"speed_m_s": 0.0}, "must be > 0"),
        ({"pose": Pose(float("nan"), 0.2, 0.05)}, "non-finite"),
    ],
)
def test_a_step_outside_the_limits_fails_the_run_before_anything_is_sent(
    backend: RecordingBackend, board: Board, change: dict[str, object], reason: str
) -> None:
    plan = make_plan(board)
    steps = list(plan.steps)
    steps[4] = dataclasses.replace(steps[4], **change)  # type: ignore[arg-type]
    sup, events = _supervisor(backend, board)
    sup.load_plan(dataclasses.replace(plan, steps=tuple(steps)))
    sup.run()
    assert sup.state is S.FAILED
    assert reason in sup.snapshot().reason
    assert "step 4" in sup.snapshot().reason
    time.sleep(0.05)
    assert backend.accepted == []
    _assert_valid_chain(events)
    sup.close()


def test_check_step_accepts_a_step_inside_the_limits(board: Board) -> None:
    assert check_step(board, make_plan(board).steps[0]) is None


def test_run_fails_at_the_first_item_not_routed(board: Board) -> None:
    plan = make_plan(board)
    last_of_item_2 = max(s.index for s in plan.steps if s.item == 2)
    backend = RecordingBackend(routed={last_of_item_2: False})
    backend.connect()
    sup, events = _supervisor(backend, board)
    sup.load_plan(plan)
    sup.run()
    assert sup.wait(timeout_s=5) is S.FAILED
    snap = sup.snapshot()
    assert snap.item_routed == (True, False, None)
    assert snap.completion_ratio == pytest.approx(1 / 3)
    assert "item 2" in snap.reason
    assert max(i for _, i in backend.accepted) == last_of_item_2
    _assert_valid_chain(events)
    sup.close()


def test_a_failed_step_fails_the_run_with_the_backends_reason(
    backend: RecordingBackend, board: Board
) -> None:
    backend.fail_at[2] = "the right arm cannot reach it"
    sup, _ = _supervisor(backend, board)
    sup.load_plan(make_plan(board))
    sup.run()
    assert sup.wait(timeout_s=5) is S.FAILED
    assert "cannot reach" in sup.snapshot().reason
    assert [i for _, i in backend.accepted] == [0, 1, 2]
    sup.close()


def test_grasp_refiner_runs_once_before_a_bimanual_item_and_its_steps_are_sent(
    backend: RecordingBackend, board: Board
) -> None:
    calls: list[list[int]] = []

    def refine(steps: Sequence[Step]) -> Sequence[Step]:
        calls.append([s.index for s in steps])
        return [
            dataclasses.replace(s, pose=dataclasses.replace(s.pose, x_m=s.pose.x_m + 0.01))
            if s.role == "follow"
            else s
            for s in steps
        ]

    plan = make_plan(board, n_items=3, steps_per_item=4, bimanual_items=frozenset({3}))
    steps = list(plan.steps)
    # Item 3: the leader's two moves, then the follower's grasp (two steps of phase Gt3).
    for k in (10, 11):
        steps[k] = dataclasses.replace(steps[k], arm="left", role="follow", phase="Gt3")
    plan = dataclasses.replace(plan, steps=tuple(steps))
    sup, events = _supervisor(backend, board, refine_grasp=refine)
    sup.load_plan(plan)
    sup.run()
    assert sup.wait(timeout_s=5) is S.DONE
    assert calls == [[10, 11]]
    assert sup.steps[10].pose.x_m == pytest.approx(plan.steps[10].pose.x_m + 0.01)
    assert sup.steps[11].pose.x_m == pytest.approx(plan.steps[11].pose.x_m + 0.01)
    assert sup.steps[9] == plan.steps[9]
    refined = [e for e in events if e.kind is EventKind.GRASP_REFINED]
    assert len(refined) == 1 and "10.0 mm" in refined[0].reason
    sup.close()


def test_a_failing_grasp_refiner_keeps_the_planned_grasp(
    backend: RecordingBackend, board: Board
) -> None:
    def refine(steps: Sequence[Step]) -> Sequence[Step]:
        raise CraftError("the cable is not visible near the clip")

    plan = make_plan(board, bimanual_items=frozenset({3}))
    sup, events = _supervisor(backend, board, refine_grasp=refine)
    sup.load_plan(plan)
    sup.run()
    assert sup.wait(timeout_s=5) is S.DONE
    assert sup.steps == plan.steps
    assert any("kept the planned grasp" in e.reason for e in events)
    sup.close()


def test_a_replanner_replaces_the_remaining_steps_from_where_it_is_asked(
    backend: RecordingBackend, board: Board
) -> None:
    plan = make_plan(board, n_items=3, steps_per_item=4)
    # From step 8 on (item 3) the replanned plan has one step fewer, 1 cm further in x.
    tail = [
        dataclasses.replace(s, pose=dataclasses.replace(s.pose, x_m=s.pose.x_m + 0.01))
        for s in plan.steps[8:-1]
    ]
    tail[-1] = dataclasses.replace(tail[-1], completes_item=True)
    revised = dataclasses.replace(plan, steps=plan.steps[:8] + tuple(tail))
    asked: list[int] = []

    def replan(p: Plan, index: int) -> Plan | None:
        assert p is (plan if index <= 8 else revised)  # the plan as last replanned
        asked.append(index)
        return revised if index == 8 else None

    sup, events = _supervisor(backend, board, replan=replan)
    sup.load_plan(plan)
    sup.run()
    assert sup.wait(timeout_s=5) is S.DONE
    assert asked == list(range(11))  # before every step that was sent
    assert [i for _, i in backend.accepted] == [s.index for s in revised.steps]
    assert sup.steps == revised.steps  # what was sent, 1 cm further from step 8 on
    assert [e.step_index for e in events if e.kind is EventKind.REPLANNED] == [8]
    sup.close()


def test_a_failing_replanner_keeps_the_plan(backend: RecordingBackend, board: Board) -> None:
    def replan(p: Plan, index: int) -> Plan | None:
        raise CraftError("the cable is not visible")

    plan = make_plan(board)
    sup, events = _supervisor(backend, board, replan=replan)
    sup.load_plan(plan)
    sup.run()
    assert sup.wait(timeout_s=5) is S.DONE
    assert sup.steps == plan.steps
    assert [i for _, i in backend.accepted] == [s.index for s in plan.steps]
    assert any("kept the plan from step 0" in e.reason for e in events)
    sup.close()


@pytest.mark.parametrize("hook", ["refine_grasp", "replan"])
def test_a_hook_that_aborts_fails_the_run_before_its_step_is_sent(
    hook: str, backend: RecordingBackend, board: Board
) -> None:
    def refine(steps: Sequence[Step]) -> Sequence[Step]:
        raise AbortRun("item 3: perception lost: no cable near the clip")

    def replan(p: Plan, index: int) -> Plan | None:
        if index == 6:
            raise AbortRun("item 3: perception lost: no cable near the clip")
        return None

    plan = make_plan(board, bimanual_items=frozenset({3}))
    sup, events = _supervisor(
        backend, board, **{hook: refine if hook == "refine_grasp" else replan}
    )
    sup.load_plan(plan)
    sup.run()
    assert sup.wait(timeout_s=5) is S.FAILED
    assert sup.snapshot().reason == "item 3: perception lost: no cable near the clip"
    # The follower's grasp (step 8) or the step the replanner looked before (6) was not sent.
    first_unsent = 8 if hook == "refine_grasp" else 6
    assert [i for _, i in backend.accepted] == list(range(first_unsent))
    _assert_valid_chain(events)
    sup.close()


def test_intents_not_allowed_in_the_state_raise_a_clear_error(
    backend: RecordingBackend, board: Board
) -> None:
    sup, _ = _supervisor(backend, board)
    with pytest.raises(SupervisorError, match="cannot run while idle"):
        sup.run()
    sup.load_plan(make_plan(board))
    with pytest.raises(SupervisorError, match="cannot resume while planned"):
        sup.resume()
    with pytest.raises(SupervisorError, match="cannot pause while planned"):
        sup.pause()
    sup.close()


def test_a_failing_subscriber_does_not_break_the_run(
    backend: RecordingBackend, board: Board
) -> None:
    sup, events = _supervisor(backend, board)

    def broken(event: SupervisorEvent) -> None:
        raise RuntimeError("display gone")

    sup.subscribe(broken)
    sup.load_plan(make_plan(board))
    sup.run()
    assert sup.wait(timeout_s=5) is S.DONE
    assert events[-1].kind is EventKind.DONE
    sup.close()


_INTENTS = st.lists(
    st.tuples(
        st.sampled_from(["load", "run", "step", "pause", "resume", "stop", "reconnect"]),
        st.floats(min_value=0.0, max_value=0.006),
    ),
    min_size=1,
    max_size=12,
)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(intents=_INTENTS)
def test_random_intents_never_send_after_stop_and_follow_allowed_edges(
    board: Board, intents: list[tuple[str, float]]
) -> None:
    backend = RecordingBackend(step_s=0.003)
    backend.connect()
    plan: Plan = make_plan(board, n_items=2, steps_per_item=2)
    sup, events = _supervisor(backend, board)
    stop_returned: list[float] = []
    reconnected: list[float] = []
    try:
        for intent, pause_s in intents:
            try:
                if intent == "load":
                    sup.load_plan(plan)
                elif intent == "run":
                    sup.run()
                elif intent == "step":
                    sup.step()
                elif intent == "pause":
                    sup.pause()
                elif intent == "resume":
                    sup.resume()
                elif intent == "stop":
                    sup.stop()
                    stop_returned.append(time.monotonic())
                elif intent == "reconnect" and sup.state is S.STOPPED:
                    backend.connect()
                    reconnected.append(time.monotonic())
            except SupervisorError:
                pass
            time.sleep(pause_s)
        sup.stop()
        t_final_stop = time.monotonic()
        time.sleep(0.01)
        # Nothing is accepted between a STOP returning and the next reconnect.
        marks = sorted(
            [(t, "stop") for t in [*stop_returned, t_final_stop]]
            + [(t, "connect") for t in reconnected]
        )
        for t_sent, _ in backend.accepted:
            last = None
            for t_mark, what in marks:
                if t_mark <= t_sent:
                    last = what
            assert last != "stop", "a step was sent after STOP"
        _assert_valid_chain(events)
        assert sup.state is S.STOPPED
    finally:
        sup.close()


def test_stop_from_another_thread_is_safe_while_running(board: Board) -> None:
    backend = RecordingBackend(step_s=0.01)
    backend.connect()
    sup, events = _supervisor(backend, board)
    sup.load_plan(make_plan(board))
    sup.run()
    t = threading.Thread(target=sup.stop)
    time.sleep(0.025)
    t.start()
    t.join(timeout=2)
    assert sup.state is S.STOPPED
    _assert_valid_chain(events)
    sup.close()


class _LeakyBackend(RecordingBackend):
    """Ignores stop(): a step runs to its end and later steps are accepted (a broken backend)."""

    def stop(self) -> None:
        self.stop_calls.append(time.monotonic())

    def execute(self, step: Step) -> StepResult:
        self.accepted.append((time.monotonic(), step.index))
        time.sleep(self.step_s)
        return StepResult(step.index, ok=True, routed=True if step.completes_item else None)


def test_the_supervisor_itself_sends_nothing_after_stop_even_if_the_backend_would_accept(
    board: Board,
) -> None:
    backend = _LeakyBackend(step_s=0.04)
    backend.connect()
    sup, events = _supervisor(backend, board)
    sup.load_plan(make_plan(board))
    sup.run()
    time.sleep(0.06)
    sup.stop()
    t_stop = time.monotonic()
    time.sleep(0.15)
    assert all(t < t_stop for t, _ in backend.accepted)
    assert len(backend.accepted) == 2
    _assert_valid_chain(events)
    sup.close()


class _BuggyBackend(RecordingBackend):
    def execute(self, step: Step) -> StepResult:
        raise ValueError("a bug")


def test_a_backend_bug_fails_the_run_instead_of_killing_the_worker(board: Board) -> None:
    backend = _BuggyBackend()
    backend.connect()
    sup, events = _supervisor(backend, board)
    sup.load_plan(make_plan(board))
    sup.run()
    assert sup.wait(timeout_s=5) is S.FAILED
    assert "internal error in the backend" in sup.snapshot().reason
    sup.load_plan(make_plan(board))  # the worker is still alive
    _assert_valid_chain(events)
    sup.close()
