"""The real backend's safe start and its faults against a fake controller that starts as a YuMi
does after power-on: at ABB's calibration pose, grippers not calibrated.

Connect (calibration), the move to ready, STOP during connect, one arm's EGM going silent,
a hanging RWS, RWS sessions. No assertion depends on how fast the machine is: waits are for
conditions, and the one duration checked (stop() with RWS hanging) is bounded by a timeout
far above it.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from craft_ui.board import Board, load_board
from craft_ui.planner.plan import ARMS, Arm, Pose, Step
from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.backend import BackendError, StepResult
from craft_ui.robot.real import (
    ControllerError,
    FakeYuMiController,
    SGCommand,
    StoppedWhileConnecting,
    YuMiBackend,
)
from craft_ui.robot.runner import MovesToReady, ReportsFault, Runner

FAST_READY: dict[str, Any] = {"ready_speed_fraction": 0.5}


@pytest.fixture(scope="module")
def board() -> Board:
    return load_board(None)


@pytest.fixture
def fake() -> Iterator[FakeYuMiController]:
    with FakeYuMiController(seed=2) as f:  # ABB home, grippers not calibrated
        yield f


def _until(condition: Callable[[], bool], bound_s: float = 10.0) -> None:
    """Wait for ``condition``; the bound only ends a test that would otherwise hang."""
    deadline = time.monotonic() + bound_s
    while not condition():
        assert time.monotonic() < deadline, "the condition never came"
        time.sleep(0.005)


def _move(
    index: int, xyz: tuple[float, float, float], arm: Arm = "right", speed_m_s: float = 0.1
) -> Step:
    return Step(index, arm, "lead", "unimanual", 1, 1, "G1", "move", Pose(*xyz, 0.0), speed_m_s)


def test_connect_at_abb_home_calibrates_both_grippers_and_the_move_to_ready_gets_there(
    fake: FakeYuMiController, board: Board
) -> None:
    robot = fake.backend(board, rws_timeout_s=0.5, watchdog_s=2.0, **FAST_READY)
    try:
        assert isinstance(robot, MovesToReady) and isinstance(robot, ReportsFault)
        robot.connect()
        assert [c[:2] for c in fake.sg_commands] == [
            ("left", SGCommand.CALIBRATE),
            ("right", SGCommand.CALIBRATE),
        ]
        assert fake.gripper_calibrated("left") and fake.gripper_calibrated("right")
        for arm in ("left", "right"):
            np.testing.assert_allclose(fake.joints(arm), yk.HOME_RAD[arm], atol=1e-9)  # type: ignore[index]
        # From ABB home the plan's first target has no straight path; the move to ready
        # is checked and previewed before it runs.
        move = robot.ready_move()
        assert move.needed and move.duration_s > 0
        assert set(move.tcp_path_robot_m) == {"left", "right"}
        assert len(move.samples_rad["left"]) == len(move.samples_rad["right"])
        result = robot.move_to_ready(move)
        assert result.ok, result.failure
        for arm in ("left", "right"):
            np.testing.assert_allclose(fake.joints(arm), yk.READY_RAD[arm], atol=math.radians(0.5))  # type: ignore[index]
        assert not robot.ready_move().needed
        assert robot.move_to_ready().ok  # a no-op there
        assert robot.execute(_move(0, (0.25, 0.12, 0.08))).ok
        # Reconnecting does not calibrate again.
        robot.close()
        robot.connect()
        assert len(fake.sg_commands) == 2
    finally:
        robot.close()


def test_without_a_calibration_status_signal_connect_calibrates_and_waits_for_the_routine(
    fake: FakeYuMiController, board: Board
) -> None:
    fake.calibration_status = False
    robot = fake.backend(board, rws_timeout_s=0.5)
    try:
        robot.connect()
        assert [c[:2] for c in fake.sg_commands] == [
            ("left", SGCommand.CALIBRATE),
            ("right", SGCommand.CALIBRATE),
        ]
    finally:
        robot.close()


def test_a_move_to_ready_that_would_bring_the_arms_together_is_refused_before_it_moves(
    board: Board,
) -> None:
    start: dict[Arm, npt.NDArray[np.float64]] = {arm: yk.READY_RAD[arm].copy() for arm in ARMS}
    for q in start.values():
        q[3] += math.radians(45.0)  # both TCPs a centimetre from the midline
    with FakeYuMiController(initial_q_rad=start, grippers_calibrated=True) as fake:
        robot = fake.backend(board, rws_timeout_s=0.5)
        robot.connect()
        try:
            with pytest.raises(ControllerError, match="move to ready: the arms would come within"):
                robot.ready_move()
            result = robot.move_to_ready()
            assert not result.ok and "jog them apart" in (result.failure or "")
            assert fake.commands("left") == [] or np.allclose(
                fake.joints("left"), start["left"], atol=1e-9
            )
            np.testing.assert_allclose(fake.joints("right"), start["right"], atol=1e-9)
        finally:
            robot.close()


def test_stop_during_connect_holds_and_nothing_is_streamed(
    fake: FakeYuMiController, board: Board
) -> None:
    robot = fake.backend(board, rws_timeout_s=0.5, first_packet_timeout_s=30.0)
    ports = robot.egm_ports
    fake.set_egm_ports({"left": 9, "right": 9})  # connect waits for EGM's first packet
    errors: list[BaseException] = []

    def connect() -> None:
        try:
            robot.connect()
        except BaseException as err:
            errors.append(err)

    t = threading.Thread(target=connect)
    t.start()
    try:
        _until(lambda: fake.rapid_running)
        robot.stop()
        t.join(timeout=10)
        assert not t.is_alive(), "connect did not end on STOP"
        assert len(errors) == 1 and isinstance(errors[0], StoppedWhileConnecting)
        fake.set_egm_ports(ports)  # packets arrive now: still nothing is sent back
        _until(lambda: not fake.rapid_running)
        assert robot.commands_sent == 0
        with pytest.raises(BackendError, match="not connected"):
            robot.execute(_move(0, (0.25, 0.12, 0.08)))
    finally:
        t.join(timeout=10)
        robot.close()


def test_stop_during_the_gripper_calibration_of_connect_holds(
    fake: FakeYuMiController, board: Board
) -> None:
    robot = fake.backend(board, rws_timeout_s=0.5)
    fake.jam_calibration = True
    errors: list[BaseException] = []
    t = threading.Thread(target=lambda: _catch(robot.connect, errors))
    t.start()
    try:
        _until(lambda: any(c[1] == SGCommand.CALIBRATE for c in fake.sg_commands))
        robot.stop()
        t.join(timeout=10)
        assert len(errors) == 1 and isinstance(errors[0], StoppedWhileConnecting)
        sent = robot.commands_sent
        time.sleep(0.05)
        assert robot.commands_sent == sent, "the stream goes on after STOP"
    finally:
        t.join(timeout=10)
        robot.close()


def _catch(fn: Callable[[], None], errors: list[BaseException]) -> None:
    try:
        fn()
    except BaseException as err:
        errors.append(err)


def _ready_robot(board: Board, **config: Any) -> tuple[FakeYuMiController, YuMiBackend]:
    fake = FakeYuMiController(initial_q_rad=yk.READY_RAD, grippers_calibrated=True).start()
    robot = fake.backend(board, rws_timeout_s=0.5, **config)
    robot.connect()
    return fake, robot


def test_one_arm_going_silent_halts_the_other_and_fails_the_step(board: Board) -> None:
    fake, robot = _ready_robot(board)
    try:
        results: list[StepResult] = []
        far = (0.32, 0.06, 0.06)
        step = _move(0, far, speed_m_s=0.05)  # a few seconds long: the fault comes mid-way
        t = threading.Thread(target=lambda: results.append(robot.execute(step)))
        t.start()
        q0 = fake.joints("right")
        _until(lambda: np.max(np.abs(fake.joints("right") - q0)) > 0.02)
        fake.silence_arm("left")
        t.join(timeout=10)
        assert results and not results[0].ok and not results[0].stopped
        assert "left arm" in (results[0].failure or "")
        sent = robot.commands_sent
        time.sleep(0.1)
        assert robot.commands_sent == sent, "the right arm is still streamed"
        tcp = robot.state().arms["right"].tcp
        assert np.linalg.norm(np.array(tcp.xyz) - far) > 0.005, "the right arm ran to its end"
        with pytest.raises(ControllerError, match="left arm"):
            robot.execute(_move(1, (0.25, 0.12, 0.08)))
        assert robot.fault is not None and "left arm" in robot.fault
    finally:
        robot.close()
        fake.close()


def test_connect_right_after_stop_waits_for_that_stop_to_land(board: Board) -> None:
    # STOP stops RAPID on a thread of its own; a reconnect that read RAPID's state before
    # that stop landed found it running, did not start it, and lost EGM when the stop came.
    fake, robot = _ready_robot(board)
    try:
        fake.rapid_stop_lag_s = 0.3
        robot.stop()
        robot.connect()
        assert fake.rapid_running
        r = robot.execute(_move(0, (0.25, 0.12, 0.08)))
        assert r.ok, r.failure
    finally:
        robot.close()
        fake.close()


def test_stop_never_waits_on_a_hanging_rws(board: Board) -> None:
    fake, robot = _ready_robot(board)
    try:
        robot.config = dataclasses.replace(robot.config, rws_timeout_s=30.0)
        fake.hang_rws()
        t0 = time.monotonic()
        robot.stop()
        took = time.monotonic() - t0
        assert fake._rws_hung.is_set()
        assert took < 10.0, f"stop() took {took:.1f} s: it waited on RWS"
        sent = robot.commands_sent
        time.sleep(0.05)
        assert robot.commands_sent == sent
    finally:
        fake.release_rws()
        robot.close()
        fake.close()


def test_a_gripper_command_while_rws_hangs_fails_with_a_clear_reason(board: Board) -> None:
    fake, robot = _ready_robot(board)
    try:
        fake.hang_rws()
        step = dataclasses.replace(_move(0, (0.25, 0.12, 0.08)), action="cage")
        r = robot.execute(step)
        assert not r.ok and "did not answer" in (r.failure or "")
    finally:
        fake.release_rws()
        robot.close()
        fake.close()


def test_every_rws_session_is_logged_out_on_close(board: Board) -> None:
    with FakeYuMiController(initial_q_rad=yk.READY_RAD, grippers_calibrated=True) as fake:
        robot = fake.backend(board, rws_timeout_s=0.5)
        for _ in range(3):
            robot.connect()
            assert fake.open_sessions >= 1
            robot.stop()  # its own short session, logged out when done
            robot.close()
        _until(lambda: fake.open_sessions == 0)
        assert fake.logins >= 3


@pytest.mark.slow  # streams about 6 s of real-time motion
def test_the_runner_moves_to_ready_then_runs_a_plans_first_steps_from_abb_home(
    fake: FakeYuMiController, board: Board
) -> None:
    from craft_ui.planner import build_plan_for_board

    # The watchdog is not what this checks, and 6 s of streaming from the in-process fake
    # stalled past 0.5 s on a loaded 2-core CI run (as the other streaming tests allow).
    robot = fake.backend(board, rws_timeout_s=0.5, watchdog_s=2.0, **FAST_READY)
    robot.connect()
    try:
        plan = build_plan_for_board(board, board.route(None))
        first = dataclasses.replace(plan, steps=plan.steps[:3])
        # From ABB home the preflight refuses the plan's first step.
        assert robot.preflight(first.steps) is not None
        runner = Runner(board, robot)
        result = runner.run(first, timeout_s=60)
        runner.close()
        assert result.failure is None, result.failure
        assert (result.steps_done, result.steps_total) == (3, 3)
        assert result.ready_s > 0
        assert result.routed == (False,) * len(result.routed)  # no item reached in 3 steps
        tcp = robot.state().arms[plan.steps[2].arm].tcp
        np.testing.assert_allclose(tcp.xyz, plan.steps[2].pose.xyz, atol=1e-3)
    finally:
        robot.close()


def test_a_plan_infeasible_from_the_ready_pose_is_refused_before_the_arms_move(
    fake: FakeYuMiController, board: Board
) -> None:
    from craft_ui.planner import build_plan_for_board
    from craft_ui.robot.runner import RunError

    robot = fake.backend(board, rws_timeout_s=0.5)
    robot.connect()
    try:
        plan = build_plan_for_board(board, board.route(None))
        bad = dataclasses.replace(plan.steps[1], pose=Pose(0.45, 0.45, 0.05, 0.0))
        first = dataclasses.replace(plan, steps=(plan.steps[0], bad))
        runner = Runner(board, robot)
        with pytest.raises(RunError, match=r"preflight: step 1: .*nothing was sent"):
            runner.run(first, timeout_s=60)
        runner.close()
        for arm in ARMS:
            np.testing.assert_allclose(fake.joints(arm), yk.HOME_RAD[arm], atol=1e-9)
        assert robot.commands_sent == 0 or all(
            np.allclose(c.q_rad, yk.HOME_RAD["right"], atol=1e-6) for c in fake.commands("right")
        )
    finally:
        robot.close()


def test_stop_ends_a_connect_stuck_in_a_hanging_rws_call_at_once(
    fake: FakeYuMiController, board: Board
) -> None:
    # The RWS timeout is far above the bound the connect is given to end in: a connect
    # that waited for its RWS call to time out would still be running.
    robot = fake.backend(board, rws_timeout_s=60.0)
    fake.hang_rws()
    errors: list[BaseException] = []
    t = threading.Thread(target=lambda: _catch(robot.connect, errors), daemon=True)
    t.start()
    try:
        _until(lambda: fake.hanging_rws_requests > 0)
        robot.stop()
        t.join(timeout=20)
        assert not t.is_alive(), "connect waited for the hanging RWS call"
        assert len(errors) == 1 and isinstance(errors[0], StoppedWhileConnecting)
        assert robot.commands_sent == 0
        # Once RWS answers again, a new connect gets through (after the abandoned one ends).
        fake.release_rws()
        robot.connect()
        assert fake.rapid_running
    finally:
        fake.release_rws()
        t.join(timeout=20)
        robot.close()
