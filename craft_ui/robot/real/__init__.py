"""The real ABB YuMi backend (EGM + RWS through ``abb-robot-client``), its camera and a fake controller.

What the controller (IRC5, RobotWare 6 with option 689-1 Externally Guided Motion) needs is
in ``docs/real_yumi.md``, and the RAPID side ships in ``craft_ui/robot/real/rapid/``:

- Two UdpUc transmission devices, ``ROB_L`` → this PC's address, port 6511, and ``ROB_R`` →
  port 6512 (:class:`YuMiConfig` ``egm_ports``; the backend binds to the PC's address on the
  route to the controller, see :meth:`YuMiConfig.from_address`).
- In the motion tasks ``T_ROB_L`` and ``T_ROB_R`` the joint-guidance loop of
  ``rapid/CraftEGM.mod`` (``EGMSetupUC``, ``EGMActJoint``, ``EGMRunJoint`` with a
  communication timeout, restarted when the PC falls silent); the backend starts RAPID over
  RWS (``resetpp`` + ``start``) and stops it on STOP and on close.
- The SmartGripper routine of the StateMachine add-in (module ``TRobSG``: ``command_input``,
  ``target_position_input``, run by a pulse on ``RUN_SG_ROUTINE``; ``rapid/TRobSG.mod``
  implements it where the add-in is not installed), see :class:`SGCommand`.
- The mode key at AUTO; RWS reachable on the WAN port with the configured user.

Without a robot, ``python -m craft_ui.robot.real.fake_cli`` runs :class:`FakeYuMiController`
on 127.0.0.1, and ``craft-ui run BOARD --backend real --controller 127.0.0.1:8081`` drives it.
"""

from craft_ui.robot.real.backend import ReadyResult as ReadyResult
from craft_ui.robot.real.backend import YuMiBackend as YuMiBackend
from craft_ui.robot.real.camera import FolderImageSource as FolderImageSource
from craft_ui.robot.real.camera import ImageSource as ImageSource
from craft_ui.robot.real.camera import OverheadImage as OverheadImage
from craft_ui.robot.real.camera import OverheadView as OverheadView
from craft_ui.robot.real.camera import VideoCaptureSource as VideoCaptureSource
from craft_ui.robot.real.config import SGCommand as SGCommand
from craft_ui.robot.real.config import SmartGripperConfig as SmartGripperConfig
from craft_ui.robot.real.config import YuMiConfig as YuMiConfig
from craft_ui.robot.real.errors import ControllerError as ControllerError
from craft_ui.robot.real.errors import StoppedWhileConnecting as StoppedWhileConnecting
from craft_ui.robot.real.fake_controller import FakeYuMiController as FakeYuMiController
from craft_ui.robot.real.motion import ReadyMove as ReadyMove
