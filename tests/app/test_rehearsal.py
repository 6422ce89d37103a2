"""Rehearse in sim: the plan in the simulator through the one runner, before the robot moves
(the GUI's button and ``craft-ui preview --rehearse``)."""

from __future__ import annotations

import contextlib
import dataclasses
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from craft_ui.app import state as st
from craft_ui.app.app import OperatorApp
from craft_ui.app.cli import PreviewOptions, run_preview
from craft_ui.app.execution.rehearsal import (
    Rehearsal,
    RehearsalOutcome,
    _planned_cable,
    rehearse,
)
from craft_ui.app.panel_plan import step_md
from craft_ui.app.services import load_photo
from craft_ui.board import Board, load_board
from craft_ui.geometry import random_cable_lay
from craft_ui.planner import build_plan_for_board
from craft_ui.planner.build import default_cable_lay
from craft_ui.planner.plan import Plan
from craft_ui.robot.failure import FailureCategory
from craft_ui.robot.runner import RunResult
from craft_ui.robot.supervisor import SupervisorState
from tests.app.conftest import execution_app
from tests.app.test_execution import short_plan


def _result(**kw: Any) -> RunResult:
    base: dict[str, Any] = {
        "routed": (True, True),
        "completion_ratio": 1.0,
        "execution_time_s": 20.4,
        "wall_time_s": 30.0,
        "failure": None,
        "failure_category": None,
        "steps_done": 31,
        "steps_total": 31,
        "state": SupervisorState.DONE,
    }
    return RunResult(**{**base, **kw})


@pytest.fixture(scope="module")
def clip_plan() -> tuple[Board, Plan]:
    board = load_board("tier1_clip")
    return board, build_plan_for_board(board, board.route(None))


def test_the_rehearsal_lays_the_cable_where_the_plan_was_made_from(
    clip_plan: tuple[Board, Plan],
) -> None:
    board, _ = clip_plan
    traced = random_cable_lay(board, 3)
    plan = build_plan_for_board(board, board.route(None), initial_cable=traced)
    np.testing.assert_allclose(_planned_cable(board, plan, None), traced)  # type: ignore[arg-type]
    # A plan made from no trace (the straight default lay, through the fixtures) has no
    # cable to lay: the rehearsal plans again on the simulator's own.
    blind = build_plan_for_board(board, board.route(None))
    assert np.allclose(blind.inputs.initial_cable_xy_m, default_cable_lay(board))  # type: ignore[union-attr]
    assert _planned_cable(board, blind, None) is None
    # A trace given (a baseline plan keeps none) wins.
    np.testing.assert_allclose(_planned_cable(board, blind, traced), traced)  # type: ignore[arg-type]


def test_the_prediction_in_words(clip_plan: tuple[Board, Plan]) -> None:
    _, plan = clip_plan
    good = RehearsalOutcome(plan, _result())
    assert good.ok and good.words() == (
        "Rehearsal: all 2 items routed, 31 steps in 20 s of simulated time."
    )
    k = 12
    failed = RehearsalOutcome(
        plan,
        _result(
            routed=(True, False),
            completion_ratio=0.5,
            failure="the gripper closed on nothing",
            failure_category=FailureCategory.GRASP,
            steps_done=k,
            state=SupervisorState.FAILED,
        ),
        replanned=True,
    )
    words = failed.words()
    assert not failed.ok
    s = plan.steps[k]
    assert f"step {k} (item {s.item}, F{s.fixture})" in words
    assert "(wrong or empty grasp): the gripper closed on nothing" in words
    assert "1 of 2 items routed before it" in words
    assert "planned again on the simulator's cable" in words


@pytest.mark.slow  # a whole simulated run
def test_a_rehearsal_of_a_traced_plan_routes_the_board(clip_plan: tuple[Board, Plan]) -> None:
    board, _ = clip_plan
    traced = random_cable_lay(board, 3)
    plan = build_plan_for_board(board, board.route(None), initial_cable=traced)
    runners: list[Any] = []
    outcome = rehearse(board, plan, on_runner=runners.append)
    assert len(runners) == 1 and not outcome.replanned
    assert outcome.plan is plan
    assert outcome.ok, outcome.words()
    assert outcome.result.steps_done == len(plan.steps)
    # The cable after every step, for the timeline: it ends routed, so it moved.
    cables = outcome.cable_after_step_m
    assert len(cables) == len(plan.steps) and all(c is not None for c in cables)
    first, last = cables[0], cables[-1]
    assert first is not None and last is not None
    assert float(np.max(np.linalg.norm(last - first, axis=1))) > 0.05


def _until(condition: Callable[[], bool], bound_s: float = 20.0) -> None:
    """Wait for ``condition``; the bound only ends a test that would otherwise hang."""
    deadline = time.monotonic() + bound_s
    while not condition():
        assert time.monotonic() < deadline, "the condition never came"
        time.sleep(0.005)


class _Scripted:
    """A rehearsal run that returns a given outcome once released."""

    def __init__(self, outcome: RehearsalOutcome) -> None:
        self.outcome = outcome
        self.release = threading.Event()
        self.calls: list[tuple[Plan, Any]] = []

    def __call__(self, board: Board, plan: Plan, **kw: Any) -> RehearsalOutcome:
        self.calls.append((plan, kw.get("cable_xy_m")))
        assert self.release.wait(30)
        return self.outcome


@contextlib.contextmanager
def _panel(board: Board, rehearsal: Rehearsal) -> Iterator[Any]:
    services = st.Services(plan=short_plan, load_photo=load_photo, trace=None)
    with execution_app(board, services, backend_kind="sim", factories={}, rehearsal=rehearsal) as p:
        yield p


def test_the_rehearse_button_runs_the_current_plan_and_shows_the_prediction(board: Board) -> None:
    services_plan = short_plan(board, board.route(None), None)
    failure = _result(
        routed=(True, False, False),
        failure="the gripper closed on nothing",
        failure_category=FailureCategory.GRASP,
        steps_done=1,
        steps_total=3,
        state=SupervisorState.FAILED,
    )
    scripted = _Scripted(RehearsalOutcome(services_plan, failure))
    with _panel(board, Rehearsal(scripted)) as panel:
        panel.draw(panel.session.view())
        assert panel.rehearse_button.disabled  # no plan yet
        panel.app.enqueue(st.RequestPlan())
        panel.app.wait_idle()
        plan = panel.app.state.plan
        assert plan is not None
        panel.draw(panel.session.view())
        assert not panel.rehearse_button.disabled
        panel.rehearse_button.value = True  # a click
        _until(lambda: bool(scripted.calls))
        assert scripted.calls[0][0] is plan
        panel.draw(panel.session.view())
        assert "Rehearsing in the simulator" in panel.rehearse_md.content
        assert panel.rehearse_button.disabled and not panel.rehearse_cancel.disabled
        scripted.release.set()
        panel.rehearsal.wait(30)
        panel.draw(panel.session.view())
        md = panel.rehearse_md.content
        assert "predicts a failure at step 1" in md and "wrong or empty grasp" in md
        # Per item: routed, where it fails, what it does not reach.
        s1 = services_plan.steps[1]
        assert s1.item == 2
        assert "| 1 | F1 | ✓ routed |" in md
        assert f"| 2 | F{s1.fixture} | ✗ fails here |" in md
        assert "| 3 |" in md and "· not reached |" in md
        assert panel.rehearse_cancel.disabled and not panel.rehearse_button.disabled
        # The timeline shows the prediction at the failing step.
        panel.app.wait_idle()
        pr = panel.app.state.prediction
        assert pr is not None and pr.plan is plan and pr.fail_step == 1
        panel.app.enqueue(st.SetStep(1))
        panel.app.wait_idle()
        assert "predicts the failure at this step" in step_md(panel.app.state)
        # Another route planned: the prediction is for an earlier plan, and says so.
        panel.app.enqueue(st.SetRouteText("0, -1, +2"))
        panel.app.enqueue(st.RequestPlan())
        panel.app.wait_idle()
        assert panel.app.state.plan is not None and panel.app.state.plan is not plan
        panel.draw(panel.session.view())
        assert "for an earlier plan" in panel.rehearse_md.content


def test_preview_rehearse_prints_the_prediction_and_exits_1_on_a_predicted_failure(
    photo_board: Board, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from craft_ui.app.execution import rehearsal

    seen: list[Any] = []

    def predicted(board: Board, plan: Plan, *, cable_xy_m: Any = None) -> RehearsalOutcome:
        seen.append(cable_xy_m)
        return RehearsalOutcome(
            plan,
            _result(
                routed=(False, False),
                failure="the left arm cannot follow its path",
                failure_category=FailureCategory.UNREACHABLE,
                steps_done=2,
                state=SupervisorState.FAILED,
            ),
        )

    monkeypatch.setattr(rehearsal, "rehearse", predicted)
    assert photo_board.source_dir is not None
    options = PreviewOptions(
        output=str(tmp_path / "plain.png"), board=str(photo_board.source_dir / "board.json")
    )
    assert run_preview(options) == 0 and not seen
    plain = cv2.imread(options.output)
    options = dataclasses.replace(options, rehearse=True, output=str(tmp_path / "rehearsed.png"))
    assert run_preview(options) == 1
    assert len(seen) == 1
    img = cv2.imread(options.output)
    assert img is not None and plain is not None
    assert img.shape[1] == plain.shape[1] and img.shape[0] > plain.shape[0]  # the banner
    assert img[-5, 5, 2] > img[-5, 5, 1]  # red: a failure


@pytest.mark.slow  # builds a simulated board and runs its first steps
def test_a_rehearsal_under_way_can_be_cancelled(clip_plan: tuple[Board, Plan]) -> None:
    board, _ = clip_plan
    plan = build_plan_for_board(board, board.route(None), initial_cable=random_cable_lay(board, 3))
    r = Rehearsal()
    r.start(board, plan)
    deadline = time.monotonic() + 120  # only ends a test that would otherwise hang
    while r.view().steps_done < 1:
        assert time.monotonic() < deadline and r.view().phase == "running", r.view()
        time.sleep(0.01)
    r.cancel()
    v = r.wait(60)
    assert v.phase == "cancelled" and v.words() == "Rehearsal cancelled."
    assert v.steps_done < len(plan.steps)


def test_before_the_real_robot_runs_a_rehearsal_is_cancelled_or_its_prediction_shown(
    board: Board,
) -> None:
    from craft_ui.robot import yumi_kinematics as yk
    from craft_ui.robot.real import FakeYuMiController
    from tests.app.test_execution import execution_panel

    plan0 = short_plan(board, board.route(None), None)
    scripted = _Scripted(
        RehearsalOutcome(
            plan0,
            _result(
                routed=(False, False, False),
                failure="the gripper closed on nothing",
                failure_category=FailureCategory.GRASP,
                steps_done=0,
                steps_total=3,
                state=SupervisorState.FAILED,
            ),
        )
    )
    with (
        FakeYuMiController(initial_q_rad=yk.READY_RAD) as fake,
        execution_panel(board, fake, rehearsal=Rehearsal(scripted), watchdog_s=2.0) as panel,
    ):
        app = panel.app
        assert isinstance(app, OperatorApp)
        panel.connect_button.value = True
        panel.session.wait_idle()
        # A rehearsal under way when Run is pressed: cancelled, and the robot runs.
        panel.rehearse_button.value = True
        assert panel.rehearsal.view().phase == "running"
        panel.step_button.value = True
        panel.session.wait_idle()
        assert panel.rehearsal.view().phase == "cancelled"
        app.wait_idle()
        assert any(n.title == "Rehearsal cancelled" for n in app.notices)
        sup = panel.session.supervisor
        assert sup is not None
        assert sup.wait(timeout_s=20) is SupervisorState.PAUSED, sup.snapshot().reason
        scripted.release.set()
        panel.rehearsal.wait(30)
        assert panel.rehearsal.view().phase == "cancelled"  # the late result is dropped
        # A finished rehearsal of this plan that predicts a failure is shown once more.
        panel.rehearse_button.value = True
        panel.rehearsal.wait(30)
        assert panel.rehearsal.view().phase == "done"
        panel.resume_button.value = True
        panel.session.wait_idle()
        assert not any(n.title == "Rehearsal predicted a failure" for n in app.notices)
        assert sup.wait(frozenset({SupervisorState.DONE}), timeout_s=20) is (
            SupervisorState.DONE
        ), sup.snapshot().reason
        panel.run_button.value = True  # the same plan again, from its start
        panel.session.wait_idle()
        app.wait_idle()
        warned = [n for n in app.notices if n.title == "Rehearsal predicted a failure"]
        assert len(warned) == 1 and "closed on nothing" in warned[0].body, app.notices
        new = panel.session.supervisor
        assert new is not None and new is not sup  # it ran anyway, as a fresh run
        assert new.wait(frozenset({SupervisorState.DONE}), timeout_s=20) is (
            SupervisorState.DONE
        ), new.snapshot().reason


def test_the_predicted_cable_follows_the_timeline_s_step(board: Board) -> None:
    plan0 = short_plan(board, board.route(None), None)
    a, b = np.zeros((5, 3)), np.ones((5, 3)) * 0.1
    done = RehearsalOutcome(plan0, _result(routed=(True,) * 3), cable_after_step_m=(None, a, b))
    assert done.cable_at(0) is None and done.cable_at(1) is a and done.cable_at(7) is b
    scripted = _Scripted(done)
    scripted.release.set()
    with _panel(board, Rehearsal(scripted)) as panel:
        app = panel.app
        assert isinstance(app, OperatorApp)
        app.enqueue(st.RequestPlan())
        app.wait_idle()
        panel.rehearse_button.value = True
        _until(lambda: bool(scripted.calls))
        panel.rehearsal.wait(30)
        scene = app.server.scene
        node = "/execution/rehearsal/cable"
        app.enqueue(st.SetStep(0))
        app.wait_idle()
        panel.draw(panel.session.view())
        assert scene.get_handle_by_name(node) is None  # no step ended yet
        app.enqueue(st.SetStep(1))
        app.wait_idle()
        panel.draw(panel.session.view())
        at_1 = scene.get_handle_by_name(node)
        assert at_1 is not None
        app.enqueue(st.SetStep(2))
        app.wait_idle()
        panel.draw(panel.session.view())
        at_2 = scene.get_handle_by_name(node)
        assert at_2 is not None and at_2 is not at_1
        # Another plan: the rehearsal is not of it, its cable goes.
        app.enqueue(st.SetRouteText("0, -1, +2"))
        app.enqueue(st.RequestPlan())
        app.wait_idle()
        panel.draw(panel.session.view())
        assert scene.get_handle_by_name(node) is None
