"""The real YuMi backend against the fake controller on 127.0.0.1: streaming, the SmartGripper,
the move to ready, STOP, faults on one arm or the controller, RWS errors and sessions."""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from craft_ui.board import Board, load_board
from craft_ui.planner.plan import ARMS, Action, Arm, Pose, Step
from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.backend import BackendError, GripperState, StepResult
from craft_ui.robot.real import (
    ControllerError,
    FakeYuMiController,
    SGCommand,
    YuMiBackend,
    YuMiConfig,
)
from craft_ui.robot.real.egm import joints_from_egm, joints_to_egm

PERIOD_S = 0.004


@pytest.fixture(scope="module")
def board() -> Board:
    return load_board(None)


@pytest.fixture
def fake() -> Iterator[FakeYuMiController]:
    with FakeYuMiController(seed=1, initial_q_rad=yk.READY_RAD, grippers_calibrated=True) as f:
        yield f


@pytest.fixture
def robot(fake: FakeYuMiController, board: Board) -> Iterator[YuMiBackend]:
    b = fake.backend(board, rws_timeout_s=0.3)
    b.connect()
    yield b
    b.close()


def _move(
    index: int,
    x: float,
    y: float,
    z: float,
    *,
    arm: Arm = "right",
    action: Action = "move",
    yaw_deg: float = 0.0,
    speed: float = 0.15,
) -> Step:
    return Step(
        index,
        arm,
        "lead",
        "unimanual",
        1,
        1,
        "G1",
        action,
        Pose(x, y, z, math.radians(yaw_deg)),
        speed,
    )


def _fault_mid_step(robot: YuMiBackend, fault: Callable[[], None]) -> StepResult:
    """Run a 0.1 m/s move, inject ``fault`` 0.3 s into it, and return the step's result."""
    results: list[StepResult] = []
    t = threading.Thread(
        target=lambda: results.append(robot.execute(_move(0, 0.3, 0.1, 0.06, speed=0.1)))
    )
    t.start()
    time.sleep(0.3)
    fault()
    t.join(timeout=5)
    assert results, "the step did not return after the fault"
    return results[0]


def test_joint_order_and_units_of_the_egm_mapping() -> None:
    q = np.radians(
        [10.0, 20.0, 70.0, 30.0, 40.0, 50.0, 60.0]
    )  # physical order j1 j2 j7 j3 j4 j5 j6
    rax, eax = joints_to_egm(q)
    np.testing.assert_allclose(rax, [10, 20, 30, 40, 50, 60])
    np.testing.assert_allclose(eax, [70])
    np.testing.assert_allclose(joints_from_egm(rax, eax), q)


def test_connect_starts_rapid_and_reports_the_measured_joints(
    fake: FakeYuMiController, robot: YuMiBackend
) -> None:
    assert fake.rapid_running
    st = robot.state()
    assert set(st.arms) == {"left", "right"}
    for arm in ("left", "right"):
        np.testing.assert_allclose(st.arms[arm].joints_rad, fake.joints(arm), atol=1e-9)  # type: ignore[arg-type]
        assert st.arms[arm].gripper is GripperState.OPEN
    assert st.cable_xyz_m is None
    robot.connect()  # idempotent while connected


def test_a_short_plan_streams_to_its_targets(fake: FakeYuMiController, robot: YuMiBackend) -> None:
    targets = [(0.25, 0.12, 0.08), (0.27, 0.14, 0.06)]
    for i, xyz in enumerate(targets):
        r = robot.execute(_move(i, *xyz))
        assert r.ok, r.failure
        assert r.duration_s > 0
        tcp = robot.state().arms["right"].tcp
        np.testing.assert_allclose(tcp.xyz, xyz, atol=1e-3)
    cmds = fake.commands("right")
    assert len(cmds) > 100
    # Every command is within one period's joint-speed budget of the one before.
    q = np.array([c.q_rad for c in cmds])
    assert np.max(np.abs(np.diff(q, axis=0))) < 3.2 * PERIOD_S * 1.01


def test_cage_grip_and_release_drive_the_smartgripper_through_trobsg(
    fake: FakeYuMiController, robot: YuMiBackend
) -> None:
    cage_mm = 2000 * robot.config.cable_radius_m + 3.0
    r = robot.execute(_move(0, 0.25, 0.12, 0.08, action="cage"))
    assert r.ok, r.failure
    # Done means the fingers are there, not that the command was accepted.
    assert fake.gripper_mm("right") == pytest.approx(cage_mm, abs=1.0)
    assert robot.state().arms["right"].gripper is GripperState.CAGE
    r = robot.execute(_move(1, 0.25, 0.12, 0.08, action="grip"))
    assert r.ok, r.failure
    assert fake.gripper_mm("right") == pytest.approx(fake.cable_mm, abs=0.1)
    r = robot.execute(_move(2, 0.25, 0.12, 0.08, action="release"))
    assert r.ok and fake.gripper_mm("right") == pytest.approx(25.0, abs=1.0)
    assert fake.sg_commands == [
        ("right", SGCommand.MOVE_TO, pytest.approx(cage_mm)),
        ("right", SGCommand.GRIP_IN, 0.0),
        ("right", SGCommand.GRIP_OUT, 25.0),
    ]
    # The routine consumed each command; the invented IO signals are gone.
    assert fake.rapid_data[("T_ROB_R", "command_input")] == 0
    assert not any(name.startswith("cmd_Gripper") for name in fake.signals)


@pytest.mark.parametrize("paths", ["name", "device"])
def test_the_gripper_signals_are_found_by_name_or_on_their_device(
    fake: FakeYuMiController, board: Board, paths: str
) -> None:
    fake.signal_paths = paths
    robot = fake.backend(board, rws_timeout_s=0.3)
    robot.connect()
    try:
        r = robot.execute(_move(0, 0.25, 0.12, 0.08, action="cage"))
        assert r.ok, r.failure
        assert fake.sg_commands[-1][:2] == ("right", SGCommand.MOVE_TO)
    finally:
        robot.close()


def test_a_gripper_that_does_not_move_fails_the_step_saying_where_it_stayed(
    fake: FakeYuMiController, board: Board
) -> None:
    robot = fake.backend(board, rws_timeout_s=0.3, gripper_timeout_s=0.3)
    robot.connect()
    try:
        fake.jam_gripper("left")
        r = robot.execute(_move(0, 0.25, 0.3, 0.08, arm="left", action="cage"))
        assert not r.ok
        assert "left gripper's MOVE_TO did not finish" in (r.failure or "")
        assert "25.0 mm" in (r.failure or "")
        r = robot.execute(_move(1, 0.25, 0.3, 0.08, arm="left", action="grip"))
        assert not r.ok and "GRIP_IN" in (r.failure or "")
    finally:
        robot.close()


def test_a_controller_without_the_statemachine_gripper_routine_is_a_clear_error(
    board: Board,
) -> None:
    with FakeYuMiController(initial_q_rad=yk.READY_RAD, statemachine=False) as f:
        b = f.backend(board, rws_timeout_s=0.3)
        with pytest.raises(ControllerError, match="TRobSG/target_position_input"):
            b.connect()
        b.close()


def test_stop_mid_motion_sends_nothing_more_and_halts_within_a_period(
    fake: FakeYuMiController, robot: YuMiBackend
) -> None:
    results = []
    t = threading.Thread(
        target=lambda: results.append(robot.execute(_move(0, 0.3, 0.1, 0.06, speed=0.1)))
    )
    t.start()
    deadline = time.monotonic() + 10
    q0 = fake.joints("right")
    while np.max(np.abs(fake.joints("right") - q0)) < 0.05 and time.monotonic() < deadline:
        time.sleep(0.005)
    assert robot.state().moving
    t_call = time.monotonic()
    robot.stop()
    t_return = time.monotonic()
    sent = robot.commands_sent
    last_tx = robot.last_command_monotonic_s
    assert last_tx is not None and last_tx <= t_return
    time.sleep(0.05)  # a command already in flight lands within a period (more under load)
    q_halted = fake.joints("right")
    time.sleep(0.15)
    t.join(timeout=2)
    assert robot.commands_sent == sent, "a command left after stop() returned"
    np.testing.assert_array_equal(fake.joints("right"), q_halted)
    # The arm's last motion is in the period of the last command it received: halted within
    # one period (both are stamped in that period, a thread switch apart on a loaded machine).
    last_cmd = fake.commands("right")[-1].time_s
    last_motion = fake.last_motion_time("right")
    assert last_motion is not None and last_motion <= last_cmd + fake.period_s
    assert results and results[0].stopped and not results[0].ok
    _until(lambda: not fake.rapid_running)  # RAPID is stopped on a thread of its own
    assert t_return - t_call < robot.config.rws_timeout_s + 0.1
    with pytest.raises(BackendError, match="stopped"):
        robot.execute(_move(1, 0.25, 0.1, 0.06))
    robot.connect()
    assert robot.execute(_move(1, 0.25, 0.1, 0.08)).ok


def test_packet_loss_slows_the_stream_but_the_plan_completes(
    fake: FakeYuMiController, robot: YuMiBackend
) -> None:
    fake.drop_probability = 0.1
    r = robot.execute(_move(0, 0.25, 0.12, 0.08))
    assert r.ok, r.failure
    np.testing.assert_allclose(robot.state().arms["right"].tcp.xyz, (0.25, 0.12, 0.08), atol=1e-3)


def test_a_controller_that_vanishes_mid_step_fails_it_with_a_clear_reason(
    fake: FakeYuMiController, robot: YuMiBackend
) -> None:
    result = _fault_mid_step(robot, fake.vanish)
    assert not result.ok and not result.stopped
    assert "stopped answering" in (result.failure or "")
    with pytest.raises(ControllerError, match="stopped answering"):
        robot.execute(_move(1, 0.25, 0.1, 0.06))
    with pytest.raises(ControllerError, match="did not answer"):
        robot.connect()


def _until(condition: Callable[[], bool], bound_s: float = 10.0) -> None:
    """Wait for ``condition``; the bound only ends a test that would otherwise hang."""
    deadline = time.monotonic() + bound_s
    while not condition():
        assert time.monotonic() < deadline, "the condition never came"
        time.sleep(0.005)


def test_motors_off_mid_step_fails_it_and_reconnect_switches_them_on(
    fake: FakeYuMiController, robot: YuMiBackend
) -> None:
    result = _fault_mid_step(robot, fake.motors_off)
    assert not result.ok
    assert "motors off" in (result.failure or "")
    robot.connect()
    assert fake.ctrl_state == "motoron"
    assert robot.execute(_move(1, 0.25, 0.1, 0.08)).ok


def test_emergency_stop_fails_the_step_and_blocks_connect(
    fake: FakeYuMiController, robot: YuMiBackend
) -> None:
    result = _fault_mid_step(robot, fake.emergency_stop)
    assert not result.ok
    # EGM only falls silent; RWS names the cause.
    assert "emergency stop is pressed" in (result.failure or "")
    with pytest.raises(ControllerError, match="emergency stop"):
        robot.execute(_move(1, 0.25, 0.1, 0.06))
    with pytest.raises(ControllerError, match="emergency stop"):
        robot.connect()


def test_a_guard_stop_is_named_as_such(fake: FakeYuMiController, robot: YuMiBackend) -> None:
    result = _fault_mid_step(robot, fake.guard_stop)
    assert not result.ok and "guard stop" in (result.failure or "")


def test_an_unreachable_target_fails_before_anything_moves(
    fake: FakeYuMiController, robot: YuMiBackend
) -> None:
    q0 = fake.joints("right")
    r = robot.execute(_move(0, 0.9, -0.5, 0.05))
    assert not r.ok and "cannot reach" in (r.failure or "")
    time.sleep(0.05)
    np.testing.assert_array_equal(fake.joints("right"), q0)


def test_a_step_faster_than_the_limit_is_refused(robot: YuMiBackend) -> None:
    r = robot.execute(_move(0, 0.25, 0.12, 0.08, speed=0.5))
    assert not r.ok and "exceeds" in (r.failure or "")


def test_connect_to_nothing_is_a_one_line_error(board: Board) -> None:
    with FakeYuMiController() as f:
        port = f.rws_port
    b = YuMiBackend(
        board, YuMiConfig(rws_port=port, egm_ports={"left": 0, "right": 0}, rws_timeout_s=0.3)
    )
    with pytest.raises(ControllerError, match="cannot reach the controller") as err:
        b.connect()
    assert "\n" not in str(err.value)
    b.close()


def test_manual_mode_is_refused(board: Board) -> None:
    with FakeYuMiController(opmode="MANR") as f:
        b = f.backend(board, rws_timeout_s=0.3)
        with pytest.raises(ControllerError, match="AUTO"):
            b.connect()
        b.close()


def test_no_egm_packets_is_a_clear_error(board: Board) -> None:
    with FakeYuMiController() as f:
        b = f.backend(board, rws_timeout_s=0.3, first_packet_timeout_s=0.2)
        f.set_egm_ports({"left": 9, "right": 9})  # the controller sends elsewhere
        with pytest.raises(ControllerError, match="no EGM packet"):
            b.connect()
        b.close()


def test_execute_before_connect_is_refused(board: Board) -> None:
    b = YuMiBackend(board, YuMiConfig(egm_ports={"left": 0, "right": 0}))
    with pytest.raises(BackendError, match="not connected"):
        b.execute(_move(0, 0.25, 0.1, 0.06))
    b.close()
    b.close()


def test_a_wrong_rws_password_is_a_clear_error(board: Board) -> None:
    with FakeYuMiController(password="secret", grippers_calibrated=True) as f:
        b = f.backend(board, rws_timeout_s=0.3)
        with pytest.raises(ControllerError, match="rejected the RWS login"):
            b.connect()
        b.close()
        good = f.backend(board, rws_timeout_s=0.3, rws_password="secret")
        good.connect()
        assert f.rapid_running
        good.close()


def test_feedback_lag_still_reaches_the_target(
    fake: FakeYuMiController, robot: YuMiBackend
) -> None:
    fake.lag_s = 0.02
    r = robot.execute(_move(0, 0.25, 0.12, 0.08))
    assert r.ok, r.failure
    np.testing.assert_allclose(robot.state().arms["right"].tcp.xyz, (0.25, 0.12, 0.08), atol=1e-3)


@pytest.mark.slow  # streams about 5 s of real-time motion from the ready pose
def test_the_supervisor_runs_the_first_steps_of_a_planned_route(
    fake: FakeYuMiController, robot: YuMiBackend, board: Board
) -> None:
    from craft_ui.planner import build_plan_for_board
    from craft_ui.robot.supervisor import Supervisor, SupervisorState

    plan = build_plan_for_board(board, board.route(None))
    first = dataclasses.replace(plan, steps=plan.steps[:3])  # the follower's approach and grip
    sup = Supervisor(robot, board)
    sup.load_plan(first)
    sup.run()
    assert sup.wait(timeout_s=30) is SupervisorState.DONE, sup.snapshot().reason
    tcp = robot.state().arms[plan.steps[2].arm].tcp
    np.testing.assert_allclose(tcp.xyz, plan.steps[2].pose.xyz, atol=1e-3)
    assert robot.state().arms[plan.steps[2].arm].gripper is GripperState.GRIP
    sup.close()


@pytest.mark.parametrize(
    ("address", "host", "port"),
    [
        ("192.168.125.1", "192.168.125.1", 80),
        ("127.0.0.1:8081", "127.0.0.1", 8081),
        (" yumi:80 ", "yumi", 80),
    ],
)
def test_controller_address_parses_host_and_port(address: str, host: str, port: int) -> None:
    cfg = YuMiConfig.from_address(address, egm_bind_host="127.0.0.1")
    assert (cfg.host, cfg.rws_port) == (host, port)


def test_egm_binds_to_the_local_address_on_the_route_to_the_controller() -> None:
    assert YuMiConfig.from_address("127.0.0.1:8081").egm_bind_host == "127.0.0.1"


@pytest.mark.parametrize("address", ["", ":80", "host:http", "host:0", "a b"])
def test_a_bad_controller_address_says_what_to_give(address: str) -> None:
    with pytest.raises(ControllerError, match="controller address"):
        YuMiConfig.from_address(address)


def _egm_robot(seqno: int, q_deg: list[float], *, motors_on: bool = True) -> bytes:
    from craft_ui.robot.real.fake_controller import egm_pb2

    m = egm_pb2.EgmRobot()
    m.header.seqno = seqno
    m.header.tm = 4 * seqno
    m.header.mtype = egm_pb2.EgmHeader.MSGTYPE_DATA
    m.feedBack.joints.joints.extend(q_deg[:2] + q_deg[3:])
    m.feedBack.externalJoints.joints.extend([q_deg[2]])
    m.motorState.state = (
        egm_pb2.EgmMotorState.MOTORS_ON if motors_on else egm_pb2.EgmMotorState.MOTORS_OFF
    )
    m.mciState.state = egm_pb2.EgmMCIState.MCI_RUNNING
    m.rapidExecState.state = egm_pb2.EgmRapidCtrlExecState.RAPID_RUNNING
    return m.SerializeToString()


def test_egm_replies_are_corrections_with_the_7th_axis_external_and_rising_seqno() -> None:
    """Act as the controller on a raw socket: every packet gets one reply, in degrees."""
    import socket

    from craft_ui.robot.real.egm import EgmChannel
    from craft_ui.robot.real.fake_controller import egm_pb2

    ch = EgmChannel("left", "127.0.0.1", 0, watchdog_s=0.5)
    ch.open()
    ctrl = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    ctrl.bind(("127.0.0.1", 0))
    ctrl.settimeout(1.0)
    try:
        q_deg = [10.0, -20.0, 70.0, 30.0, 40.0, 50.0, 60.0]  # physical order, j7 third
        ctrl.sendto(_egm_robot(1, q_deg), ("127.0.0.1", ch.port))
        assert ch.wait_first_packet(1.0)
        ch.start_streaming()
        seqnos = []
        for k in range(2, 7):
            ctrl.sendto(_egm_robot(k, q_deg), ("127.0.0.1", ch.port))
            data, _ = ctrl.recvfrom(65536)
            reply = egm_pb2.EgmSensor()
            reply.ParseFromString(data)
            assert reply.header.mtype == egm_pb2.EgmHeader.MSGTYPE_CORRECTION
            assert list(reply.planned.joints.joints) == pytest.approx([10, -20, 30, 40, 50, 60])
            assert list(reply.planned.externalJoints.joints) == pytest.approx([70])
            seqnos.append(reply.header.seqno)
        assert seqnos == sorted(seqnos) and len(set(seqnos)) == len(seqnos)
        q_measured = ch.state().q_rad
        assert q_measured is not None
        np.testing.assert_allclose(q_measured, np.radians(q_deg))
        # Motors off in the feedback: the channel faults and sends nothing more.
        ctrl.sendto(_egm_robot(8, q_deg, motors_on=False), ("127.0.0.1", ch.port))
        ctrl.settimeout(0.2)
        with pytest.raises(TimeoutError):
            ctrl.recvfrom(65536)
        assert "motors off" in (ch.state().fault or "")
        # A malformed packet is a fault too, not a crash.
        ch.start_streaming()
        ctrl.sendto(b"\xff\xff\xff not protobuf", ("127.0.0.1", ch.port))
        time.sleep(0.1)
        assert "malformed EGM packet" in (ch.state().fault or "")
    finally:
        ctrl.close()
        ch.close()


def test_the_fake_holds_the_arm_when_commands_stop(fake: FakeYuMiController) -> None:
    """The controller side of the watchdog: no command in a period, no motion."""
    import socket

    from craft_ui.robot.real.fake_controller import egm_pb2

    pc = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    pc.bind(("127.0.0.1", 0))
    pc.settimeout(1.0)
    try:
        fake.set_egm_ports({"right": pc.getsockname()[1]})
        fake.rapid_running = True
        q0 = fake.joints("right")
        target = np.degrees(q0 + 0.5)
        rax, eax = joints_to_egm(np.radians(target))
        for k in range(25):  # 0.1 s of commands toward a far target
            _, addr = pc.recvfrom(65536)
            s = egm_pb2.EgmSensor()
            s.header.seqno = k
            s.header.mtype = egm_pb2.EgmHeader.MSGTYPE_CORRECTION
            s.planned.joints.joints.extend(rax.tolist())
            s.planned.externalJoints.joints.extend(eax.tolist())
            pc.sendto(s.SerializeToString(), addr)
        time.sleep(0.05)  # the last command is applied within a period (more on a loaded machine)
        q_moving = fake.joints("right")
        assert np.max(np.abs(q_moving - q0)) > 0.01
        time.sleep(0.1)
        np.testing.assert_array_equal(fake.joints("right"), q_moving)
    finally:
        pc.close()


def test_the_channel_clamps_each_command_to_the_joint_speed_and_limits() -> None:
    """A trajectory that jumps is slowed to the per-period limit, never passed through."""
    import socket

    from craft_ui.robot.real.egm import EgmChannel
    from craft_ui.robot.real.fake_controller import egm_pb2

    step = np.full(7, math.radians(1.0))
    upper = np.full(7, math.radians(5.0))
    ch = EgmChannel(
        "right",
        "127.0.0.1",
        0,
        watchdog_s=0.5,
        max_step_rad=step,
        lower_rad=-upper,
        upper_rad=upper,
    )
    ch.open()
    ctrl = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    ctrl.bind(("127.0.0.1", 0))
    ctrl.settimeout(1.0)
    try:
        zero = [0.0] * 7
        ctrl.sendto(_egm_robot(1, zero), ("127.0.0.1", ch.port))
        assert ch.wait_first_packet(1.0)
        ch.start_streaming()
        done = ch.play(
            np.array([np.radians([3.0] * 7), np.radians([20.0] * 7)])
        )  # 3°, then past the limit
        sent = []
        for k in range(2, 12):
            ctrl.sendto(_egm_robot(k, zero), ("127.0.0.1", ch.port))
            data, _ = ctrl.recvfrom(65536)
            reply = egm_pb2.EgmSensor()
            reply.ParseFromString(data)
            sent.append(reply.planned.joints.joints[0])
        assert sent == pytest.approx([1, 2, 3, 4, 5, 5, 5, 5, 5, 5])
        assert not done.is_set()  # the unreachable sample is held, not skipped
    finally:
        ctrl.close()
        ch.close()


def test_the_fake_controller_command_refuses_a_bad_drop_rate(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from craft_ui.robot.real.fake_cli import main

    assert main(["--drop", "1.5"]) == 2
    assert "--drop 1.5 must be in [0, 1)" in capsys.readouterr().err


def test_preflight_finds_the_first_infeasible_step_and_moves_nothing(
    fake: FakeYuMiController, robot: YuMiBackend
) -> None:
    q0 = fake.joints("right")
    ok = [_move(0, 0.25, 0.12, 0.08), _move(1, 0.27, 0.1, 0.06)]
    assert robot.preflight(ok) is None
    bad = [*ok, _move(2, 0.9, -0.5, 0.05), _move(3, 0.25, 0.12, 0.08)]
    reason = robot.preflight(bad)
    assert reason is not None and reason.startswith("step 2:") and "cannot reach" in reason
    assert "step 3" not in reason
    assert robot.preflight([_move(0, 0.25, 0.12, 0.08, speed=0.4)]) is not None
    time.sleep(0.05)
    np.testing.assert_array_equal(fake.joints("right"), q0)


def test_preflight_names_the_joint_that_runs_out_when_a_caged_wrist_winds(
    robot: YuMiBackend,
) -> None:
    steps = [_move(0, 0.25, 0.12, 0.05, action="cage")]
    # Turning a caged gripper on the spot, 40° at a time, winds the wrist up to a limit.
    steps += [_move(k, 0.25, 0.12, 0.05, yaw_deg=40.0 * k) for k in range(1, 30)]
    reason = robot.preflight(steps)
    assert reason is not None
    assert "no safe path" in reason and "limit" in reason and "joint" in reason


def test_a_grasp_takes_the_jaw_yaw_whose_wrist_has_room_for_the_hold_ahead() -> None:
    # tier1_pegs: the left arm's clip grasp (Gt3) is then turned 60° round the last peg;
    # the yaw nearest the wrist's middle wound the arm to a limit by the final lift (step 36),
    # so the plan had no safe path on the real arm. Knowing the hold's turn, the grasp takes
    # the other of the jaws' two yaws.
    from craft_ui.planner import build_plan_for_board

    pegs = load_board("tier1_pegs")
    steps = build_plan_for_board(pegs, pegs.route()).steps
    assert any(s.hold_turn_rad is not None for s in steps)
    b = YuMiBackend(pegs, YuMiConfig(egm_ports={"left": 0, "right": 0}))
    ready: dict[Arm, list[float]] = {a: [float(v) for v in yk.READY_RAD[a]] for a in ARMS}
    try:
        assert b.preflight(steps, start_rad=ready) is None
        blind = [dataclasses.replace(s, hold_turn_rad=None, hold_turn_at_m=None) for s in steps]
        reason = b.preflight(blind, start_rad=ready)
        assert reason is not None and reason.startswith("step 36:") and "limit" in reason
    finally:
        b.close()
