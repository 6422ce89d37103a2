"""A fake YuMi IRC5 controller on 127.0.0.1: EGM per arm at 250 Hz and the RWS endpoints the backend uses.

It lets the real backend (and the GUI) run without a robot. Like the real controller it is
the EGM UDP *client*: once RAPID is started over RWS it sends ``EgmRobot`` packets (the
protobuf messages of ``abb_robot_client``) every period to each arm's port, and integrates
the joint commands that come back, velocity-limited by the URDF joint speeds. When no command
arrives in a period the arm holds still (the controller's supervision of a silent sensor).
The arms start at ABB's calibration pose (``HOME_RAD``), as a YuMi does after power-on.

The SmartGrippers behave as through the StateMachine add-in: the RAPID variables
``TRobSG/command_input`` and ``TRobSG/target_position_input`` of each task, run on a rising
edge of ``RUN_SG_ROUTINE``; an uncalibrated gripper ignores every command but CALIBRATE
(and INITIALIZE); ``hand_ActualPosition_{L,R}`` (0.1 mm) and ``hand_StatusCalibrated_{L,R}``
read back. RWS sessions follow the controller's: a cookie per login, ended by ``/logout``.

Fault injection: :attr:`FakeYuMiController.drop_probability` drops packets both ways,
:attr:`~FakeYuMiController.lag_s` delays the feedback, :meth:`~FakeYuMiController.vanish` makes
the controller go silent (EGM stops, RWS stops answering), :meth:`~FakeYuMiController.silence_arm`
stops one arm's EGM only, :meth:`~FakeYuMiController.hang_rws` makes RWS stop answering while
EGM goes on, :meth:`~FakeYuMiController.motors_off` switches the motors off, and
:meth:`~FakeYuMiController.emergency_stop` / :meth:`~FakeYuMiController.guard_stop` stop EGM
and report the stop over RWS.

Every socket is bound to 127.0.0.1; every loop is bounded by :meth:`close`.
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import heapq
import hmac
import json
import logging
import random
import secrets
import socket
import threading
import time
from collections.abc import Mapping
from http.cookies import SimpleCookie
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from types import TracebackType
from typing import Any
from urllib.parse import parse_qs, urlsplit

import numpy as np
import numpy.typing as npt
from abb_robot_client._egm_protobuf import egm_pb2 as _egm_pb2
from google.protobuf.message import DecodeError

from craft_ui.board import Board
from craft_ui.planner.plan import ARMS, Arm
from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.real.backend import YuMiBackend, _tighten_gil_switch_interval
from craft_ui.robot.real.camera import OverheadView
from craft_ui.robot.real.config import YuMiConfig
from craft_ui.robot.real.egm import joints_from_egm, joints_to_egm
from craft_ui.robot.real.errors import ControllerError

log = logging.getLogger(__name__)
# The generated protobuf module builds its classes at import time; pyright cannot see them.
egm_pb2: Any = _egm_pb2

LOOPBACK = "127.0.0.1"
_GRIPPER_SPEED_MM_S = 50.0
_GRIPPER_OPEN_MM = 25.0
_CALIBRATION_S = 0.2
_SIDE: dict[str, Arm] = {"L": "left", "R": "right"}
_TASKS: dict[str, Arm] = {"T_ROB_L": "left", "T_ROB_R": "right"}
_SG_VARS = ("command_input", "target_position_input")
_SESSION_COOKIE = "-http-session-"


@dataclasses.dataclass(frozen=True)
class ReceivedCommand:
    """One joint command the fake received: when (``time.monotonic()``) and what (physical, rad)."""

    time_s: float
    q_rad: tuple[float, ...]


class _Gripper:
    """A SmartGripper finger pair that moves at constant speed to its target opening.

    It moves only once calibrated (CALIBRATE takes ``_CALIBRATION_S`` and ends open).
    """

    def __init__(self, calibrated: bool) -> None:
        self._pos_mm = _GRIPPER_OPEN_MM
        self._target_mm = _GRIPPER_OPEN_MM
        self._t = time.monotonic()
        self._calibrated_at: float | None = self._t if calibrated else None
        self.jammed = False

    def calibrated(self) -> bool:
        return self._calibrated_at is not None and time.monotonic() >= self._calibrated_at

    def calibrate(self) -> None:
        self.position_mm()
        self._calibrated_at = time.monotonic() + _CALIBRATION_S
        self._target_mm = _GRIPPER_OPEN_MM

    def position_mm(self) -> float:
        now = time.monotonic()
        step = _GRIPPER_SPEED_MM_S * (now - self._t)
        self._t = now
        d = self._target_mm - self._pos_mm
        self._pos_mm += max(-step, min(step, d))
        return self._pos_mm

    def move_to(self, target_mm: float) -> None:
        if not self.calibrated() or self.jammed:
            return  # a SmartGripper moves only once calibrated
        self.position_mm()
        self._target_mm = max(0.0, min(_GRIPPER_OPEN_MM, target_mm))


class FakeYuMiController:
    """See the module docstring.

    Args:
        egm_ports: the backend's EGM port per arm on 127.0.0.1 (may be set later with
            :meth:`set_egm_ports`, as the real controller's UdpUc configuration).
        period_s: EGM cycle.
        seed: seed of the packet-drop draws.
        initial_q_rad: start joints per arm (physical order); ABB's calibration pose by default.
        opmode: operating mode reported over RWS.
        grippers_calibrated: whether the SmartGrippers start calibrated (after power-on
            they are not).
        statemachine: whether the tasks hold the StateMachine add-in's ``TRobSG`` module.
        cable_mm: where a GRIP_IN stops (the diameter of the cable in the jaws).
        rws_port: the RWS port on 127.0.0.1 (0 picks a free one).
        username: the RWS user (HTTP Digest authentication, as on the controller).
        password: its password.
    """

    def __init__(
        self,
        *,
        egm_ports: Mapping[Arm, int] | None = None,
        period_s: float = 0.004,
        seed: int = 0,
        initial_q_rad: Mapping[Arm, npt.ArrayLike] | None = None,
        opmode: str = "AUTO",
        rws_port: int = 0,
        username: str = "Default User",
        password: str = "robotics",
        grippers_calibrated: bool = False,
        statemachine: bool = True,
        cable_mm: float = 5.0,
    ) -> None:
        self.username = username
        self.password = password
        self._nonces: set[str] = set()
        self.period_s = period_s
        self._rws_port_wanted = rws_port
        self.drop_probability = 0.0
        """Probability that any one EGM packet (either way) is lost."""
        self.lag_s = 0.0
        """Extra delay of every feedback packet."""
        self.rapid_stop_lag_s = 0.0
        """How long a RAPID stop request takes to land (a busy controller answers late)."""
        self.opmode = opmode
        self.ctrl_state = "motoron"
        self.rapid_running = False
        self._rng = random.Random(seed)
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._vanished = threading.Event()
        self._targets: dict[Arm, int] = dict(egm_ports or {})
        q0 = initial_q_rad or yk.HOME_RAD
        self._q: dict[Arm, npt.NDArray[np.float64]] = {
            arm: np.array(q0[arm], dtype=float) for arm in ARMS
        }
        self._commands: dict[Arm, collections.deque[ReceivedCommand]] = {
            arm: collections.deque(maxlen=200_000) for arm in ARMS
        }
        self._grippers: dict[Arm, _Gripper] = {arm: _Gripper(grippers_calibrated) for arm in ARMS}
        self.cable_mm = cable_mm
        self.statemachine = statemachine
        self.rapid_data: dict[tuple[str, str], float] = {
            (task, var): 0.0 for task in _TASKS for var in _SG_VARS
        }
        """``(task, variable)`` → value of the ``TRobSG`` variables."""
        self.sg_commands: list[tuple[Arm, int, float]] = []
        """Every SmartGripper command run: (arm, command code, target mm)."""
        self._silent: set[Arm] = set()
        self.signal_paths = "any"
        """Which signal paths RWS answers: ``any``, ``name`` (``signals/NAME`` only) or
        ``device`` (``signals/NETWORK/DEVICE/NAME`` only)."""
        self.calibration_status = True
        """Whether the hand_StatusCalibrated signals exist."""
        self.jam_calibration = False
        self._sg_busy_until: dict[str, float] = {}
        """A CALIBRATE command is taken but never completes."""
        self._rws_hung = threading.Event()
        self._hanging_requests = 0
        self._sessions: set[str] = set()
        self.logins = 0
        """RWS sessions opened (a successful login without a session cookie)."""
        self._last_motion: dict[Arm, float] = {}
        self.signals: dict[str, float] = {}
        self.rws_log: collections.deque[str] = collections.deque(maxlen=1000)
        """``METHOD path`` of each RWS request, newest last."""
        self._t0 = time.monotonic()
        self._threads: list[threading.Thread] = []
        self._http: ThreadingHTTPServer | None = None

    # -- lifecycle ----------------------------------------------------------------------

    def start(self) -> FakeYuMiController:
        """Start the RWS server and both EGM peers (idempotent). Returns self."""
        if self._http is not None:
            return self
        _tighten_gil_switch_interval()
        try:
            self._http = ThreadingHTTPServer((LOOPBACK, self._rws_port_wanted), _make_handler(self))
        except OSError as err:
            raise ControllerError(
                f"the fake controller cannot listen on {LOOPBACK}:{self._rws_port_wanted} "
                f"({err.strerror}): choose another --rws-port"
            ) from None
        self._http.daemon_threads = True
        t = threading.Thread(
            target=self._http.serve_forever,
            kwargs={"poll_interval": 0.05},
            name="fake-rws",
            daemon=True,
        )
        t.start()
        self._threads.append(t)
        for arm in ARMS:
            t = threading.Thread(
                target=self._egm_loop, args=(arm,), name=f"fake-egm-{arm}", daemon=True
            )
            t.start()
            self._threads.append(t)
        return self

    def close(self) -> None:
        """Stop everything and release the sockets (idempotent)."""
        self._closing.set()
        if self._http is not None:
            self._http.shutdown()
            self._http.server_close()
            self._http = None
        for t in self._threads:
            t.join(timeout=1.0)
        self._threads.clear()

    def __enter__(self) -> FakeYuMiController:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def rws_port(self) -> int:
        if self._http is None:
            raise RuntimeError("the fake controller is not started")
        return int(self._http.server_address[1])

    def backend(
        self, board: Board, *, view: OverheadView | None = None, **config: Any
    ) -> YuMiBackend:
        """A real backend wired to this fake: its RWS port, and EGM on free local ports.

        The watchdog is 0.5 s (the backend's default) unless given: the fake shares the
        backend's process (and GIL), and on a loaded machine its packets can be late by
        more than a real controller's ever are.

        Args:
            board: the board the backend works on.
            view: the backend's overhead camera, if any.
            **config: further :class:`~craft_ui.robot.real.config.YuMiConfig` fields.
        """
        cfg = YuMiConfig(
            **{
                "host": LOOPBACK,
                "rws_port": self.rws_port,
                "egm_ports": {"left": 0, "right": 0},
                "egm_period_s": self.period_s,
                "watchdog_s": 0.5,
                **config,
            }
        )
        backend = YuMiBackend(board, cfg, view=view)
        self.set_egm_ports(backend.open_ports())
        return backend

    def set_egm_ports(self, ports: Mapping[Arm, int]) -> None:
        """Where to send each arm's EGM packets (on 127.0.0.1)."""
        with self._lock:
            self._targets.update(ports)

    # -- fault injection ----------------------------------------------------------------

    def vanish(self) -> None:
        """Go silent: no more EGM packets, RWS requests get no answer."""
        self._vanished.set()

    def silence_arm(self, arm: Arm) -> None:
        """Stop sending (and applying) one arm's EGM; the other arm and RWS go on."""
        with self._lock:
            self._silent.add(arm)

    def hang_rws(self) -> None:
        """RWS stops answering (requests hang until :meth:`release_rws` or close); EGM goes on."""
        self._rws_hung.set()

    def release_rws(self) -> None:
        self._rws_hung.clear()

    @property
    def hanging_rws_requests(self) -> int:
        """RWS requests held unanswered by :meth:`hang_rws` right now."""
        with self._lock:
            return self._hanging_requests

    def jam_gripper(self, arm: Arm) -> None:
        """The arm's gripper accepts commands but its fingers no longer move."""
        with self._lock:
            g = self._grippers[arm]
            g.position_mm()
            g.jammed = True

    def motors_off(self) -> None:
        """Switch the motors off (as the enabling device would): the arms freeze."""
        with self._lock:
            self.ctrl_state = "motoroff"

    def emergency_stop(self) -> None:
        """Emergency stop: motors off, RAPID stopped, EGM stops; RWS reports it."""
        with self._lock:
            self.ctrl_state = "emergencystop"
            self.rapid_running = False

    def guard_stop(self) -> None:
        """Guard stop (safety circuit open): motors off, EGM stops; RWS reports it."""
        with self._lock:
            self.ctrl_state = "guardstop"

    @property
    def open_sessions(self) -> int:
        """RWS sessions logged in and not logged out."""
        with self._lock:
            return len(self._sessions)

    def gripper_calibrated(self, arm: Arm) -> bool:
        with self._lock:
            return self._grippers[arm].calibrated()

    # -- observation --------------------------------------------------------------------

    def joints(self, arm: Arm) -> npt.NDArray[np.float64]:
        """The arm's current joints (physical order, rad)."""
        with self._lock:
            return self._q[arm].copy()

    def commands(self, arm: Arm) -> list[ReceivedCommand]:
        """Every joint command received for the arm, oldest first."""
        with self._lock:
            return list(self._commands[arm])

    def last_motion_time(self, arm: Arm) -> float | None:
        """``time.monotonic()`` of the last period in which the arm's joints changed."""
        with self._lock:
            return self._last_motion.get(arm)

    def last_command_time(self) -> float | None:
        """``time.monotonic()`` of the last command received on either arm."""
        with self._lock:
            times = [c[-1].time_s for c in self._commands.values() if c]
        return max(times) if times else None

    def gripper_mm(self, arm: Arm) -> float:
        with self._lock:
            return self._grippers[arm].position_mm()

    # -- EGM peer -----------------------------------------------------------------------

    def _egm_loop(self, arm: Arm) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((LOOPBACK, 0))
        sock.setblocking(False)
        seqno = 0
        delayed: list[tuple[float, int, bytes, tuple[str, int]]] = []
        vmax = yk.JOINT_VMAX_RAD_S * self.period_s
        next_t = time.monotonic()
        try:
            while not self._closing.is_set():
                next_t += self.period_s
                delay = next_t - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                elif delay < -5 * self.period_s:
                    next_t = time.monotonic()  # fell far behind (a loaded machine): resync
                q_cmd = self._drain_commands(arm, sock)
                if self._vanished.is_set() or arm in self._silent:
                    continue
                with self._lock:
                    motors_on = self.ctrl_state == "motoron"
                    running = self.rapid_running
                    target = self._targets.get(arm)
                    if motors_on and running and q_cmd is not None:
                        q = self._q[arm]
                        self._q[arm] = q + np.clip(q_cmd - q, -vmax, vmax)
                        if not np.array_equal(self._q[arm], q):
                            self._last_motion[arm] = time.monotonic()
                    # No command this period: hold still.
                    q_now = self._q[arm].copy()
                    ctrl_state = self.ctrl_state
                if target is None or not (running or ctrl_state != "motoron"):
                    continue
                if ctrl_state in ("emergencystop", "guardstop"):
                    continue  # the safety stop ends the EGM session: the controller goes quiet
                seqno += 1
                msg = self._robot_message(seqno, q_now, motors_on, running)
                now = time.monotonic()
                if self.drop_probability > 0 and self._rng.random() < self.drop_probability:
                    continue
                heapq.heappush(delayed, (now + self.lag_s, seqno, msg, (LOOPBACK, target)))
                while delayed and delayed[0][0] <= now:
                    _, _, data, addr = heapq.heappop(delayed)
                    try:
                        sock.sendto(data, addr)
                    except OSError:
                        pass
        finally:
            sock.close()

    def _drain_commands(self, arm: Arm, sock: socket.socket) -> npt.NDArray[np.float64] | None:
        q_cmd: npt.NDArray[np.float64] | None = None
        for _ in range(64):
            try:
                data, _addr = sock.recvfrom(65536)
            except (BlockingIOError, OSError):
                break
            if self._vanished.is_set():
                continue
            if self.drop_probability > 0 and self._rng.random() < self.drop_probability:
                continue
            sensor = egm_pb2.EgmSensor()
            try:
                sensor.ParseFromString(data)
                q = joints_from_egm(
                    list(sensor.planned.joints.joints), list(sensor.planned.externalJoints.joints)
                )
            except (DecodeError, ValueError) as err:
                log.warning("fake controller: bad EgmSensor for the %s arm: %s", arm, err)
                continue
            if not np.all(np.isfinite(q)):
                continue
            q_cmd = q
            with self._lock:
                self._commands[arm].append(ReceivedCommand(time.monotonic(), tuple(q.tolist())))
        return q_cmd

    def _robot_message(
        self, seqno: int, q: npt.NDArray[np.float64], motors_on: bool, running: bool
    ) -> bytes:
        m = egm_pb2.EgmRobot()
        m.header.seqno = seqno
        m.header.tm = int(1000 * (time.monotonic() - self._t0)) & 0xFFFFFFFF
        m.header.mtype = egm_pb2.EgmHeader.MSGTYPE_DATA
        rax, eax = joints_to_egm(q)
        m.feedBack.joints.joints.extend(rax.tolist())
        m.feedBack.externalJoints.joints.extend(eax.tolist())
        m.planned.joints.joints.extend(rax.tolist())
        m.planned.externalJoints.joints.extend(eax.tolist())
        m.motorState.state = (
            egm_pb2.EgmMotorState.MOTORS_ON if motors_on else egm_pb2.EgmMotorState.MOTORS_OFF
        )
        m.mciState.state = (
            egm_pb2.EgmMCIState.MCI_RUNNING
            if motors_on and running
            else egm_pb2.EgmMCIState.MCI_STOPPED
        )
        m.rapidExecState.state = (
            egm_pb2.EgmRapidCtrlExecState.RAPID_RUNNING
            if running
            else egm_pb2.EgmRapidCtrlExecState.RAPID_STOPPED
        )
        m.mciConvergenceMet = True
        return m.SerializeToString()

    # -- RWS ----------------------------------------------------------------------------

    def _rws(
        self, method: str, path: str, query: dict[str, str], form: dict[str, str]
    ) -> tuple[int, Any]:
        """Handle one RWS request; returns (HTTP status, JSON body or None)."""
        parts = [p for p in path.strip("/").split("/") if p]
        action = query.get("action")
        with self._lock:
            self.rws_log.append(f"{method} {path}" + (f"?action={action}" if action else ""))
            if parts == ["rw", "panel", "ctrlstate"]:
                if method == "GET":
                    return 200, _state({"ctrlstate": self.ctrl_state})
                if action == "setctrlstate":
                    wanted = form.get("ctrl-state", "")
                    if self.ctrl_state in ("emergencystop", "guardstop") and wanted == "motoron":
                        return _error("motors cannot be switched on in emergency or guard stop")
                    if wanted not in ("motoron", "motoroff"):
                        return _error(f"bad ctrl-state '{wanted}'")
                    if self.opmode != "AUTO":
                        return _error("motors can only be switched on remotely in AUTO")
                    self.ctrl_state = wanted
                    return 204, None
            if parts == ["rw", "panel", "opmode"] and method == "GET":
                return 200, _state({"opmode": self.opmode})
            if parts == ["rw", "rapid", "execution"]:
                if method == "GET":
                    return 200, _state(
                        {
                            "ctrlexecstate": "running" if self.rapid_running else "stopped",
                            "cycle": "asis",
                        }
                    )
                if action == "start":
                    if self.ctrl_state != "motoron":
                        return _error(f"cannot start RAPID: controller is in {self.ctrl_state}")
                    self.rapid_running = True
                    return 204, None
                if action == "stop":
                    self.rapid_running = False
                    return 204, None
                if action == "resetpp":
                    return 204, None
            if parts == ["rw", "rapid", "tasks"] and method == "GET":
                return 200, {
                    "_embedded": {
                        "_state": [
                            {
                                "name": t,
                                "type": "normal",
                                "taskstate": "started",
                                "excstate": "ready",
                                "active": "On",
                                "motiontask": "TRUE",
                            }
                            for t in ("T_ROB_L", "T_ROB_R")
                        ]
                    }
                }
            if (
                len(parts) == 4
                and parts[:3] == ["rw", "rapid", "tasks"]
                and action in ("activate", "deactivate")
            ):
                return 204, None
            if parts[:3] == ["rw", "iosystem", "signals"] and len(parts) in (4, 6):
                signal = parts[-1]
                if (self.signal_paths, len(parts)) in (("name", 6), ("device", 4)):
                    return _error(f"no resource {path}", status=404)
                if method == "GET":
                    if signal not in self._known_signals():
                        return _error(f"no signal {signal}", status=404)
                    return 200, _state({"name": signal, "lvalue": _fmt(self._signal(signal))})
                if action == "set":
                    try:
                        value = float(form.get("lvalue", ""))
                    except ValueError:
                        return _error(f"bad lvalue for {signal}")
                    self._set_signal(signal, value)
                    return 204, None
            if parts[:5] == ["rw", "rapid", "symbol", "data", "RAPID"] and len(parts) == 8:
                task, module, var = parts[5:]
                key = (task, var)
                if module != "TRobSG" or not self.statemachine or key not in self.rapid_data:
                    return _error(f"no RAPID symbol {task}/{module}/{var}", status=400)
                if method == "GET":
                    self._busy(task)  # a finished command reads NONE
                    return 200, _state({"value": _fmt(self.rapid_data[key])})
                if action == "set":
                    try:
                        self.rapid_data[key] = float(form.get("value", ""))
                    except ValueError:
                        return _error(f"bad value for {task}/{module}/{var}")
                    return 204, None
            if parts == ["logout"]:
                return 204, None
        return 404, {"_embedded": {"status": {"code": -1073445865, "msg": f"no resource {path}"}}}

    def _busy(self, task: str) -> bool:
        """Whether the task's routine still runs a command (a calibration takes a while);
        once it is done, its command_input is NONE again."""
        until = self._sg_busy_until.get(task)
        if until is not None and time.monotonic() < until:
            return True
        if until is not None:
            del self._sg_busy_until[task]
            self.rapid_data[(task, "command_input")] = 0.0
        return False

    def _known_signals(self) -> set[str]:
        names = {"RUN_SG_ROUTINE", *self.signals}
        for side in _SIDE:
            names.add(f"hand_ActualPosition_{side}")
            if self.calibration_status:
                names.add(f"hand_StatusCalibrated_{side}")
        return names

    def _signal(self, name: str) -> float:
        if name.startswith("hand_ActualPosition_") and name[-1] in _SIDE:
            return round(self._grippers[_SIDE[name[-1]]].position_mm() * 10.0)
        if name.startswith("hand_StatusCalibrated_") and name[-1] in _SIDE:
            return 1.0 if self._grippers[_SIDE[name[-1]]].calibrated() else 0.0
        return self.signals.get(name, 0.0)

    def _set_signal(self, name: str, value: float) -> None:
        rising = name == "RUN_SG_ROUTINE" and value and not self.signals.get(name, 0.0)
        self.signals[name] = value
        if not rising or not self.statemachine or not self.rapid_running:
            return
        # The add-in's routine runs in each task; a task whose command is NONE does nothing.
        for task, arm in _TASKS.items():
            if self._busy(task):
                continue  # the routine is still on its last command
            command = int(self.rapid_data[(task, "command_input")])
            target = self.rapid_data[(task, "target_position_input")]
            gripper = self._grippers[arm]
            if command == 0:
                continue
            self.sg_commands.append((arm, command, target))
            if command in (1, 2):  # INITIALIZE, CALIBRATE: NONE again once calibrated
                if self.jam_calibration:
                    self._sg_busy_until[task] = float("inf")
                else:
                    gripper.calibrate()
                    self._sg_busy_until[task] = time.monotonic() + _CALIBRATION_S
                continue
            if command == 3:  # MOVE_TO
                gripper.move_to(target)
            elif command == 4:  # GRIP_IN: the fingers stop on the cable
                gripper.move_to(self.cable_mm)
            elif command == 5:  # GRIP_OUT
                gripper.move_to(_GRIPPER_OPEN_MM)
            self.rapid_data[(task, "command_input")] = 0.0


_REALM = "validusers@robapi.abb"


def _md5(text: str) -> str:
    return hashlib.md5(text.encode()).hexdigest()


def _digest_ok(ctrl: FakeYuMiController, method: str, header: str | None) -> bool:
    """Check an HTTP Digest (RFC 2617, MD5, qop=auth) Authorization header."""
    if not header or not header.startswith("Digest "):
        return False
    fields = dict(
        (k.strip(), v.strip().strip('"'))
        for k, v in (part.split("=", 1) for part in header[7:].split(",") if "=" in part)
    )
    needed = ("username", "realm", "nonce", "uri", "response", "nc", "cnonce", "qop")
    if any(k not in fields for k in needed) or fields["nonce"] not in ctrl._nonces:
        return False
    if fields["username"] != ctrl.username or fields["realm"] != _REALM:
        return False
    ha1 = _md5(f"{ctrl.username}:{_REALM}:{ctrl.password}")
    ha2 = _md5(f"{method}:{fields['uri']}")
    expected = _md5(
        f"{ha1}:{fields['nonce']}:{fields['nc']}:{fields['cnonce']}:{fields['qop']}:{ha2}"
    )
    return hmac.compare_digest(expected, fields["response"])


def _state(obj: dict[str, Any]) -> dict[str, Any]:
    return {"_embedded": {"_state": [obj]}}


def _error(msg: str, status: int = 400) -> tuple[int, Any]:
    return status, {"_embedded": {"status": {"code": -1073445859, "msg": msg}}}


def _fmt(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else str(value)


def _make_handler(ctrl: FakeYuMiController) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        def _handle(self, method: str) -> None:
            if ctrl._vanished.is_set():
                # A controller that has gone away: say nothing (the client times out).
                ctrl._closing.wait(2.0)
                self.close_connection = True
                return
            if ctrl._rws_hung.is_set():
                with ctrl._lock:
                    ctrl._hanging_requests += 1
                try:
                    while ctrl._rws_hung.is_set() and not ctrl._closing.is_set():
                        ctrl._closing.wait(0.02)  # a hanging RWS: the client times out
                finally:
                    with ctrl._lock:
                        ctrl._hanging_requests -= 1
            if ctrl._closing.is_set():
                self.close_connection = True
                return
            length = int(self.headers.get("Content-Length") or 0)
            body = self.rfile.read(length).decode("utf-8") if length else ""
            if not _digest_ok(ctrl, method, self.headers.get("Authorization")):
                nonce = secrets.token_hex(16)
                with ctrl._lock:
                    ctrl._nonces.add(nonce)
                self.send_response(401)
                self.send_header(
                    "WWW-Authenticate", f'Digest realm="{_REALM}", nonce="{nonce}", qop="auth"'
                )
                self.send_header("Content-Type", "text/plain")
                self.send_header("Content-Length", "0")
                self.end_headers()
                return
            url = urlsplit(self.path)
            query = {k: v[0] for k, v in parse_qs(url.query).items()}
            form = {k: v[0] for k, v in parse_qs(body).items()}
            cookie = SimpleCookie(self.headers.get("Cookie") or "")
            session = cookie[_SESSION_COOKIE].value if _SESSION_COOKIE in cookie else None
            new_session = None
            with ctrl._lock:
                if session not in ctrl._sessions:
                    new_session = secrets.token_hex(8)
                    ctrl._sessions.add(new_session)
                    ctrl.logins += 1
                    session = new_session
                if url.path.strip("/") == "logout":
                    ctrl._sessions.discard(session)
            if query.get("action") == "stop" and url.path.strip("/") == "rw/rapid/execution":
                ctrl._closing.wait(ctrl.rapid_stop_lag_s)
            status, payload = ctrl._rws(method, url.path, query, form)
            data = b"" if payload is None else json.dumps(payload).encode()
            self.send_response(status)
            if new_session is not None:
                self.send_header("Set-Cookie", f"{_SESSION_COOKIE}={new_session}; Path=/")
            if data:
                self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def do_GET(self) -> None:
            self._handle("GET")

        def do_POST(self) -> None:
            self._handle("POST")

        def log_message(self, format: str, *args: Any) -> None:
            pass

    return Handler
