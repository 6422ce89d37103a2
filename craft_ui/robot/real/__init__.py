"""The real ABB YuMi backend (EGM + RWS through ``abb-robot-client``) and a fake controller.

What the controller (IRC5, RobotWare 6 with option 689-1 Externally Guided Motion) needs:

- Two UdpUc transmission devices, ``ROB_L`` → this PC's address, port 6511, and ``ROB_R`` →
  port 6512 (:class:`YuMiConfig` ``egm_ports``; the backend binds to the PC's address on the
  route to the controller, see :meth:`YuMiConfig.from_address`).
- In the motion tasks ``T_ROB_L`` and ``T_ROB_R`` a RAPID loop that runs joint guidance:
  ``EGMSetupUC`` with ``\\Joint``, ``EGMActJoint``, ``EGMRunJoint`` (with a ``\\CommTimeout``
  so that a silent PC stops the arm), restarted from ``main`` when RAPID starts. The backend
  starts RAPID over RWS (``resetpp`` + ``start``) and stops it on STOP and on close.
- The SmartGripper commands as IO signals (:class:`SmartGripperIO`): ``cmd_GripperState_{L,R}``,
  ``cmd_GripperPos_{L,R}``, ``hand_ActualPosition_{L,R}`` and a ``RUN_SG_ROUTINE`` pulse,
  handled by a RAPID routine that runs while EGM holds the arm.
- The mode key at AUTO; RWS reachable on the WAN port with the configured user.

None of the RAPID side ships with this package. Without a robot,
``python -m craft_ui.robot.real.fake_cli`` runs :class:`FakeYuMiController` on 127.0.0.1, and
``craft-ui serve --backend real --controller 127.0.0.1:8081`` drives it from the GUI.
"""

from craft_ui.robot.real.backend import YuMiBackend as YuMiBackend
from craft_ui.robot.real.config import SmartGripperIO as SmartGripperIO
from craft_ui.robot.real.config import YuMiConfig as YuMiConfig
from craft_ui.robot.real.errors import ControllerError as ControllerError
from craft_ui.robot.real.fake_controller import FakeYuMiController as FakeYuMiController
