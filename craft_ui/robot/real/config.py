"""Configuration of the real YuMi backend: controller address, EGM ports, limits, SmartGripper IO."""

from __future__ import annotations

import dataclasses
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


@dataclasses.dataclass(frozen=True, kw_only=True)
class SmartGripperIO:
    """Where the YuMi SmartGripper commands live on the controller's IO system.

    The signals are those exposed by the usual custom RAPID gripper module:
    ``cmd_GripperState_{L,R}`` (3 MOVE_TO, 4 GRIP_IN, 5 GRIP_OUT), ``cmd_GripperPos_{L,R}``
    (target opening, mm, 0–25), read back through ``hand_ActualPosition_{L,R}`` (0.1 mm
    units), and a rising edge on ``RUN_SG_ROUTINE`` runs the command. Their network and unit
    depend on the controller's IO configuration, hence configurable.
    """

    network: str = "Local"
    unit: str = "DRV_1"
    state_signal: str = "cmd_GripperState_{side}"
    position_signal: str = "cmd_GripperPos_{side}"
    actual_position_signal: str = "hand_ActualPosition_{side}"
    run_signal: str = "RUN_SG_ROUTINE"
    actual_position_per_m: float = 10000.0
    """``hand_ActualPosition`` counts per metre of opening."""
    open_mm: float = 25.0
    cage_clearance_mm: float = 3.0
    """Opening beyond the cable diameter when caging: the cable slides, it cannot slip out."""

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
    watchdog_s: float = 0.1
    """No EGM packet for this long while streaming is a controller failure."""
    first_packet_timeout_s: float = 3.0
    rapid_tasks: tuple[str, ...] = ("T_ROB_L", "T_ROB_R")
    max_tcp_speed_m_s: float = 0.25
    """Cartesian speed ceiling; a step asking for more is refused."""
    joint_speed_fraction: float = 0.5
    """Fraction of the URDF joint speed limits the trajectories may use."""
    waypoint_spacing_m: float = 0.002
    """Cartesian path resolution of the IK (and 1° of yaw)."""
    settle_tol_rad: float = math.radians(0.5)
    settle_timeout_s: float = 1.0
    gripper_timeout_s: float = 3.0
    cable_radius_m: float = 0.0025
    io: SmartGripperIO = SmartGripperIO()

    def __post_init__(self) -> None:
        if set(self.egm_ports) != {"left", "right"}:
            raise ControllerError(
                f"egm_ports needs a port for 'left' and 'right', got {sorted(self.egm_ports)}"
            )
        for name in ("rws_timeout_s", "egm_period_s", "watchdog_s", "first_packet_timeout_s"):
            if not getattr(self, name) > 0:
                raise ControllerError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0 < self.joint_speed_fraction <= 1:
            raise ControllerError(
                f"joint_speed_fraction must be in (0, 1], got {self.joint_speed_fraction}"
            )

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
