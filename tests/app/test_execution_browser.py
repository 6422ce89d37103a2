"""The execution panel in a real headless Chromium: connect to the fake controller, run,
and STOP with the Escape key. Screenshots go to test-artifacts/."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest

from craft_ui.app import testing as bt
from craft_ui.app.execution import ExecutionPanel
from craft_ui.board import Board
from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.real import FakeYuMiController
from craft_ui.robot.supervisor import SupervisorState
from tests.app.browser import ARTIFACTS, BROWSER_MARKS
from tests.app.test_execution import execution_panel

pytestmark = BROWSER_MARKS


@pytest.fixture
def panel(board: Board) -> Iterator[ExecutionPanel]:
    with FakeYuMiController(initial_q_rad=yk.READY_RAD) as fake, execution_panel(board, fake) as p:
        yield p


def test_escape_stops_a_run_from_the_browser(panel: ExecutionPanel) -> None:
    with bt.browser() as b:
        page = bt.OfflinePage(b, panel.app.server.get_port())
        page.open()
        try:
            p = page.page
            p.get_by_text("Execution", exact=True).click()
            p.get_by_role("button", name="Connect", exact=True).click()
            deadline = time.monotonic() + 15
            while panel.session.view().connection != "connected" and time.monotonic() < deadline:
                time.sleep(0.05)
            assert panel.session.view().connection == "connected", panel.session.view().problem
            p.get_by_role("button", name="Run", exact=True).click()
            sup = None
            while time.monotonic() < deadline:
                sup = panel.session.supervisor
                if sup is not None and sup.state is SupervisorState.RUNNING:
                    break
                time.sleep(0.02)
            assert sup is not None and sup.state is SupervisorState.RUNNING
            time.sleep(0.3)
            p.mouse.click(300, 400)  # focus the page (the 3D view), not a text field
            p.keyboard.press("Escape")
            while sup.state is not SupervisorState.STOPPED and time.monotonic() < deadline:
                time.sleep(0.02)
            assert sup.state is SupervisorState.STOPPED
            assert "Escape" in sup.snapshot().reason
            p.wait_for_function("() => document.body.innerText.includes('STOPPED')", timeout=10_000)
            ARTIFACTS.mkdir(exist_ok=True)
            p.screenshot(path=str(ARTIFACTS / "execution_stopped.png"))
        finally:
            page.close()


def test_rehearse_in_sim_from_the_browser_shows_the_prediction(board: Board) -> None:
    from craft_ui.app.execution import Rehearsal, RehearsalOutcome
    from craft_ui.robot.failure import FailureCategory
    from tests.app.test_rehearsal import _result

    asked: list[object] = []

    def predicted(_board: Board, plan: object, **_kw: object) -> RehearsalOutcome:
        asked.append(plan)
        return RehearsalOutcome(
            plan,  # type: ignore[arg-type]
            _result(
                routed=(True, False, False),
                failure="the gripper closed on nothing",
                failure_category=FailureCategory.GRASP,
                steps_done=1,
                steps_total=3,
                state=SupervisorState.FAILED,
            ),
        )

    with (
        FakeYuMiController(initial_q_rad=yk.READY_RAD) as fake,
        execution_panel(board, fake, rehearsal=Rehearsal(predicted)) as panel,
        bt.browser() as b,
    ):
        page = bt.OfflinePage(b, panel.app.server.get_port())
        page.open()
        try:
            p = page.page
            p.get_by_text("Execution", exact=True).click()
            p.get_by_role("button", name="Rehearse in sim", exact=True).click()
            p.wait_for_function(
                "() => document.body.innerText.includes('predicts a failure at step 1')",
                timeout=20_000,
            )
            assert asked == [panel.app.state.plan]
            assert "wrong or empty grasp" in p.inner_text("body")
            # No robot was connected, and none moved.
            assert panel.session.view().connection == "disconnected"
            ARTIFACTS.mkdir(exist_ok=True)
            p.get_by_text("Rehearse in sim", exact=True).first.scroll_into_view_if_needed()
            p.screenshot(path=str(ARTIFACTS / "rehearsal.png"))
        finally:
            page.close()
