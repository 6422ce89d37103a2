"""The real ABB YuMi backend: EGM joint streaming per arm, RWS for RAPID and the SmartGripper.

It has no camera: a grasp with ``Step.from_end_m`` runs at the planned pose (where the trace
saw the free end), which is only right while the end has not moved since.
"""

from __future__ import annotations

import logging
import math
import sys
import threading
import time
from collections.abc import Sequence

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
from craft_ui.robot.profile import MIN_JERK_PEAK_TO_MEAN, min_jerk
from craft_ui.robot.real.config import YuMiConfig
from craft_ui.robot.real.egm import EgmChannel, angle_error_rad
from craft_ui.robot.real.errors import ControllerError
from craft_ui.robot.real.rws import RwsLink
from craft_ui.robot.yumi.model import JOINT_NUMBERS

log = logging.getLogger(__name__)

_SG_MOVE_TO = 3
_SG_GRIP_IN = 4
_SG_GRIP_OUT = 5
_GRIPPER_ACTIONS = {
    "cage": GripperState.CAGE,
    "grip": GripperState.GRIP,
    "release": GripperState.OPEN,
}


class YuMiBackend(ConnectOnEnter):
    """:class:`~craft_ui.robot.backend.Backend` for an ABB YuMi IRB 14000 (IRC5, RobotWare 6).

    Motion: each step's Cartesian target (board frame) is solved by
    :mod:`craft_ui.robot.yumi_kinematics` *before* anything moves (an unreachable target fails
    the step with nothing sent), then reached along a straight TCP line whose waypoints are
    pulled toward the goal's solution; an empty gripper may take a joint-space move instead
    when a joint limit blocks the line and the TCP stays in the workspace. The path is
    time-scaled with a minimum-jerk profile under the step's speed and the joint speed
    limits and streamed over EGM one sample per controller packet; every command is also
    clamped to the joint speed and limits. Between steps the stream holds the last setpoint,
    so the arm stands still however long the supervisor waits.

    Grippers: the SmartGripper commands over RWS IO (see
    :class:`~craft_ui.robot.real.config.SmartGripperIO`); ``cage`` opens to the cable
    diameter plus a clearance, ``grip`` grips in, ``release`` grips out.

    Controller failures (no EGM packets for ``watchdog_s``, motors off, emergency stop, RAPID
    stopped, RWS not answering) end the running step with a one-line ``failure`` and refuse
    later steps until :meth:`connect`. The robot cannot see the cable, so ``routed`` is None.
    """

    name = "real"

    def __init__(self, board: Board, config: YuMiConfig | None = None) -> None:
        self.board = board
        self.config = config or YuMiConfig()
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
        self._connected = False
        self._stop = threading.Event()
        self._moving = False
        self._gripper: dict[Arm, GripperState] = dict.fromkeys(ARMS, GripperState.OPEN)
        self._t0_s: float | None = None

    # -- lifecycle ----------------------------------------------------------------------

    @property
    def egm_ports(self) -> dict[Arm, int]:
        """The local EGM port per arm (bound on the first :meth:`connect`)."""
        return {arm: ch.port for arm, ch in self._channels.items()}

    def describe(self) -> str:
        """One line for the operator: where RWS and the EGM ports are."""
        ports = self.egm_ports
        return (
            f"YuMi at {self.config.rws_url}, EGM on {self.config.egm_bind_host}:"
            f"{ports['left']} (left) and :{ports['right']} (right)"
        )

    def open_ports(self) -> dict[Arm, int]:
        """Bind the EGM sockets now (``connect`` does it too) and return their ports."""
        for ch in self._channels.values():
            ch.open()
        return self.egm_ports

    def connect(self) -> None:
        """Check the controller, switch motors on, start RAPID and take over both arms' EGM.

        Idempotent while connected and not stopped; after :meth:`stop` or a fault it
        reconnects.

        Raises:
            ControllerError: the controller is unreachable, not in AUTO, in emergency or
                guard stop, or no EGM packets arrive.
        """
        with self._lock:
            if self._connected and not self._stop.is_set() and self._fault() is None:
                return
            cfg = self.config
            mode = self._rws.operation_mode()
            if mode.upper() != "AUTO":
                raise ControllerError(
                    f"controller is in {mode} mode: turn the mode key to AUTO to stream EGM"
                )
            ctrl = self._rws.controller_state()
            if ctrl in ("emergencystop", "emergencystopreset"):
                raise ControllerError(
                    "emergency stop is active on the controller: release it, press Motors On, then connect"
                )
            if ctrl == "guardstop":
                raise ControllerError(
                    "controller is in guard stop (safety circuit open): close it, then connect"
                )
            if ctrl != "motoron":
                self._rws.motors_on()
                if self._rws.controller_state() != "motoron":
                    raise ControllerError(
                        f"controller stays in state '{ctrl}': switch the motors on at the FlexPendant"
                    )
            _tighten_gil_switch_interval()
            self.open_ports()
            for ch in self._channels.values():
                ch.halt()
                ch.reset_first_packet()
            if not self._rws.rapid_running():
                self._rws.start_rapid(cfg.rapid_tasks)
            for arm, ch in self._channels.items():
                if not ch.wait_first_packet(cfg.first_packet_timeout_s):
                    raise ControllerError(
                        f"no EGM packet for the {arm} arm on {cfg.egm_bind_host}:{ch.port} within "
                        f"{cfg.first_packet_timeout_s:g} s: check the controller's UdpUc device and "
                        "that its RAPID task runs EGMRunJoint"
                    )
            for ch in self._channels.values():
                ch.start_streaming()
            self._t0_s = min(ch.state().robot_time_s for ch in self._channels.values())
            self._stop.clear()
            self._connected = True
            log.info("connected to YuMi at %s (EGM ports %s)", cfg.host, self.egm_ports)

    def close(self) -> None:
        """Stop streaming, stop RAPID (best effort), release the sockets. Idempotent."""
        was_connected = self._connected
        for ch in self._channels.values():
            ch.halt()
        if was_connected:
            try:
                self._rws.stop_rapid()
            except ControllerError as err:
                log.warning("on close: %s", err)
        for ch in self._channels.values():
            ch.close()
        self._connected = False

    # -- commands -----------------------------------------------------------------------

    def stop(self) -> None:
        """Halt both arms at once: no EGM command leaves after this returns; then stop RAPID.

        Safe from any thread at any time. Later :meth:`execute` calls are refused until
        :meth:`connect`.
        """
        self._stop.set()
        for ch in self._channels.values():
            ch.halt()
        if self._connected:
            try:
                self._rws.stop_rapid()
            except ControllerError as err:
                # The stream is already cut; the controller's EGM timeout then stops it.
                log.warning("on stop: %s", err)

    def execute(self, step: Step) -> StepResult:
        """Run one step; blocks until it is done, failed or stopped.

        Raises:
            BackendError: not connected, stopped, or the controller failed before this step.
        """
        self._check_ready()
        self._moving = True
        t_start = self._robot_time()
        try:
            failure = self._run_step(step)
        except ControllerError as err:
            failure = str(err)
        finally:
            self._moving = False
        duration = self._robot_time() - t_start
        if self._stop.is_set():
            return StepResult(step.index, ok=False, stopped=True, duration_s=duration)
        return StepResult(step.index, ok=failure is None, failure=failure, duration_s=duration)

    def state(self) -> RobotState:
        """Measured joints and TCP poses (board frame) of both arms; commanded gripper states."""
        arms: dict[Arm, ArmState] = {}
        for arm, ch in self._channels.items():
            q = ch.state().q_rad
            if q is None:
                q = yk.HOME_RAD[arm]
            arms[arm] = ArmState(
                joints_rad=tuple(float(v) for v in q),
                tcp=self._tcp_pose(arm, q),
                gripper=self._gripper[arm],
            )
        return RobotState(time_s=self._robot_time(), arms=arms, moving=self._moving)

    def preflight(self, steps: Sequence[Step]) -> str | None:
        """Plan every step's joint path from the arms' present joints, moving nothing.

        Returns:
            Why the first infeasible step cannot run (unreachable target, no safe path,
            too fast), or None when every step can be streamed.
        """
        q: dict[Arm, npt.NDArray[np.float64]] = {}
        for arm, ch in self._channels.items():
            st = ch.state()
            q_arm = st.q_cmd_rad if st.q_cmd_rad is not None else st.q_rad
            q[arm] = yk.HOME_RAD[arm] if q_arm is None else q_arm
        gripper = dict(self._gripper)
        for step in steps:
            if step.speed_m_s > self.config.max_tcp_speed_m_s:
                return (
                    f"step {step.index}: speed {step.speed_m_s:.3f} m/s exceeds the real robot's "
                    f"limit of {self.config.max_tcp_speed_m_s:.3f} m/s"
                )
            traj = self._trajectory(step, q[step.arm], gripper[step.arm])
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

    def _fault(self) -> str | None:
        for ch in self._channels.values():
            fault = ch.state().fault
            if fault is not None:
                return fault
        return None

    def _check_ready(self) -> None:
        if not self._connected:
            raise BackendError("the real backend is not connected: call connect() first")
        if self._stop.is_set():
            raise BackendError("the robot was stopped: connect again before sending more steps")
        fault = self._fault()
        if fault is not None:
            raise ControllerError(fault)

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
        ch = self._channels[step.arm]
        q_now = ch.state().q_cmd_rad
        if q_now is None:
            q_now = ch.state().q_rad
        if q_now is None:
            return f"no joint feedback yet from the {step.arm} arm"
        traj = self._trajectory(step, q_now, self._gripper[step.arm])
        if isinstance(traj, str):
            return traj
        if len(traj):
            failure = self._play(ch, traj)
            if failure is not None or self._stop.is_set():
                return failure
        if step.action in _GRIPPER_ACTIONS:
            return self._gripper_command(step.arm, _GRIPPER_ACTIONS[step.action])
        return None

    def _trajectory(
        self, step: Step, q_start: npt.NDArray[np.float64], gripper: GripperState
    ) -> npt.NDArray[np.float64] | str:
        """Joint samples, one per EGM period, to the step's pose (or a one-line reason why not).

        The goal is solved first (with restarts); the TCP then follows a straight line whose
        waypoints are solved with the null space pulled toward the goal's solution, so the
        path stays on the branch that reaches it. If no straight path exists (a joint limit
        in the way), a joint-space move is used when its TCP stays inside the workspace and
        no lower than the lower of its two ends.
        """
        cfg = self.config
        arm = step.arm
        T0 = yk.fk(arm, q_start)
        p0 = T0[:3, 3]
        yaw0 = yk.tool_yaw_rad(T0[:3, :3])
        p1 = self.board.placement.robot_from_board(step.pose.xyz)
        yaw1 = step.pose.yaw_rad + math.radians(self.board.placement.yaw_deg)
        length_m = float(np.linalg.norm(p1 - p0))
        tilt = float(np.linalg.norm(T0[:3, 2] - np.array([0.0, 0.0, -1.0])))
        # Parallel jaws are symmetric: ψ and ψ + π cage the cable alike; take the shorter
        # turn, or the other one if only it is reachable.
        d_short = math.remainder(yaw1 - yaw0, math.pi)
        d_long = d_short - math.copysign(math.pi, d_short) if d_short != 0 else math.pi
        if length_m < 1e-4 and abs(d_short) < math.radians(0.2) and tilt < 1e-3:
            return np.empty((0, 7))
        goal = None
        d_yaw = d_short
        options = []
        for d in (d_short, d_long):
            r = yk.solve_ik(arm, yk.tool_down_target(p1, yaw0 + d), q_start)
            if r.ok:
                options.append((d, r))
                if gripper is not GripperState.OPEN:
                    break  # a held cable turns the short way
        if options:
            # An empty gripper may take either yaw: take the one leaving the wrist (joint 6)
            # the most room, so a caged wrap that follows does not run it into its limit.
            d_yaw, goal = min(options, key=lambda o: abs(float(o[1].q_rad[6])))
        if goal is None:
            x, y, z = step.pose.xyz
            return (
                f"step {step.index}: the {arm} arm cannot reach ({x:.3f}, {y:.3f}, {z:.3f}) m "
                f"(board frame) at yaw {step.pose.yaw_deg:.0f}°"
            )
        n = max(
            1,
            math.ceil(
                max(length_m / cfg.waypoint_spacing_m, abs(d_yaw) / math.radians(1.0), tilt * 50)
            ),
        )
        waypoints, q_failed = self._straight_path(
            arm, q_start, T0, p1, yaw0, d_yaw, tilt, n, goal.q_rad
        )
        if waypoints is None and gripper is GripperState.OPEN:
            # Only an empty gripper may leave the straight line: a held cable would be dragged.
            waypoints = self._joint_path(arm, q_start, goal.q_rad, p0, p1)
        if waypoints is None:
            return (
                f"step {step.index}: the {arm} arm has no safe path to ({step.pose.x_m:.3f}, "
                f"{step.pose.y_m:.3f}, {step.pose.z_m:.3f}) m: the straight line leaves its reach "
                f"on the present elbow and wrist branch (nearest limit: {_nearest_limit(q_failed)}); "
                "a hand swap or another grasp yaw would free it"
            )
        n = len(waypoints) - 1
        Q = np.array(waypoints)
        # Time each segment by its slowest limit (TCP speed, joint speeds), then lay a
        # minimum-jerk profile over that time-distance: its peak rate is 1.875× the mean.
        vmax = yk.JOINT_VMAX_RAD_S * cfg.joint_speed_fraction
        seg_s = np.maximum(
            np.max(np.abs(np.diff(Q, axis=0)) / vmax, axis=1),
            length_m / n / step.speed_m_s,
        )
        u_knots = np.concatenate([[0.0], np.cumsum(seg_s)])
        T_s = MIN_JERK_PEAK_TO_MEAN * max(float(u_knots[-1]), 0.05)
        ticks = max(1, math.ceil(T_s / cfg.egm_period_s))
        tau = np.arange(1, ticks + 1) / ticks
        u = min_jerk(tau) * u_knots[-1]
        return np.stack([np.interp(u, u_knots, Q[:, k]) for k in range(7)], axis=1)

    def _straight_path(
        self,
        arm: Arm,
        q_start: npt.NDArray[np.float64],
        T0: npt.NDArray[np.float64],
        p1: npt.NDArray[np.float64],
        yaw0: float,
        d_yaw: float,
        tilt: float,
        n: int,
        q_goal: npt.NDArray[np.float64],
    ) -> tuple[list[npt.NDArray[np.float64]] | None, npt.NDArray[np.float64]]:
        """Joint waypoints of the straight TCP line (None where it cannot be followed), and
        the configuration where following toward the goal broke down (for the message).

        Two ways of spending the arm's redundancy are tried: pulled toward the goal's
        solution (stays on the branch known to reach it), then, where that goal lies on
        another branch, pulled only away from the joint limits (stays on the present
        branch, turning the elbow away from a limit it would otherwise run into).
        """
        p0 = T0[:3, 3]
        margin = np.radians(20.0)
        q_failed = q_start
        for pull in ("goal", "limits"):
            waypoints = [q_start]
            q = q_start
            for k in range(1, n + 1):
                s = k / n
                T = yk.tool_down_target(p0 + s * (p1 - p0), yaw0 + s * d_yaw)
                if k < n and tilt > 1e-3:
                    # Bring a tilted tool down gradually along the path.
                    T[:3, :3] = _slerp(T0[:3, :3], T[:3, :3], s)
                last = k == n
                posture = (
                    q_goal
                    if pull == "goal"
                    else np.clip(q, yk.JOINT_LOWER_RAD + margin, yk.JOINT_UPPER_RAD - margin)
                )
                r = yk.solve_ik_once(
                    arm,
                    T,
                    q,
                    max_iterations=200 if last else 60,
                    tol_m=1e-4 if last else 5e-4,
                    tol_rad=2e-3 if last else 1e-2,
                    posture_rad=posture,
                    posture_gain=0.1 if pull == "goal" else 0.5,
                )
                if not r.ok or angle_error_rad(r.q_rad, q) > 0.35:
                    if pull == "goal":
                        q_failed = r.q_rad
                    break
                q = r.q_rad
                waypoints.append(q)
            else:
                return waypoints, q_failed
        return None, q_failed

    def _joint_path(
        self,
        arm: Arm,
        q_start: npt.NDArray[np.float64],
        q_goal: npt.NDArray[np.float64],
        p0: npt.NDArray[np.float64],
        p1: npt.NDArray[np.float64],
    ) -> list[npt.NDArray[np.float64]] | None:
        """A joint-space line, if its TCP stays in the workspace and above the lower end."""
        n = max(2, math.ceil(float(np.max(np.abs(q_goal - q_start))) / math.radians(1.0)))
        z_min = min(float(p0[2]), float(p1[2])) - 1e-3
        path = [q_start + (k / n) * (q_goal - q_start) for k in range(n + 1)]
        for q in path:
            p = yk.fk(arm, q)[:3, 3]
            if p[2] < z_min or not self.board.workspace.contains_robot(p, tol_m=0.02):
                return None
        return path

    def _play(self, ch: EgmChannel, traj: npt.NDArray[np.float64]) -> str | None:
        cfg = self.config
        done = ch.play(traj)
        # Lost packets stretch the stream; allow for a good many of them.
        budget_s = 2.0 * len(traj) * cfg.egm_period_s + 1.0
        deadline = time.monotonic() + budget_s
        while not done.wait(0.01):
            if self._stop.is_set():
                return None
            if time.monotonic() > deadline:
                ch.halt()
                return f"the {ch.arm} arm's trajectory did not finish within {budget_s:.1f} s"
        if self._stop.is_set():
            return None
        st = ch.state()
        if st.fault is not None:
            return st.fault
        target = traj[-1]
        deadline = time.monotonic() + cfg.settle_timeout_s
        while True:
            st = ch.state()
            if st.fault is not None:
                return st.fault
            if self._stop.is_set():
                return None
            if st.q_rad is not None and angle_error_rad(st.q_rad, target) <= cfg.settle_tol_rad:
                return None
            if time.monotonic() > deadline:
                err = (
                    math.degrees(angle_error_rad(st.q_rad, target))
                    if st.q_rad is not None
                    else math.nan
                )
                return (
                    f"the {ch.arm} arm did not reach its target within {cfg.settle_timeout_s:g} s "
                    f"(joint error {err:.2f}°)"
                )
            time.sleep(cfg.egm_period_s)

    def _gripper_command(self, arm: Arm, target: GripperState) -> str | None:
        cfg, io = self.config, self.config.io
        if target is GripperState.CAGE:
            command = _SG_MOVE_TO
            width_mm = min(io.open_mm, 2000.0 * cfg.cable_radius_m + io.cage_clearance_mm)
        elif target is GripperState.GRIP:
            command, width_mm = _SG_GRIP_IN, 0.0
        else:
            command, width_mm = _SG_GRIP_OUT, io.open_mm
        self._rws.set_analog(io.signal(io.state_signal, arm), command)
        self._rws.set_analog(io.signal(io.position_signal, arm), round(width_mm, 1))
        self._rws.set_digital(io.run_signal, True)
        self._rws.set_digital(io.run_signal, False)
        self._gripper[arm] = target
        # Settled when the measured opening stops changing (a grip stops on the cable).
        deadline = time.monotonic() + cfg.gripper_timeout_s
        signal = io.signal(io.actual_position_signal, arm)
        last = math.nan
        still = 0
        time.sleep(0.05)
        while time.monotonic() < deadline:
            if self._stop.is_set():
                return None
            pos = self._rws.get_analog(signal)
            still = still + 1 if abs(pos - last) < 1e-6 else 0
            last = pos
            if still >= 3:
                return None
            time.sleep(0.03)
        return f"the {arm} gripper did not settle within {cfg.gripper_timeout_s:g} s"


def _nearest_limit(q: npt.NDArray[np.float64]) -> str:
    """'joint 6 at -220° (limit -229°)': the joint closest to one of its limits."""
    to_lower = q - yk.JOINT_LOWER_RAD
    to_upper = yk.JOINT_UPPER_RAD - q
    k = int(np.argmin(np.minimum(to_lower, to_upper)))
    limit = yk.JOINT_LOWER_RAD[k] if to_lower[k] < to_upper[k] else yk.JOINT_UPPER_RAD[k]
    return (
        f"joint {JOINT_NUMBERS[k]} at {math.degrees(q[k]):.0f}° (limit {math.degrees(limit):.0f}°)"
    )


_SWITCH_INTERVAL_S = 0.0005


def _tighten_gil_switch_interval() -> None:
    """Let the EGM threads take the GIL within a fraction of their 4 ms period.

    With CPython's default 5 ms switch interval, a thread that computes (IK, the GUI)
    delays every other thread by up to 5 ms per hand-over, and the 250 Hz replies bunch
    up. The setting is process-wide, which is what a real-time stream in this process needs.
    """
    if sys.getswitchinterval() > _SWITCH_INTERVAL_S:
        sys.setswitchinterval(_SWITCH_INTERVAL_S)


def _slerp(
    R0: npt.NDArray[np.float64], R1: npt.NDArray[np.float64], s: float
) -> npt.NDArray[np.float64]:
    """Rotation a fraction ``s`` of the way from ``R0`` to ``R1`` (about their relative axis)."""
    R_rel = R1 @ R0.T
    cos_a = float(np.clip((np.trace(R_rel) - 1.0) / 2.0, -1.0, 1.0))
    angle = math.acos(cos_a)
    if angle < 1e-9:
        return R1.copy()
    axis = np.array(
        [R_rel[2, 1] - R_rel[1, 2], R_rel[0, 2] - R_rel[2, 0], R_rel[1, 0] - R_rel[0, 1]]
    )
    norm = float(np.linalg.norm(axis))
    if norm < 1e-9:
        return R1.copy() if s > 0.5 else R0.copy()
    axis /= norm
    a = s * angle
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R_s = np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K
    return R_s @ R0
