"""One EGM joint-streaming channel per arm: the controller clocks it, each of its packets gets one reply.

The controller is the UDP client (its UdpUc device sends ``EgmRobot`` at 250 Hz to our port);
every packet received is answered with exactly one ``EgmSensor`` carrying the next joint
setpoint: the next sample of the trajectory being played, or the hold position when there
is none. Because the stream is clocked by the controller, a lost packet delays the
trajectory by one period rather than skipping a sample.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import socket
import threading
import time

import numpy as np
import numpy.typing as npt
from abb_robot_client.egm import EGM
from google.protobuf.message import DecodeError

from craft_ui.planner.plan import Arm

log = logging.getLogger(__name__)


def joints_from_egm(
    rax_deg: npt.ArrayLike, eax_deg: npt.ArrayLike | None
) -> npt.NDArray[np.float64]:
    """EGM joints (rax_1…rax_6 and the external axis eax_a, degrees) → physical order, radians.

    The YuMi's 7th axis is RAPID's external axis ``eax_a``; physically it sits between
    joints 2 and 3, so the physical order is (1, 2, 7, 3, 4, 5, 6).
    """
    r = np.asarray(rax_deg, dtype=float)
    if r.shape != (6,):
        raise ValueError(f"expected 6 robot axes from EGM, got {r.shape[0] if r.ndim else 0}")
    e = np.asarray(eax_deg if eax_deg is not None else [], dtype=float)
    j7 = float(e[0]) if e.size else 0.0
    return np.radians(np.array([r[0], r[1], j7, r[2], r[3], r[4], r[5]]))


def joints_to_egm(q_rad: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Physical-order radians → (rax_1…rax_6 in degrees, [eax_a] in degrees)."""
    q = np.degrees(np.asarray(q_rad, dtype=float))
    return q[[0, 1, 3, 4, 5, 6]], q[[2]]


class _BoundEGM(EGM):
    """abb_robot_client's EGM client, bound to one address instead of every interface."""

    def __init__(self, host: str, port: int) -> None:
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.bind((host, port))
        self.send_sequence_number = 0
        self.egm_addr = None
        self.count = 0


@dataclasses.dataclass(frozen=True)
class ChannelState:
    """A snapshot of one arm's EGM channel.

    Attributes:
        q_rad: last measured joints (physical order), or None before the first packet.
        q_cmd_rad: last commanded joints, or None before the first command.
        robot_time_s: the controller's clock of the last packet (header ``tm``), seconds.
        rx_count: packets received.
        tx_count: commands sent.
        last_tx_monotonic_s: ``time.monotonic()`` of the last command sent, or None.
        motors_on: the controller reports motors on.
        rapid_running: the controller reports RAPID running.
        streaming: commands are being sent in reply to packets.
        playing: a trajectory is being played.
        fault: one line describing why the channel stopped, or None.
    """

    q_rad: npt.NDArray[np.float64] | None
    q_cmd_rad: npt.NDArray[np.float64] | None
    robot_time_s: float
    rx_count: int
    tx_count: int
    last_tx_monotonic_s: float | None
    motors_on: bool
    rapid_running: bool
    streaming: bool
    playing: bool
    fault: str | None


class EgmChannel:
    """EGM joint streaming for one arm (see the module docstring).

    The receive thread runs from :meth:`open` to :meth:`close`. Commands are only sent
    between :meth:`start_streaming` and :meth:`halt` (or a fault). :meth:`halt` holds the
    channel's lock, so once it returns no further command leaves this channel.
    """

    def __init__(
        self,
        arm: Arm,
        host: str,
        port: int,
        *,
        watchdog_s: float,
        max_step_rad: npt.ArrayLike | None = None,
        lower_rad: npt.ArrayLike | None = None,
        upper_rad: npt.ArrayLike | None = None,
    ) -> None:
        self.arm: Arm = arm
        # Last line of defence, whatever the trajectory says: no command moves a joint more
        # than max_step_rad from the previous one, or past a joint limit. A sample the clamp
        # cannot reach is held until it is, so the trajectory slows down instead of jumping.
        self._max_step = None if max_step_rad is None else np.asarray(max_step_rad, dtype=float)
        self._lower = None if lower_rad is None else np.asarray(lower_rad, dtype=float)
        self._upper = None if upper_rad is None else np.asarray(upper_rad, dtype=float)
        self._host = host
        self._requested_port = port
        self._watchdog_s = watchdog_s
        self._egm: _BoundEGM | None = None
        self._thread: threading.Thread | None = None
        self._closing = threading.Event()
        self._lock = threading.Lock()
        self._first_packet = threading.Event()
        self._q: npt.NDArray[np.float64] | None = None
        self._q_cmd: npt.NDArray[np.float64] | None = None
        self._hold: npt.NDArray[np.float64] | None = None
        self._traj: npt.NDArray[np.float64] | None = None
        self._traj_i = 0
        self._traj_done = threading.Event()
        self._traj_done.set()
        self._robot_time_s = 0.0
        self._rx = 0
        self._tx = 0
        self._last_rx: float | None = None
        self._last_tx: float | None = None
        self._tx_times: collections.deque[float] = collections.deque(maxlen=8192)
        self._motors_on = False
        self._rapid_running = False
        self._streaming = False
        self._fault: str | None = None

    @property
    def port(self) -> int:
        """The bound local port (after :meth:`open`)."""
        if self._egm is None:
            return self._requested_port
        return int(self._egm.socket.getsockname()[1])

    def open(self) -> None:
        """Bind the socket and start receiving (idempotent)."""
        if self._thread is not None:
            return
        try:
            self._egm = _BoundEGM(self._host, self._requested_port)
        except OSError as err:
            from craft_ui.robot.real.errors import ControllerError

            raise ControllerError(
                f"cannot bind the {self.arm} arm's EGM port {self._host}:{self._requested_port} "
                f"({err.strerror}): is another program using it?"
            ) from None
        # A port picked by the OS stays this channel's port: the controller keeps sending there.
        self._requested_port = int(self._egm.socket.getsockname()[1])
        self._closing.clear()
        self._thread = threading.Thread(target=self._run, name=f"egm-{self.arm}", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop sending, stop the thread, release the socket (idempotent)."""
        self.halt()
        self._closing.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        if self._egm is not None:
            self._egm.close()
            self._egm = None

    def wait_first_packet(self, timeout_s: float) -> bool:
        return self._first_packet.wait(timeout_s)

    def reset_first_packet(self) -> None:
        self._first_packet.clear()

    def start_streaming(self) -> None:
        """Begin answering packets, holding the measured position; clears a previous fault."""
        with self._lock:
            self._hold = None if self._q is None else self._q.copy()
            self._q_cmd = None
            self._traj = None
            self._traj_done.set()
            self._fault = None
            self._last_rx = time.monotonic()
            self._streaming = True

    def halt(self) -> None:
        """Send nothing more from now on (STOP). Safe from any thread."""
        with self._lock:
            self._streaming = False
            self._traj = None
            self._traj_done.set()

    def play(self, traj_rad: npt.NDArray[np.float64]) -> threading.Event:
        """Play a joint trajectory (N, 7), one sample per controller packet.

        Returns:
            An event set when the last sample has been sent, or the channel halted or faulted.
        """
        if traj_rad.ndim != 2 or traj_rad.shape[1] != 7 or not np.all(np.isfinite(traj_rad)):
            raise ValueError(
                f"trajectory must be a finite (N, 7) array, got shape {traj_rad.shape}"
            )
        with self._lock:
            done = threading.Event()
            if not self._streaming or self._fault is not None:
                done.set()
                return done
            self._traj = traj_rad
            self._traj_i = 0
            self._traj_done = done
            return done

    def recent_tx_times(self) -> list[float]:
        """``time.monotonic()`` of the most recent commands sent (up to 8192), oldest first."""
        with self._lock:
            return list(self._tx_times)

    def state(self) -> ChannelState:
        with self._lock:
            return ChannelState(
                q_rad=None if self._q is None else self._q.copy(),
                q_cmd_rad=None if self._q_cmd is None else self._q_cmd.copy(),
                robot_time_s=self._robot_time_s,
                rx_count=self._rx,
                tx_count=self._tx,
                last_tx_monotonic_s=self._last_tx,
                motors_on=self._motors_on,
                rapid_running=self._rapid_running,
                streaming=self._streaming,
                playing=self._traj is not None,
                fault=self._fault,
            )

    # -- receive thread ---------------------------------------------------------------

    def _set_fault(self, text: str) -> None:
        # Called with the lock held.
        if self._fault is None:
            self._fault = text
            log.warning("%s arm EGM: %s", self.arm, text)
        self._streaming = False
        self._traj = None
        self._traj_done.set()

    def _run(self) -> None:
        egm = self._egm
        assert egm is not None
        poll_s = min(0.02, self._watchdog_s / 4)
        while not self._closing.is_set():
            try:
                ok, msg = egm.receive_from_robot(timeout=poll_s)
            except DecodeError:
                with self._lock:
                    self._set_fault(
                        f"malformed EGM packet on port {self.port}: is another device sending there?"
                    )
                continue
            except (OSError, ValueError):
                return  # socket closed
            now = time.monotonic()
            if not ok or msg is None:
                with self._lock:
                    if (
                        self._streaming
                        and self._last_rx is not None
                        and now - self._last_rx > self._watchdog_s
                    ):
                        self._set_fault(
                            f"controller stopped answering: no EGM packet for the {self.arm} arm "
                            f"on port {self.port} for {1000 * (now - self._last_rx):.0f} ms"
                        )
                continue
            self._on_packet(egm, msg, now)

    def _on_packet(self, egm: _BoundEGM, msg: object, now: float) -> None:
        rax = getattr(msg, "joint_angles", None)
        try:
            q = joints_from_egm(rax if rax is not None else [], getattr(msg, "external_axes", None))
        except ValueError as err:
            with self._lock:
                self._set_fault(f"bad EGM feedback for the {self.arm} arm: {err}")
            return
        robot_message = getattr(msg, "robot_message", None)
        tm_ms = robot_message.header.tm if robot_message is not None else 0
        mci_running = True
        if robot_message is not None and robot_message.HasField("mciState"):
            mci_running = robot_message.mciState.state == robot_message.mciState.MCI_RUNNING
        with self._lock:
            self._q = q
            self._rx += 1
            self._last_rx = now
            self._robot_time_s = tm_ms / 1000.0
            self._motors_on = bool(getattr(msg, "motors_on", False))
            self._rapid_running = bool(getattr(msg, "rapid_running", False))
            self._first_packet.set()
            if not self._streaming:
                return
            if not self._motors_on:
                self._set_fault(
                    "the controller switched the motors off (emergency stop, guard stop or "
                    "enabling device): release it and reconnect"
                )
                return
            if not self._rapid_running or not mci_running:
                self._set_fault(
                    "the controller stopped the EGM motion (RAPID or EGM not running): check the "
                    "FlexPendant's event log, then reconnect"
                )
                return
            if self._hold is None:
                self._hold = q.copy()
            target = self._traj[self._traj_i] if self._traj is not None else self._hold
            previous = self._q_cmd if self._q_cmd is not None else self._hold
            q_cmd = target
            if self._max_step is not None:
                q_cmd = previous + np.clip(target - previous, -self._max_step, self._max_step)
            if self._lower is not None and self._upper is not None:
                q_cmd = np.clip(q_cmd, self._lower, self._upper)
            if self._traj is not None and np.array_equal(q_cmd, target):
                self._traj_i += 1
                if self._traj_i >= len(self._traj):
                    self._traj = None
                    self._traj_done.set()
            self._hold = q_cmd
            rax_deg, eax_deg = joints_to_egm(q_cmd)
            # Sent under the lock: halt() returning means no send is in flight.
            if egm.send_to_robot(rax_deg, external_joints=eax_deg):
                self._q_cmd = np.array(q_cmd, dtype=float)
                self._tx += 1
                self._last_tx = time.monotonic()
                self._tx_times.append(self._last_tx)


def angle_error_rad(a: npt.ArrayLike, b: npt.ArrayLike) -> float:
    """Largest absolute joint difference, radians."""
    return float(np.max(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))))


__all__ = ["ChannelState", "EgmChannel", "angle_error_rad", "joints_from_egm", "joints_to_egm"]
