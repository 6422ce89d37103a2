"""With the simulator connected, the GUI shows, traces and plans from the simulator's own
overhead view, so a board edit that changes how the simulated cable settles (one peg off
the route) no longer leaves the cable where the plan never looked."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from craft_ui.app import state as st
from craft_ui.app.app import OperatorApp
from craft_ui.app.execution import ExecutionPanel
from craft_ui.app.services import default_services
from craft_ui.board import Arrangement, Board, Fixture, FixtureType, load_board
from craft_ui.robot.supervisor import SupervisorState
from tests.app.conftest import execution_app

pytestmark = [pytest.mark.slow]

OFF_ROUTE_HOLE = (5, 30)
"""A peg here, on no route, makes the simulated cable settle in another lay than the
photo's: planned from the photo, the follower closes on nothing at step 2."""


def demo_with_off_route_peg() -> Board:
    b = load_board("demo_tier2")
    extra = Fixture(id=b.fixtures.next_id(), type=FixtureType.PEG, hole=OFF_ROUTE_HOLE)
    return b.with_(fixtures=Arrangement((*b.fixtures.fixtures, extra)))


@pytest.fixture
def panel(tmp_path: Path) -> Iterator[ExecutionPanel]:
    sim = pytest.importorskip("craft_ui.robot.sim")  # before mujoco: it picks the renderer
    SimBackend = sim.SimBackend

    board = demo_with_off_route_peg()
    with execution_app(
        board,
        default_services(),
        backend_kind="sim",
        factories={"sim": lambda b, _a: SimBackend(b, seed=0, realtime=False)},
    ) as p:
        yield p


def test_the_sim_runs_what_the_view_shows(panel: ExecutionPanel) -> None:
    app = panel.app
    assert isinstance(app, OperatorApp)
    photo_before = app.state.photo
    assert photo_before is not None
    app.enqueue(st.RequestPlan())
    panel.session.connect("sim", app.state.board)
    panel.session.wait_idle(120)
    assert panel.session.view().connection == "connected", panel.session.view().problem
    # The backend's view reaches the app from the session's thread after the connect.
    deadline = time.monotonic() + 120
    while app.state.photo == photo_before and time.monotonic() < deadline:
        time.sleep(0.05)
    app.wait_idle(120)
    s = app.state
    # The photo is now the simulator's render, with its homography; traced and planned.
    assert s.photo is not None and s.photo != photo_before and "sim_overhead" in s.photo.path.name
    from craft_ui.robot.sim.world import LOOK_IMAGE_SIZE_PX

    assert s.board.camera is not None and s.board.camera.image_size_px == LOOK_IMAGE_SIZE_PX
    assert s.trace is not None and s.trace.status == "complete", s.trace_problem
    assert s.plan is not None
    assert any("simulator's overhead view" in n.body for n in app.notices)
    # The first steps (the initial grasps and the first peg's wrap) find the cable.
    n = 14
    panel.session.run(s.plan, s.board)
    deadline = time.monotonic() + 240
    # Each run is a fresh Runner (the one runner of every execution), made by the run.
    while panel.session.supervisor is None and time.monotonic() < deadline:
        time.sleep(0.05)
    sup = panel.session.supervisor
    assert sup is not None, panel.session.view().problem
    while time.monotonic() < deadline:
        snap = sup.snapshot()
        if snap.next_step >= n or sup.state in (SupervisorState.FAILED, SupervisorState.DONE):
            break
        time.sleep(0.2)
    panel.session.stop("enough steps seen")
    log = " ".join(line.text for line in panel.session.view().log)
    assert "closed on nothing" not in log, log
    assert sup.snapshot().next_step >= n, log
