"""The real ABB YuMi backend (EGM + RWS through ``abb-robot-client``) and a fake controller for tests and demos."""

from craft_ui.robot.real.backend import YuMiBackend as YuMiBackend
from craft_ui.robot.real.config import SmartGripperIO as SmartGripperIO
from craft_ui.robot.real.config import YuMiConfig as YuMiConfig
from craft_ui.robot.real.errors import ControllerError as ControllerError
from craft_ui.robot.real.fake_controller import FakeYuMiController as FakeYuMiController
