"""The real ABB YuMi backend: EGM joint streaming per arm, RWS for RAPID and the SmartGripper.

With an :class:`~craft_ui.robot.real.camera.OverheadView` it judges routed items from the
overhead image (annotate's tracer on a fresh image after the item's last step); without one
it runs blind (``routed`` None). A grasp with ``Step.from_end_m`` runs at the planned pose
(where the trace saw the free end), which is only right while the end has not moved since.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import sys
import threading
import time
from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board
from craft_ui.planner.plan import ARMS, Arm, Pose, Step
from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.backend import (
    ArmState,
    BackendError,
    ConnectOnEnter,
    GripperState,
    RobotState,
    StepResult,
)
from craft_ui.robot.real.camera import OverheadView
from craft_ui.robot.real.config import YuMiConfig
from craft_ui.robot.real.egm import EgmChannel, angle_error_rad
from craft_ui.robot.real.errors import ControllerError, StoppedWhileConnecting
from craft_ui.robot.real.gripper import SmartGripper
from craft_ui.robot.real.motion import MotionPlanner, ReadyMove
from craft_ui.robot.real.rws import CONTROLLER_STATE_TEXT, RwsLink

log = logging.getLogger(__name__)

_GRIPPER_ACTIONS = {
    "cage": GripperState.CAGE,
    "grip": GripperState.GRIP,
    "release": GripperState.OPEN,
}


@dataclasses.dataclass(frozen=True)
class ReadyResult:
    """The outcome of :meth:`YuMiBackend.move_to_ready`.

    Attributes:
        ok: both arms stand at the ready pose.
        stopped: STOP interrupted the move.
        failure: one line saying what went wrong, or None.
        duration_s: robot time the move took (0 when the arms were already there).
    """

    ok: bool
    stopped: bool = False
    failure: str | None = None
    duration_s: float = 0.0


class YuMiBackend(ConnectOnEnter):
    """:class:`~craft_ui.robot.backend.Backend` for an ABB YuMi IRB 14000 (IRC5, RobotWare 6).

    Motion (:class:`~craft_ui.robot.real.motion.MotionPlanner`): each step's Cartesian
    target (board frame) is solved before anything moves, reached along a straight TCP line
    (or, for an empty gripper, a joint-space line that stays in the workspace), time-scaled
    under the step's speed and the joint speed limits and streamed over EGM one sample per
    controller packet; every command is also clamped to the joint speed and limits. Between
    steps the stream holds the last setpoint. :meth:`move_to_ready` brings both arms from
    wherever they stand (ABB's calibration pose included) to the ready pose, checked first.

    Grippers (:class:`~craft_ui.robot.real.gripper.SmartGripper`): the StateMachine add-in's
    ``TRobSG`` routine over RWS, calibrated on connect when it is not; ``cage`` opens to the
    cable diameter plus a clearance, ``grip`` grips in, ``release`` grips out.

    Faults: a fault on either arm (no EGM packets for ``watchdog_s``, motors off, RAPID or EGM
    stopped) halts both arms' streams, ends the running step with a one-line ``failure``
    (naming the emergency stop, guard stop or motors off when RWS can tell) and refuses later
    steps until :meth:`connect`. :meth:`stop` cuts both streams at once and never waits on
    RWS; STOP during :meth:`connect` holds and ends it at once (connect raises
    :class:`StoppedWhileConnecting`), even while an RWS call hangs.
    """

    name = "real"

    def __init__(
        self, board: Board, config: YuMiConfig | None = None, *, view: OverheadView | None = None
    ) -> None:
        self.board = board
        self.config = config or YuMiConfig()
        self.view = view
        self.motion = MotionPlanner(board, self.config)
        self._rws = RwsLink(self.config)
        self._channels: dict[Arm, EgmChannel] = {
            arm: EgmChannel(
                arm,
                self.config.egm_bind_host,
                self.config.egm_ports[arm],
                watchdog_s=self.config.watchdog_s,
                max_step_rad=yk.JOINT_VMAX_RAD_S * self.config.egm_period_s,
                lower_rad=yk.JOINT_LOWER_RAD,
                upper_rad=yk.JOINT_UPPER_RAD,
            )
            for arm in ARMS
        }
        self._lock = threading.Lock()
        # stop() and the start of streaming take this one, so a STOP is never undone by a
        # connect that was past its last check; nothing slow ever runs under it.
        self._stream_lock = threading.Lock()
        self._connected = False
        self._rapid_started = False
        self._stop = threading.Event()
        self._moving = False
        self._fault_text: str | None = None
        self._gripper_state: dict[Arm, GripperState] = dict.fromkeys(ARMS, GripperState.OPEN)
        self.gripper = SmartGripper(self.config, self._rws, self._stop)
        self._t0_s: float | None = None
        self._abandoned_connect: threading.Thread | None = None
        self._stops = 0  # STOPs so far: a new one ends the wait for an abandoned connect

    # -- lifecycle ----------------------------------------------------------------------

    @property
    def egm_ports(self) -> dict[Arm, int]:
        """The local EGM port per arm (bound on the first :meth:`connect`)."""
        return {arm: ch.port for arm, ch in self._channels.items()}

    def describe(self) -> str:
        """One line for the operator: where RWS and the EGM ports are."""
        ports = self.egm_ports
        camera = "" if self.view is None else ", overhead camera on"
        return (
            f"YuMi at {self.config.rws_url}, EGM on {self.config.egm_bind_host}:"
            f"{ports['left']} (left) and :{ports['right']} (right){camera}"
        )

    @property
    def fault(self) -> str | None:
        """The controller fault that ended streaming (named where RWS could tell), or None."""
        return self._fault_text or self._fault()

    def open_ports(self) -> dict[Arm, int]:
        """Bind the EGM sockets now (``connect`` does it too) and return their ports."""
        for ch in self._channels.values():
            ch.open()
        return self.egm_ports

    def connect(self) -> None:
        """Check the controller, switch motors on, start RAPID, take over both arms' EGM and
        calibrate the SmartGrippers that are not.

        Idempotent while connected and not stopped; after :meth:`stop` or a fault it
        reconnects (calling it is the operator's decision to re-arm).

        Raises:
            ControllerError: the controller is unreachable, not in AUTO, in emergency or
                guard stop, no EGM packets arrive, or a gripper does not calibrate.
            StoppedWhileConnecting: :meth:`stop` was called meanwhile; the arms are not
                streamed and stay where they are. Raised as soon as STOP comes: an RWS
                call under way is left to end (within its timeout) on a thread of its own,
                and the next connect waits for it first.
        """
        with self._lock:
            if self._connected and not self._stop.is_set() and self._fault() is None:
                return
            self._settle_abandoned_connect()
            self._connected = False
            self._stop.clear()
            self._fault_text = None
            # The attempt runs on a thread of its own so that STOP ends connect() at once:
            # an RWS call that hangs holds only that thread, for at most its RWS timeout.
            errors: list[BaseException] = []
            worker = threading.Thread(
                target=self._connect_attempt, args=(errors,), name="yumi-connect", daemon=True
            )
            worker.start()
            while worker.is_alive():
                worker.join(0.02)
                if self._stop.is_set() and worker.is_alive():
                    self._abandoned_connect = worker
                    self._check_stop()
            if errors:
                raise errors[0]

    def _connect_attempt(self, errors: list[BaseException]) -> None:
        try:
            self._connect()
        except BaseException as err:
            self._halt_all()
            if self._stop.is_set() and self._rapid_started:
                self._rws.stop_rapid_in_background()
            errors.append(err)

    def _settle_abandoned_connect(self) -> None:
        """Wait for a connect attempt that STOP left behind (stuck in an RWS call) to end, so
        two attempts never talk to the controller at once; a new STOP ends the wait."""
        t = self._abandoned_connect
        stops = self._stops
        while t is not None and t.is_alive():
            if self._stops != stops:
                raise StoppedWhileConnecting(
                    "STOP was pressed while connecting: nothing is streamed; connect again to go on"
                )
            t.join(0.02)
        self._abandoned_connect = None

    def _connect(self) -> None:
        cfg = self.config
        self._rws.settle_pending_stop(self._stop.is_set)
        self._check_stop()
        mode = self._rws.operation_mode()
        if mode.upper() != "AUTO":
            raise ControllerError(
                f"controller is in {mode} mode: turn the mode key to AUTO to stream EGM"
            )
        ctrl = self._rws.controller_state()
        if ctrl in ("emergencystop", "guardstop", "sysfail", "init"):
            raise ControllerError(CONTROLLER_STATE_TEXT[ctrl])
        self._check_stop()
        if ctrl != "motoron":
            self._rws.motors_on()
            ctrl = self._rws.controller_state()
            if ctrl != "motoron":
                raise ControllerError(
                    f"controller stays in state '{ctrl}': switch the motors on at the FlexPendant"
                )
        _tighten_gil_switch_interval()
        self.open_ports()
        for ch in self._channels.values():
            ch.halt()
            ch.reset_first_packet()
        self._check_stop()
        # From here on RAPID is ours to stop (on STOP and on close), started now or not.
        self._rapid_started = True
        if not self._rws.rapid_running():
            self._rws.start_rapid(cfg.rapid_tasks)
        for arm, ch in self._channels.items():
            deadline = time.monotonic() + cfg.first_packet_timeout_s
            while not ch.wait_first_packet(0.02):
                self._check_stop()
                if time.monotonic() > deadline:
                    raise ControllerError(
                        f"no EGM packet for the {arm} arm on {cfg.egm_bind_host}:{ch.port} within "
                        f"{cfg.first_packet_timeout_s:g} s: check the controller's UdpUc device "
                        f"ROB_{'L' if arm == 'left' else 'R'} and that {cfg.task(arm)} runs "
                        "EGMRunJoint (rapid/CraftEGM.mod)"
                    )
        with self._stream_lock:
            self._check_stop()
            for ch in self._channels.values():
                ch.start_streaming()
        self._t0_s = min(ch.state().robot_time_s for ch in self._channels.values())
        for arm in ARMS:
            self.gripper.calibrate_if_needed(arm)
            self._check_stop()
        fault = self._fault()
        if fault is not None:
            raise ControllerError(self._name_fault(fault))
        self._connected = True
        log.info("connected to YuMi at %s (EGM ports %s)", cfg.host, self.egm_ports)

    def _check_stop(self) -> None:
        if self._stop.is_set():
            raise StoppedWhileConnecting(
                "STOP was pressed while connecting: nothing is streamed; connect again to go on"
            )

    def close(self) -> None:
        """Stop streaming, stop RAPID (best effort), log the RWS session out, release the
        sockets. Idempotent."""
        self._halt_all()
        if self._rapid_started:
            try:
                self._rws.stop_rapid()
            except ControllerError as err:
                log.warning("on close: %s", err)
            self._rapid_started = False
        for ch in self._channels.values():
            ch.close()
        self._rws.close()
        self._connected = False

    # -- commands -----------------------------------------------------------------------

    def stop(self) -> None:
        """Halt both arms at once: no EGM command leaves after this returns.

        Safe from any thread at any time (during :meth:`connect` too); never waits on the
        controller: RAPID is stopped over RWS on a thread of its own. Later :meth:`execute`
        calls are refused until :meth:`connect`.
        """
        self._stops += 1
        self._stop.set()
        self._halt_all()
        if self._rapid_started:
            self._rws.stop_rapid_in_background()

    def execute(self, step: Step) -> StepResult:
        """Run one step; blocks until it is done, failed or stopped.

        Raises:
            BackendError: not connected, stopped, or the controller failed before this step.
        """
        self._check_ready()
        self._moving = True
        t_start = self._robot_time()
        routed: bool | None = None
        try:
            failure = self._run_step(step)
            if failure is None and step.completes_item and self.view is not None:
                if not self._stop.is_set():
                    routed = self.view.routed(step.fixture, step.sign)
        except ControllerError as err:
            failure = str(err)
        finally:
            self._moving = False
        duration = self._robot_time() - t_start
        if self._stop.is_set():
            return StepResult(step.index, ok=False, stopped=True, duration_s=duration)
        return StepResult(
            step.index, ok=failure is None, failure=failure, duration_s=duration, routed=routed
        )

    def ready_move(self) -> ReadyMove:
        """The checked joint move of both arms from where they are to the ready pose, for a
        preview (nothing moves).

        Raises:
            BackendError: not connected (no joints measured yet).
            ControllerError: the move is unsafe from here (the message says why).
        """
        q: dict[Arm, npt.NDArray[np.float64]] = {}
        for arm, ch in self._channels.items():
            st = ch.state()
            q_arm = st.q_cmd_rad if st.q_cmd_rad is not None else st.q_rad
            if q_arm is None:
                raise BackendError(
                    "the real backend has no joint feedback yet: call connect() first"
                )
            q[arm] = q_arm
        move = self.motion.ready_move(q)
        if isinstance(move, str):
            raise ControllerError(move)
        return move

    def move_to_ready(self, move: ReadyMove | None = None) -> ReadyResult:
        """Move both arms to the ready pose (a no-op when they stand there).

        Args:
            move: the move previewed with :meth:`ready_move`; planned afresh when None or
                when the arms are no longer where it starts.

        Raises:
            BackendError: not connected, stopped, or a fault before the move.
        """
        self._check_ready()
        if move is None or any(
            angle_error_rad(move.q_start_rad[a], self._joints(a)) > self.config.settle_tol_rad
            for a in ARMS
        ):
            try:
                move = self.ready_move()
            except ControllerError as err:
                return ReadyResult(ok=False, failure=str(err))
        if not move.needed:
            return ReadyResult(ok=True)
        self._moving = True
        t_start = self._robot_time()
        try:
            failure = self._play(move.samples_rad)
        except ControllerError as err:
            failure = str(err)
        finally:
            self._moving = False
        duration = self._robot_time() - t_start
        if self._stop.is_set():
            return ReadyResult(ok=False, stopped=True, duration_s=duration)
        return ReadyResult(ok=failure is None, failure=failure, duration_s=duration)

    def state(self) -> RobotState:
        """Measured joints and TCP poses (board frame) of both arms; commanded gripper
        states; the cable as the overhead camera last saw it (None without one)."""
        arms: dict[Arm, ArmState] = {}
        for arm, ch in self._channels.items():
            q = ch.state().q_rad
            if q is None:
                q = yk.HOME_RAD[arm]
            arms[arm] = ArmState(
                joints_rad=tuple(float(v) for v in q),
                tcp=self._tcp_pose(arm, q),
                gripper=self._gripper_state[arm],
            )
        sighting = None if self.view is None else self.view.last_sighting()
        return RobotState(
            time_s=self._robot_time(),
            arms=arms,
            moving=self._moving,
            cable_xyz_m=None if sighting is None else sighting.cable_xyz_m,
        )

    def preflight(
        self, steps: Sequence[Step], *, start_rad: Mapping[Arm, Sequence[float]] | None = None
    ) -> str | None:
        """Plan every step's joint path, moving nothing.

        Args:
            steps: the steps, in order.
            start_rad: where the arms will stand when the first step starts (the ready
                pose before :meth:`move_to_ready`); default: where they stand now.

        Returns:
            Why the first infeasible step cannot run (unreachable target, no safe path,
            too fast), or None when every step can be streamed.
        """
        q: dict[Arm, npt.NDArray[np.float64]] = {}
        for arm, ch in self._channels.items():
            st = ch.state()
            q_arm = st.q_cmd_rad if st.q_cmd_rad is not None else st.q_rad
            if start_rad is not None:
                q_arm = np.asarray(start_rad[arm], dtype=float)
            q[arm] = yk.READY_RAD[arm] if q_arm is None else q_arm
        gripper = dict(self._gripper_state)
        for step in steps:
            if step.speed_m_s > self.config.max_tcp_speed_m_s:
                return (
                    f"step {step.index}: speed {step.speed_m_s:.3f} m/s exceeds the real robot's "
                    f"limit of {self.config.max_tcp_speed_m_s:.3f} m/s"
                )
            traj = self.motion.trajectory(step, q[step.arm], gripper[step.arm])
            if isinstance(traj, str):
                return traj
            if len(traj):
                q[step.arm] = traj[-1]
            if step.action in _GRIPPER_ACTIONS:
                gripper[step.arm] = _GRIPPER_ACTIONS[step.action]
        return None

    # -- internals ----------------------------------------------------------------------

    @property
    def last_command_monotonic_s(self) -> float | None:
        """``time.monotonic()`` of the last EGM command sent on either arm (for benchmarks)."""
        times = [t for ch in self._channels.values() if (t := ch.state().last_tx_monotonic_s)]
        return max(times) if times else None

    def command_times(self, arm: Arm) -> list[float]:
        """``time.monotonic()`` of the arm's most recent EGM commands (for benchmarks)."""
        return self._channels[arm].recent_tx_times()

    @property
    def commands_sent(self) -> int:
        return sum(ch.state().tx_count for ch in self._channels.values())

    def _halt_all(self) -> None:
        with self._stream_lock:
            for ch in self._channels.values():
                ch.halt()

    def _joints(self, arm: Arm) -> npt.NDArray[np.float64]:
        st = self._channels[arm].state()
        q = st.q_cmd_rad if st.q_cmd_rad is not None else st.q_rad
        return yk.HOME_RAD[arm] if q is None else q

    def _fault(self) -> str | None:
        if self._fault_text is not None:
            return self._fault_text
        for ch in self._channels.values():
            fault = ch.state().fault
            if fault is not None:
                return fault
        return None

    def _name_fault(self, egm_fault: str) -> str:
        """The fault as the operator should read it: the controller state when RWS names it
        (emergency stop, guard stop, motors off), else what EGM saw."""
        try:
            ctrl = self._rws.controller_state()
        except ControllerError:
            return f"{egm_fault}; RWS does not answer either: check the controller and the network"
        text = CONTROLLER_STATE_TEXT.get(ctrl)
        return egm_fault if text is None else text

    def _on_fault(self, egm_fault: str) -> str:
        """Halt both arms and return the named fault (kept for later steps)."""
        self._halt_all()
        if self._fault_text is None:
            self._fault_text = self._name_fault(egm_fault)
        return self._fault_text

    def _check_ready(self) -> None:
        if not self._connected:
            raise BackendError("the real backend is not connected: call connect() first")
        if self._stop.is_set():
            raise BackendError("the robot was stopped: connect again before sending more steps")
        fault = self._fault()
        if fault is not None:
            raise ControllerError(self._on_fault(fault))

    def _robot_time(self) -> float:
        if self._t0_s is None:
            return 0.0
        return max(ch.state().robot_time_s for ch in self._channels.values()) - self._t0_s

    def _tcp_pose(self, arm: Arm, q: npt.ArrayLike) -> Pose:
        T = yk.fk(arm, q)
        xyz_board = self.board.placement.board_from_robot(T[:3, 3])
        yaw = yk.tool_yaw_rad(T[:3, :3]) - math.radians(self.board.placement.yaw_deg)
        yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        return Pose(float(xyz_board[0]), float(xyz_board[1]), float(xyz_board[2]), yaw)

    def _run_step(self, step: Step) -> str | None:
        cfg = self.config
        if not step.speed_m_s > 0:
            return f"step {step.index}: speed {step.speed_m_s} m/s must be > 0"
        if step.speed_m_s > cfg.max_tcp_speed_m_s:
            return (
                f"step {step.index}: speed {step.speed_m_s:.3f} m/s exceeds the real robot's "
                f"limit of {cfg.max_tcp_speed_m_s:.3f} m/s"
            )
        st = self._channels[step.arm].state()
        q_now = st.q_cmd_rad if st.q_cmd_rad is not None else st.q_rad
        if q_now is None:
            return f"no joint feedback yet from the {step.arm} arm"
        traj = self.motion.trajectory(step, q_now, self._gripper_state[step.arm])
        if isinstance(traj, str):
            return traj
        if len(traj):
            failure = self._play({step.arm: traj})
            if failure is not None or self._stop.is_set():
                return failure
        if step.action in _GRIPPER_ACTIONS:
            target = _GRIPPER_ACTIONS[step.action]
            self._gripper_state[step.arm] = target
            failure = self.gripper.run(step.arm, target)
            if failure is None:
                # The arm held still meanwhile, unless its EGM failed: that fails the step.
                fault = self._fault()
                if fault is not None:
                    return self._on_fault(fault)
            return failure
        return None

    def _play(self, trajs: dict[Arm, npt.NDArray[np.float64]]) -> str | None:
        """Stream each arm's trajectory (together), watching both arms: a fault on either
        halts both at once."""
        cfg = self.config
        done = {arm: self._channels[arm].play(traj) for arm, traj in trajs.items()}
        # Lost packets stretch the stream; allow for a good many of them.
        longest = max(len(t) for t in trajs.values())
        budget_s = 2.0 * longest * cfg.egm_period_s + 1.0
        deadline = time.monotonic() + budget_s
        while not all(d.is_set() for d in done.values()):
            time.sleep(0.005)
            if self._stop.is_set():
                return None
            fault = self._fault()
            if fault is not None:
                return self._on_fault(fault)
            if time.monotonic() > deadline:
                self._halt_all()
                return f"the trajectory did not finish within {budget_s:.1f} s"
        if self._stop.is_set():
            return None
        deadline = time.monotonic() + cfg.settle_timeout_s
        while True:
            fault = self._fault()
            if fault is not None:
                return self._on_fault(fault)
            if self._stop.is_set():
                return None
            errors = {}
            for arm, traj in trajs.items():
                q = self._channels[arm].state().q_rad
                errors[arm] = math.inf if q is None else angle_error_rad(q, traj[-1])
            if all(e <= cfg.settle_tol_rad for e in errors.values()):
                return None
            if time.monotonic() > deadline:
                arm, err = max(errors.items(), key=lambda kv: kv[1])
                return (
                    f"the {arm} arm did not reach its target within {cfg.settle_timeout_s:g} s "
                    f"(joint error {math.degrees(err):.2f}°)"
                )
            time.sleep(cfg.egm_period_s)


_SWITCH_INTERVAL_S = 0.0005


def _tighten_gil_switch_interval() -> None:
    """Let the EGM threads take the GIL within a fraction of their 4 ms period.

    With CPython's default 5 ms switch interval, a thread that computes (IK, the GUI)
    delays every other thread by up to 5 ms per hand-over, and the 250 Hz replies bunch
    up. The setting is process-wide, which is what a real-time stream in this process needs.
    """
    if sys.getswitchinterval() > _SWITCH_INTERVAL_S:
        sys.setswitchinterval(_SWITCH_INTERVAL_S)
