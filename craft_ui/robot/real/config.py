"""Configuration of the real YuMi backend: controller address, EGM ports, limits, SmartGripper."""

from __future__ import annotations

import dataclasses
import enum
import math
import socket
from collections.abc import Mapping

from craft_ui.planner.plan import Arm
from craft_ui.robot.real.errors import ControllerError


def local_address_towards(host: str) -> str:
    """This machine's IPv4 address on the route to ``host`` (no packet is sent).

    Raises:
        ControllerError: the host name does not resolve or no route leads to it.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            # Connecting a UDP socket only picks the route and the local address.
            s.connect((host, 9))
        except OSError as err:
            raise ControllerError(
                f"controller address {host!r}: cannot find a route to it ({err.strerror or err}); "
                "check the address and the network cable"
            ) from None
        return str(s.getsockname()[0])


class SGCommand(enum.IntEnum):
    """``command_input`` codes of the StateMachine add-in's SmartGripper routine (``TRobSG``).

    The same codes as ABB's RobotWare StateMachine add-in and its RWS clients use; the
    routine reads ``command_input`` (and for MOVE_TO and GRIP_IN ``target_position_input``,
    mm) when ``RUN_SG_ROUTINE`` rises, runs it, and sets ``command_input`` back to NONE.
    """

    NONE = 0
    INITIALIZE = 1
    CALIBRATE = 2
    MOVE_TO = 3
    GRIP_IN = 4
    GRIP_OUT = 5
    BLOW_ON_1 = 6
    BLOW_ON_2 = 7
    BLOW_OFF_1 = 8
    BLOW_OFF_2 = 9
    VACUUM_ON_1 = 10
    VACUUM_ON_2 = 11
    VACUUM_OFF_1 = 12
    VACUUM_OFF_2 = 13


@dataclasses.dataclass(frozen=True, kw_only=True)
class SmartGripperConfig:
    """Where the YuMi SmartGripper is commanded and read back (StateMachine add-in).

    Commands: the RAPID variables ``command_input`` (:class:`SGCommand`) and
    ``target_position_input`` (mm) of module ``TRobSG`` in the arm's motion task, written
    over RWS, then a pulse on the digital input ``RUN_SG_ROUTINE``. Feedback: the gripper's
    own IO signals, ``hand_ActualPosition_{L,R}`` (opening) and ``hand_StatusCalibrated_{L,R}``
    (a SmartGripper moves only once calibrated). An empty ``network`` addresses a signal by
    name alone (``/rw/iosystem/signals/NAME``), as for the add-in's virtual signals; the
    hand signals sit on the gripper's EtherNet/IP devices, hence configurable.
    """

    module: str = "TRobSG"
    command_var: str = "command_input"
    target_var: str = "target_position_input"
    run_signal: str = "RUN_SG_ROUTINE"
    run_network: str = ""
    run_unit: str = ""
    actual_position_signal: str = "hand_ActualPosition_{side}"
    calibrated_signal: str = "hand_StatusCalibrated_{side}"
    hand_network: str = ""
    hand_unit: str = ""
    """The hand signals' device, ``{side}`` standing for L or R (e.g. network ``EtherNetIP``,
    unit ``Hand_{side}``); empty: addressed by name."""
    actual_position_per_m: float = 10000.0
    """``hand_ActualPosition`` counts per metre of opening (0.1 mm units)."""
    open_mm: float = 25.0
    cage_clearance_mm: float = 3.0
    """Opening beyond the cable diameter when caging: the cable slides, it cannot slip out."""
    position_tol_mm: float = 1.0
    """A MOVE_TO or GRIP_OUT is done when the opening is this close to its target."""
    grip_margin_mm: float = 1.5
    """A GRIP_IN is done when the opening is at most the cable diameter plus this, and still."""
    calibrate_timeout_s: float = 15.0

    def signal(self, template: str, arm: Arm) -> str:
        return template.format(side="L" if arm == "left" else "R")


@dataclasses.dataclass(frozen=True, kw_only=True)
class YuMiConfig:
    """How to reach and drive a YuMi IRB 14000 (IRC5, RobotWare 6).

    The defaults keep everything on 127.0.0.1, so a misconfigured run never touches a
    network; on a stock YuMi set ``host="192.168.125.1"`` and ``egm_bind_host`` to the PC's
    address on the controller's WAN port (the address its UdpUc devices send to).
    """

    host: str = "127.0.0.1"
    """Controller address (RWS)."""
    rws_port: int = 80
    rws_user: str = "Default User"
    rws_password: str = "robotics"
    rws_timeout_s: float = 1.0
    """An RWS request that takes longer means the controller stopped answering."""
    egm_bind_host: str = "127.0.0.1"
    """Local address the EGM sockets bind to."""
    egm_ports: Mapping[Arm, int] = dataclasses.field(
        default_factory=lambda: {"left": 6511, "right": 6512}
    )
    """Local UDP port per arm (the UdpUc devices ROB_L → 6511, ROB_R → 6512); 0 picks a free one."""
    egm_period_s: float = 0.004
    """The controller's EGM cycle (250 Hz); the stream is clocked by its packets."""
    watchdog_s: float = 0.5
    """No EGM packet for this long while streaming is a controller failure (and halts both
    arms). The controller supervises the stream itself (``\\CommTimeout`` of ``EGMSetupUC``)
    and stops an arm whose PC falls silent; this watchdog only has to notice that the
    controller did, so it sits above the scheduling stalls of a busy PC."""
    first_packet_timeout_s: float = 3.0
    rapid_tasks: tuple[str, str] = ("T_ROB_L", "T_ROB_R")
    """The motion tasks of the left and right arm, in that order."""
    max_tcp_speed_m_s: float = 0.25
    """Cartesian speed ceiling; a step asking for more is refused."""
    joint_speed_fraction: float = 0.5
    """Fraction of the URDF joint speed limits the trajectories may use."""
    waypoint_spacing_m: float = 0.002
    """Cartesian path resolution of the IK (and 1° of yaw)."""
    settle_tol_rad: float = math.radians(0.5)
    settle_timeout_s: float = 1.0
    gripper_timeout_s: float = 3.0
    """A gripper command not done by then fails the step (the message says where it stopped)."""
    cable_radius_m: float = 0.0025
    gripper: SmartGripperConfig = SmartGripperConfig()
    ready_speed_fraction: float = 0.1
    """Fraction of the URDF joint speed limits the move to the ready pose may use (the
    first-run checklist in docs/real_yumi.md starts here, and with the speed ratio lowered)."""

    def __post_init__(self) -> None:
        if set(self.egm_ports) != {"left", "right"}:
            raise ControllerError(
                f"egm_ports needs a port for 'left' and 'right', got {sorted(self.egm_ports)}"
            )
        for name in ("rws_timeout_s", "egm_period_s", "watchdog_s", "first_packet_timeout_s"):
            if not getattr(self, name) > 0:
                raise ControllerError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("joint_speed_fraction", "ready_speed_fraction"):
            if not 0 < getattr(self, name) <= 1:
                raise ControllerError(f"{name} must be in (0, 1], got {getattr(self, name)}")

    @staticmethod
    def from_address(address: str, **fields: object) -> YuMiConfig:
        """A config for a controller at ``host`` or ``host:port`` (the RWS port, 80 if absent).

        Unless ``egm_bind_host`` is given, the EGM sockets bind to this machine's address on
        the route to the controller: the address its UdpUc devices must be set to send to.

        Raises:
            ControllerError: the address is empty or its port is not a number in 1–65535.
        """
        text = address.strip()
        host, sep, port_text = text.rpartition(":")
        if not sep:
            host, port_text = text, "80"
        if not host or any(c.isspace() for c in host):
            raise ControllerError(
                f"controller address {address!r}: give host or host:port, e.g. 192.168.125.1"
            )
        try:
            port = int(port_text)
        except ValueError:
            port = -1
        if not 1 <= port <= 65535:
            raise ControllerError(
                f"controller address {address!r}: the port must be a number from 1 to 65535"
            )
        if "egm_bind_host" not in fields:
            fields["egm_bind_host"] = local_address_towards(host)
        return YuMiConfig(host=host, rws_port=port, **fields)  # type: ignore[arg-type]

    @property
    def rws_url(self) -> str:
        return f"http://{self.host}:{self.rws_port}"

    def task(self, arm: Arm) -> str:
        """The arm's RAPID motion task."""
        return self.rapid_tasks[0 if arm == "left" else 1]
