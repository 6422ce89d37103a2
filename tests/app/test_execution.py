"""The execution panel on a real viser server, driven without a browser: connect the real
backend to the fake controller (and the simulator), run, STOP, and what the panel shows."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import viser

from craft_ui.app import state as st
from craft_ui.app.app import OperatorApp
from craft_ui.app.execution import (
    ExecutionPanel,
    Rehearsal,
    backend_perception,
)
from craft_ui.app.services import load_photo
from craft_ui.board import Board, Route
from craft_ui.planner import (
    Plan,
    Pose,
    Step,
    difficulty,
)
from craft_ui.planner.plan import Action
from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.backend import Backend
from craft_ui.robot.real import FakeYuMiController
from craft_ui.robot.supervisor import SupervisorState
from tests.app.conftest import execution_app


def short_plan(board: Board, route: Route, trace: object) -> Plan:
    """Three small moves of the right arm, one route item each, over the board's middle."""
    steps = tuple(
        Step(
            index=k,
            arm="right",
            role="lead",
            primitive="unimanual",
            fixture=item.fixture_id,
            item=k + 1,
            phase="G1",
            action="move",
            pose=Pose(0.2 + 0.01 * k, 0.06 + 0.01 * k, 0.10, 0.0),
            speed_m_s=0.1,
            completes_item=True,
            sign=item.sign,
        )
        for k, item in enumerate(route.items[1:4])
    )
    return Plan(str(route), "craft", steps, difficulty(board, route))


@pytest.fixture
def fake() -> Iterator[FakeYuMiController]:
    with FakeYuMiController(initial_q_rad=yk.READY_RAD) as f:
        yield f


@contextlib.contextmanager
def execution_panel(
    board: Board, fake: FakeYuMiController, *, rehearsal: Rehearsal | None = None, **config: Any
) -> Iterator[ExecutionPanel]:
    """An app on ``board`` with the short plan made and the execution panel wired to the
    fake controller's real backend."""
    services = st.Services(plan=short_plan, load_photo=load_photo, trace=None)
    # The fake's backend ignores the address: it wires itself to the fake's ports.
    with execution_app(
        board,
        services,
        plan_first=True,
        backend_kind="real",
        factories={"real": lambda b, _addr: fake.backend(b, **config)},
        rehearsal=rehearsal,
    ) as p:
        yield p


@pytest.fixture
def panel(board: Board, fake: FakeYuMiController) -> Iterator[ExecutionPanel]:
    with execution_panel(board, fake) as p:
        yield p


def _redrawn(panel: ExecutionPanel) -> None:
    panel.draw(panel.session.view())


def test_connect_run_and_watch_progress(panel: ExecutionPanel, fake: FakeYuMiController) -> None:
    app = panel.app
    assert app.state.plan is not None and len(app.state.plan.steps) == 3
    panel.connect_button.value = True  # a click
    panel.session.wait_idle()
    assert panel.session.view().connection == "connected", panel.session.view().problem
    assert fake.rapid_running
    assert "EGM on 127.0.0.1:" in panel.session.view().log[-1].text
    time.sleep(0.1)
    _redrawn(panel)
    assert "connected" in panel.status.content
    assert not panel.run_button.disabled and not panel.stop_button.disabled
    # The live robot is drawn at the measured joints, the home robot hidden.
    assert app.server.scene.get_handle_by_name("/execution/robot/g0") is not None or (
        app.server.scene.get_handle_by_name("/execution/robot/sticks") is not None
    )
    home = app.server.scene.get_handle_by_name("/robot")
    assert home is None or not home.visible

    panel.run_button.value = True
    panel.session.wait_idle()
    sup = panel.session.supervisor
    assert sup is not None
    assert sup.wait(frozenset({SupervisorState.DONE, SupervisorState.FAILED}), timeout_s=30) is (
        SupervisorState.DONE
    ), sup.snapshot().reason
    time.sleep(2 * panel.refresh_s)
    _redrawn(panel)
    assert panel.progress.value == 100.0
    assert "State **done**" in panel.status.content
    assert "robot time in steps" in panel.status.content
    assert "completion not checked" in panel.status.content
    # The real robot cannot see the cable: every item is done but unchecked.
    assert panel.fixtures.content.count("done, not checked") == 3
    assert "all 3 steps sent" in panel.log.content
    tcp = panel.session.view().robot
    assert tcp is not None
    assert math.dist(tcp.arms["right"].tcp.xyz, (0.22, 0.08, 0.10)) < 2e-3
    assert app.server.scene.get_handle_by_name("/execution/status/item1") is not None


def test_stop_halts_the_run_and_refuses_until_reconnected(
    panel: ExecutionPanel, fake: FakeYuMiController
) -> None:
    panel.connect_button.value = True
    panel.session.wait_idle()
    panel.run_button.value = True
    panel.session.wait_idle()
    sup = panel.session.supervisor
    assert sup is not None
    deadline = time.monotonic() + 10
    while sup.snapshot().state is not SupervisorState.RUNNING and time.monotonic() < deadline:
        time.sleep(0.005)
    time.sleep(0.2)
    panel.stop_button.value = True  # STOP does not queue: it acts on the clicking thread
    t_stop = time.monotonic()
    assert sup.state is SupervisorState.STOPPED
    backend = panel.session.backend
    assert backend is not None
    sent = backend.commands_sent  # type: ignore[attr-defined]
    time.sleep(0.2)
    assert backend.commands_sent == sent  # type: ignore[attr-defined]
    assert all(c.time_s < t_stop + 0.01 for c in fake.commands("right"))
    _redrawn(panel)
    assert "STOPPED" in panel.status.content
    assert panel.run_button.disabled and panel.step_button.disabled
    assert "STOP" in panel.log.content
    panel.run_button.value = True  # refused, with a reason in the log
    panel.session.wait_idle()
    assert "press Connect to re-arm" in panel.session.view().log[-1].text
    panel.connect_button.value = True
    panel.session.wait_idle()
    panel.step_button.value = True
    panel.session.wait_idle()
    sup = panel.session.supervisor
    assert sup is not None
    assert sup.wait(timeout_s=20) is SupervisorState.PAUSED
    assert sup.snapshot().next_step == 1


def test_a_controller_that_is_not_there_is_reported(board: Board, panel: ExecutionPanel) -> None:
    from craft_ui.robot.real import YuMiBackend, YuMiConfig

    with FakeYuMiController() as gone:
        port = gone.rws_port
    panel.session.factories["real"] = lambda b, _a: YuMiBackend(
        b, YuMiConfig(rws_port=port, egm_ports={"left": 0, "right": 0}, rws_timeout_s=0.3)
    )
    panel.connect_button.value = True
    panel.session.wait_idle()
    view = panel.session.view()
    assert view.connection == "failed"
    assert "cannot reach the controller" in (view.problem or "")
    _redrawn(panel)
    assert "not connected" in panel.status.content
    app = panel.app
    assert isinstance(app, OperatorApp)  # the panel holds the app as its narrow ExtensionHost
    app.wait_idle()
    assert any(n.color == "red" and "cannot reach" in n.body for n in app.notices)


def test_the_escape_hotkey_is_registered_for_stop(panel: ExecutionPanel) -> None:
    assert panel.stop_command.hotkey == "escape"


def test_with_the_simulator_the_routed_checks_and_the_cable_show(
    board: Board, panel: ExecutionPanel
) -> None:
    pytest.importorskip("mujoco")
    from craft_ui.app.execution import DEFAULT_FACTORIES

    panel.session.factories["sim"] = DEFAULT_FACTORIES["sim"]
    panel.kind.value = "sim"
    panel.connect_button.value = True
    panel.session.wait_idle()
    assert panel.session.view().connection == "connected", panel.session.view().problem
    app = panel.app
    assert isinstance(app, OperatorApp)
    app.wait_idle(60)  # the plan made again from the simulator's view
    panel.run_button.value = True
    panel.session.wait_idle()
    sup = panel.session.supervisor
    assert sup is not None
    # Moving in the air routes nothing: the run stops at the first routed check.
    assert sup.wait(frozenset({SupervisorState.DONE, SupervisorState.FAILED}), timeout_s=60) is (
        SupervisorState.FAILED
    )
    time.sleep(2 * panel.refresh_s)
    _redrawn(panel)
    assert "✗ NOT routed" in panel.fixtures.content
    assert "simulated time" in panel.status.content
    assert panel.app.server.scene.get_handle_by_name("/execution/cable") is not None


def test_overhead_refiner_moves_the_follower_grasp_onto_the_imaged_cable(board: Board) -> None:
    import numpy as np

    from craft_ui.annotate import render_overhead
    from craft_ui.robot.runner import overhead_grasp_refiner

    r = render_overhead(board)
    line = r.truth.centreline_board_m
    k = len(line) // 2
    on_cable = line[k]
    tangent = line[k + 1] - line[k - 1]
    normal = np.array([-tangent[1], tangent[0]]) / np.linalg.norm(tangent)
    predicted = on_cable + 0.012 * normal  # the plan's guess, 12 mm beside the cable
    x, y = float(predicted[0]), float(predicted[1])
    phases: list[tuple[Action, float]] = [("move", 0.05), ("move", 0.02), ("grip", 0.02)]
    steps = [
        Step(k2, "right", "follow", "bimanual", 3, 3, "Gt3", act, Pose(x, y, z, 0.0), 0.1)
        for k2, (act, z) in enumerate(phases)
    ]
    refine = overhead_grasp_refiner(board, lambda: (r.image_rgb, r.truth.camera))
    out = list(refine(steps))
    assert [(s.index, s.action, s.pose.z_m) for s in out] == [
        (s.index, s.action, s.pose.z_m) for s in steps
    ]
    xy = np.array([out[0].pose.x_m, out[0].pose.y_m])
    assert np.min(np.linalg.norm(line - xy, axis=1)) < 0.003
    # The pose yaw is the cable direction (modulo π: the jaws are symmetric).
    cable_yaw = math.atan2(tangent[1], tangent[0])
    assert abs(math.remainder(out[0].pose.yaw_rad - cable_yaw, math.pi)) < math.radians(10)
    assert len({(s.pose.x_m, s.pose.y_m, s.pose.yaw_rad) for s in out}) == 1


def test_a_new_plan_during_a_paused_run_is_refused(panel: ExecutionPanel, board: Board) -> None:

    panel.connect_button.value = True
    panel.session.wait_idle()
    panel.step_button.value = True
    panel.session.wait_idle()
    sup = panel.session.supervisor
    assert sup is not None and sup.wait(timeout_s=20) is SupervisorState.PAUSED
    plan = panel.app.state.plan
    assert plan is not None
    panel.session.run(dataclasses.replace(plan), board)  # an edited, re-planned route
    panel.session.wait_idle()
    assert "plan changed during the paused run" in panel.session.view().log[-1].text
    assert sup.state is SupervisorState.PAUSED
    panel.resume_button.value = True
    panel.session.wait_idle()
    assert sup.wait(frozenset({SupervisorState.DONE}), timeout_s=20) is SupervisorState.DONE


def test_preflight_refuses_a_plan_with_an_unreachable_step(
    panel: ExecutionPanel, board: Board
) -> None:

    panel.connect_button.value = True
    panel.session.wait_idle()
    plan = panel.app.state.plan
    assert plan is not None
    far = dataclasses.replace(plan.steps[2], pose=Pose(0.9, -0.5, 0.05, 0.0))
    bad = dataclasses.replace(plan, steps=(*plan.steps[:2], far))
    panel.session.run(bad, board)
    panel.session.wait_idle()
    log = [ln.text for ln in panel.session.view().log]
    assert any("preflight: step 2:" in t and "nothing was sent" in t for t in log), log
    sup = panel.session.supervisor
    assert sup is not None and sup.state is SupervisorState.PLANNED
    assert sup.snapshot().next_step == 0


def test_stop_while_the_backend_is_being_made_gives_the_connect_up(
    panel: ExecutionPanel, fake: FakeYuMiController
) -> None:
    import threading

    release = threading.Event()
    made: list[Backend] = []

    def slow_factory(b: Board, _a: str) -> Backend:
        release.wait(5.0)
        made.append(fake.backend(b))
        return made[-1]

    panel.session.factories["real"] = slow_factory
    panel.connect_button.value = True
    _until(lambda: panel.session.view().connection == "connecting")
    panel.stop_button.value = True  # while the connect is still under way
    assert panel.session.view().connection == "failed"  # seen at once
    release.set()
    panel.session.wait_idle()
    view = panel.session.view()
    assert view.connection == "failed" and not view.armed and "STOP" in (view.problem or "")
    assert panel.session.backend is None and not fake.rapid_running
    panel.run_button.value = True
    panel.session.wait_idle()
    assert "no robot connected" in panel.session.view().log[-1].text


def test_stop_during_a_connect_stuck_in_a_hanging_rws_call_returns_control_at_once(
    board: Board, fake: FakeYuMiController
) -> None:
    with execution_panel(board, fake, rws_timeout_s=60.0) as panel:
        fake.hang_rws()
        panel.connect_button.value = True
        _until(lambda: fake.hanging_rws_requests > 0)
        panel.stop_button.value = True
        # The connect is given up before RWS would time out (60 s): the session's queue
        # is free again well within the bound.
        panel.session.wait_idle(timeout_s=20.0)
        view = panel.session.view()
        assert view.connection == "failed" and "STOP" in (view.problem or "")
        fake.release_rws()
        panel.connect_button.value = True
        panel.session.wait_idle(timeout_s=20.0)
        assert panel.session.view().connection == "connected", panel.session.view().problem
        assert panel.session.view().armed


def _until(condition: Callable[[], bool], bound_s: float = 20.0) -> None:
    """Wait for ``condition``; the bound only ends a test that would otherwise hang."""
    deadline = time.monotonic() + bound_s
    while not condition():
        assert time.monotonic() < deadline, "the condition never came"
        time.sleep(0.005)


def test_a_backend_s_runs_see_through_its_camera_or_run_blind(
    board: Board, fake: FakeYuMiController, tmp_path: Path
) -> None:
    from craft_ui.annotate import render_overhead
    from craft_ui.robot.real.camera import FolderImageSource, OverheadView

    blind = fake.backend(board)
    try:
        p = backend_perception("real", blind)
        assert p.capture is None and p.cable is None  # its grasps stay as planned
    finally:
        blind.close()
    r = render_overhead(board)
    cv2.imwrite(str(tmp_path / "a.png"), cv2.cvtColor(r.image_rgb, cv2.COLOR_RGB2BGR))
    view = OverheadView(board, FolderImageSource(tmp_path, board, r.truth.camera))
    seeing = fake.backend(board, view=view)
    try:
        p = backend_perception("real", seeing)
        assert p.capture is not None and p.cable is not None
        rgb, camera = p.capture()
        assert rgb.shape == r.image_rgb.shape and camera == r.truth.camera
        line = r.truth.centreline_board_m
        seen = p.cable()
        assert (
            np.median(np.min(np.linalg.norm(seen[:, None, :2] - line[None], axis=2), axis=1))
            < 0.004
        )
    finally:
        seeing.close()


def test_only_the_browser_holding_control_may_drive_the_robot(panel: ExecutionPanel) -> None:
    app = panel.app
    assert isinstance(app, OperatorApp)
    app.enqueue(st.TakeControl(client_id=5))
    app.wait_idle()
    calls: list[int | None] = []
    guarded = panel._guarded(calls.append)
    guarded(viser.GuiEvent(client=None, client_id=6, target=panel.connect_button))
    app.wait_idle()
    assert calls == []
    assert any(n.title == "Not yours to drive" and n.client_id == 6 for n in app.notices)
    guarded(viser.GuiEvent(client=None, client_id=5, target=panel.connect_button))
    assert calls == [5]


def test_one_toast_per_failure(panel: ExecutionPanel) -> None:
    from craft_ui.app.execution import LogLine

    app = panel.app
    assert isinstance(app, OperatorApp)
    # A failed step is logged as the step's failure, then as the run's transition.
    panel._notify_errors(LogLine(1.0, "error", "step 2 failed: the gripper closed on nothing"))
    panel._notify_errors(
        LogLine(1.1, "error", "running → failed: step 2 failed: the gripper closed on nothing")
    )
    panel._notify_errors(LogLine(1.2, "error", "another failure"))
    app.wait_idle()
    toasts = [n for n in app.notices if n.title == "Execution"]
    assert [n.body for n in toasts] == [
        "step 2 failed: the gripper closed on nothing",
        "another failure",
    ]


def test_from_abb_home_the_run_moves_to_the_ready_pose_and_preflights_from_there(
    board: Board,
) -> None:
    # A YuMi after power-on stands at ABB's home pose, where the plan's first step has no
    # safe path: the run must move both arms to the ready pose first, checked before.
    with FakeYuMiController(seed=2) as home:
        for arm in ("left", "right"):
            np.testing.assert_allclose(home.joints(arm), yk.HOME_RAD[arm], atol=1e-9)  # type: ignore[index]
        with execution_panel(board, home, ready_speed_fraction=0.5, watchdog_s=2.0) as panel:
            panel.connect_button.value = True
            panel.session.wait_idle()
            view = panel.session.view()
            assert view.connection == "connected", view.problem
            assert view.ready_move is not None and view.ready_move.needed
            assert any("away from the ready pose" in ln.text for ln in view.log)
            _redrawn(panel)
            scene = panel.app.server.scene
            assert scene.get_handle_by_name("/execution/ready_move/left") is not None
            panel.run_button.value = True
            panel.session.wait_idle(timeout_s=120)
            sup = panel.session.supervisor
            assert sup is not None, panel.session.view().log[-3:]
            assert sup.wait(frozenset({SupervisorState.DONE, SupervisorState.FAILED}), 60) is (
                SupervisorState.DONE
            ), sup.snapshot().reason
            view = panel.session.view()
            assert view.ready_move is None and view.result is not None
            assert view.result.ready_s > 0 and view.result.failure is None
            log = [ln.text for ln in view.log]
            assert any("moved to the ready pose" in t for t in log), log
            _redrawn(panel)
            assert scene.get_handle_by_name("/execution/ready_move/left") is None


def test_a_fault_of_the_idle_arm_stops_the_run_and_the_status_names_it(
    panel: ExecutionPanel, fake: FakeYuMiController
) -> None:
    panel.connect_button.value = True
    panel.session.wait_idle()
    panel.step_button.value = True  # the right arm's first step
    panel.session.wait_idle()
    sup = panel.session.supervisor
    assert sup is not None and sup.wait(timeout_s=20) is SupervisorState.PAUSED
    fake.silence_arm("left")  # the plan moves only the right arm
    panel.resume_button.value = True
    panel.session.wait_idle()
    assert sup.wait(frozenset({SupervisorState.DONE, SupervisorState.FAILED}), 30) is (
        SupervisorState.FAILED
    )
    view = panel.session.view()
    assert view.result is not None and view.result.fault is not None
    assert view.result.failure_category is not None
    assert view.result.steps_done < view.result.steps_total
    _redrawn(panel)
    assert f"({view.result.failure_category.label})" in panel.status.content
    assert "controller fault" in panel.status.content


class _LiveCamera:
    """A camera that films all the time (as a ``VideoCaptureSource``), counting its frames."""

    live = True

    def __init__(self, board: Board) -> None:
        from craft_ui.annotate import render_overhead

        self.render = render_overhead(board)
        self.frames = 0
        self.closed = False

    def capture(self) -> Any:
        from craft_ui.robot.real.camera import OverheadImage

        self.frames += 1
        return OverheadImage(
            self.render.image_rgb, self.render.truth.camera, time.monotonic(), f"cam#{self.frames}"
        )

    def close(self) -> None:
        self.closed = True


def test_the_live_camera_image_shows_and_is_refreshed(
    board: Board, fake: FakeYuMiController
) -> None:
    from craft_ui.app.execution.panel import CAMERA_WIDTH_PX
    from craft_ui.robot.real.camera import OverheadView

    camera = _LiveCamera(board)
    view = OverheadView(board, camera)
    with execution_panel(board, fake) as panel:
        panel.session.factories["real"] = lambda b, _a: fake.backend(b, view=view)
        _redrawn(panel)
        assert not panel.camera_image.visible and not panel.camera_folder.visible
        panel.connect_button.value = True
        panel.session.wait_idle()
        assert panel.session.view().connection == "connected", panel.session.view().problem
        seen = camera.frames  # the look on connect, and what the live view took so far
        _until(lambda: camera.frames >= seen + 2)  # the live view keeps taking frames
        frame = panel.session.view().camera
        assert frame is not None
        _redrawn(panel)
        assert panel.camera_image.visible and panel.camera_folder.visible
        shown = panel.camera_image.image
        assert shown.shape[1] == CAMERA_WIDTH_PX
        assert shown.shape[0] == round(frame.rgb.shape[0] * CAMERA_WIDTH_PX / frame.rgb.shape[1])
        assert frame.origin in panel.camera_md.content
        panel.disconnect_button.value = True
        panel.session.wait_idle()
        _redrawn(panel)
        assert not panel.camera_image.visible and not panel.camera_folder.visible
        assert camera.closed  # a device held open would refuse the next connect


def test_a_folder_of_images_is_not_taken_for_display(board: Board, tmp_path: Path) -> None:
    from craft_ui.annotate import render_overhead
    from craft_ui.app.execution.wiring import live_camera
    from craft_ui.robot.real.camera import FolderImageSource, OverheadView

    cv2.imwrite(str(tmp_path / "a.png"), render_overhead(board).image_rgb[:, :, ::-1])
    folder = OverheadView(board, FolderImageSource(tmp_path, board))
    assert not live_camera(folder)  # its images are the run's, one per look
    assert live_camera(OverheadView(board, _LiveCamera(board)))


def test_serve_camera_opens_a_folder_for_the_real_backend_and_is_refused_for_the_sim(
    board: Board, tmp_path: Path
) -> None:
    from craft_ui.annotate import render_overhead
    from craft_ui.app.cli import ServeOptions, _execution_extension
    from craft_ui.app.errors import AppError
    from craft_ui.app.execution.wiring import real_factory
    from craft_ui.robot.real import YuMiBackend
    from craft_ui.robot.real.camera import FolderImageSource

    cv2.imwrite(str(tmp_path / "a.png"), render_overhead(board).image_rgb[:, :, ::-1])
    backend = real_factory(str(tmp_path))(board, "127.0.0.1:1")
    assert isinstance(backend, YuMiBackend) and backend.view is not None
    assert isinstance(backend.view.source, FolderImageSource)
    assert real_factory()(board, "127.0.0.1:1").view is None  # type: ignore[attr-defined]
    options = ServeOptions(backend="sim", controller="127.0.0.1", camera=str(tmp_path))
    with pytest.raises(AppError, match="--camera is for the real backend"):
        _execution_extension(options)
    options = dataclasses.replace(options, backend="real")
    assert _execution_extension(options) is not None


def test_stop_during_the_move_to_the_ready_pose_holds_and_no_step_runs(board: Board) -> None:
    with (
        FakeYuMiController(seed=2) as home,
        execution_panel(board, home, ready_speed_fraction=0.1, watchdog_s=2.0) as panel,
    ):
        panel.connect_button.value = True
        panel.session.wait_idle()
        assert panel.session.view().ready_move is not None
        panel.run_button.value = True
        _until(
            lambda: any(
                not np.allclose(home.joints(a), yk.HOME_RAD[a], atol=1e-3)  # type: ignore[index]
                for a in ("left", "right")
            )
        )
        panel.stop_button.value = True
        panel.session.wait_idle()
        log = [ln.text for ln in panel.session.view().log]
        assert any("STOP pressed during the move to the ready pose" in t for t in log), log
        sup = panel.session.supervisor
        assert sup is not None and sup.state is SupervisorState.STOPPED
        assert sup.snapshot().next_step == 0
        panel.run_button.value = True
        panel.session.wait_idle()
        assert "press Connect to re-arm" in panel.session.view().log[-1].text


def test_a_stop_as_the_connect_ends_is_not_undone_by_arming(
    board: Board, fake: FakeYuMiController
) -> None:
    from craft_ui.app.execution import ExecutionSession
    from craft_ui.robot.runner import Perception

    session: list[ExecutionSession] = []

    def stop_while_wiring(_kind: str, _backend: Backend) -> Perception:
        session[0].stop("STOP pressed just as the connect ended")
        return Perception()

    s = ExecutionSession({"real": lambda b, _a: fake.backend(b)}, perceptions=stop_while_wiring)
    session.append(s)
    try:
        s.connect("real", board)
        s.wait_idle()
        view = s.view()
        assert view.connection == "connected" and not view.armed
        s.run(short_plan(board, board.route(None), None), board)
        s.wait_idle()
        assert "press Connect to re-arm" in s.view().log[-1].text
    finally:
        s.close()


def test_draws_of_the_panel_do_not_interleave(panel: ExecutionPanel) -> None:
    # The refresh thread draws while a caller may ask for a draw now; a draw marks what it
    # drew before drawing it, so one interleaved with another skips what is not drawn yet.
    import threading

    inside, release = threading.Event(), threading.Event()
    drawing: list[int] = []
    real_draw = panel.live.draw

    def slow_draw(view: Any, board: Board) -> None:
        drawing.append(1)
        inside.set()
        release.wait(5.0)
        real_draw(view, board)
        drawing.pop()

    panel.live.draw = slow_draw  # type: ignore[method-assign]
    view = panel.session.view()
    first = threading.Thread(target=panel.draw, args=(view,))
    first.start()
    assert inside.wait(5.0)
    second = threading.Thread(target=panel.draw, args=(view,))
    second.start()
    second.join(0.3)
    assert len(drawing) == 1, "a second draw ran while the first was still drawing"
    release.set()
    first.join(5.0)
    second.join(5.0)
    assert not first.is_alive() and not second.is_alive()
