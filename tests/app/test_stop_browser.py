"""STOP from a real headless Chromium while the GUI is busy: the timeline playing (the scene
redrawn ten times a second) and the GUI loop held up by a long request. STOP, from the
button and from the Escape key (also while typing in a field), must reach the backend
without waiting for the loop.
(How long it takes is measured by ``python -m craft_ui.bench.gui_speed``, not asserted
here: timings on a shared machine are noise.)"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest

from craft_ui.app import state as st
from craft_ui.app import testing as bt
from craft_ui.app.app import OperatorApp
from craft_ui.app.execution import ExecutionPanel
from craft_ui.board import Board
from craft_ui.robot.supervisor import SupervisorState
from tests.app.browser import BROWSER_MARKS
from tests.app.conftest import execution_app
from tests.robot.fakes import RecordingBackend

pytestmark = BROWSER_MARKS


@pytest.fixture
def backend() -> RecordingBackend:
    return RecordingBackend(step_s=60.0)  # a step that is still moving when STOP comes


@pytest.fixture
def panel(
    board: Board, services: st.Services, backend: RecordingBackend
) -> Iterator[ExecutionPanel]:
    with execution_app(
        board,
        services,
        plan_first=True,
        backend_kind="recording",
        factories={"recording": lambda _b, _a: backend},
    ) as p:
        yield p


def _run_a_step(panel: ExecutionPanel) -> None:
    """Connect (or re-arm after STOP) and start the plan: its first step is moving."""
    app = panel.app
    panel.session.connect("recording", app.state.board)
    panel.session.wait_idle()
    assert panel.session.view().connection == "connected", panel.session.view().problem
    panel.session.run(app.state.plan, app.state.board)
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline:
        sup = panel.session.supervisor
        if sup is not None and sup.state is SupervisorState.RUNNING:
            return
        time.sleep(0.02)
    raise AssertionError("the run did not start")


def _hold_the_loop(app: OperatorApp) -> threading.Event:
    """Keep the GUI loop busy until the returned event is set (as a slow request would)."""
    entered, release = threading.Event(), threading.Event()

    def busy() -> None:
        entered.set()
        release.wait(60.0)

    app.call_in_loop(busy)
    assert entered.wait(10.0), "the GUI loop never took the request"
    return release


def _wait_for_stop(backend: RecordingBackend, before: int) -> None:
    deadline = time.monotonic() + 20.0  # generous: software WebGL on a shared machine
    while len(backend.stop_calls) == before and time.monotonic() < deadline:
        time.sleep(0.01)


def test_stop_reaches_the_backend_while_the_gui_is_busy(
    panel: ExecutionPanel, backend: RecordingBackend
) -> None:
    app = panel.app
    assert isinstance(app, OperatorApp) and app.state.plan is not None
    with bt.browser() as b:
        page = bt.OfflinePage(b, app.server.get_port())
        try:
            page.open()
            p: Any = page.page
            p.get_by_role("tab", name="Execution").click()
            stop = p.get_by_role("button", name="STOP (Esc)")
            stop.wait_for()
            box = stop.bounding_box()
            assert box is not None
            route = bt.gui_input(p, "Route")
            for press in ("button", "Escape", "Escape typing"):
                if press == "Escape typing":
                    p.get_by_role("tab", name="Route & plan").click()
                    route.click()
                _run_a_step(panel)
                app.enqueue(st.SetPlaying(True))
                time.sleep(0.5)  # the timeline plays: the scene changes every 100 ms
                release = _hold_the_loop(app)
                try:
                    n = len(backend.stop_calls)
                    if press == "button":
                        # Pressed, not yet released: STOP acts on the press. (A plain mouse
                        # event where the button is: Playwright's own click waits for
                        # animation frames first.)
                        p.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
                        p.mouse.down()
                    elif press == "Escape":
                        p.keyboard.press("Escape")
                    else:
                        route.press("Escape")  # while typing in the route field
                    _wait_for_stop(backend, n)
                    # STOP arrived while the GUI loop was still held up.
                    assert len(backend.stop_calls) > n, f"STOP ({press}) never reached the backend"
                    assert not release.is_set()
                    if press == "button":
                        p.mouse.up()
                finally:
                    release.set()
                sup = panel.session.supervisor
                assert sup is not None
                assert sup.wait(frozenset({SupervisorState.STOPPED}), timeout_s=10.0) is (
                    SupervisorState.STOPPED
                )
                app.enqueue(st.SetPlaying(False))
                app.wait_idle()
                panel.session.wait_idle()
                # Sent on the press, the release's click does not send STOP again.
                stops = [x for x in panel.session.view().log if x.text.startswith("STOP")]
                assert len(stops) == {"button": 1, "Escape": 2, "Escape typing": 3}[press], stops
            assert "Escape" in panel.session.supervisor.snapshot().reason  # type: ignore[union-attr]
        finally:
            page.close()
