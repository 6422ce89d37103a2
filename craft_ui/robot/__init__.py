"""Robot layer: the :class:`Backend` protocol, the supervisor, and the sim and real backends."""

from craft_ui.robot.backend import ArmState as ArmState
from craft_ui.robot.backend import Backend as Backend
from craft_ui.robot.backend import BackendError as BackendError
from craft_ui.robot.backend import GripperState as GripperState
from craft_ui.robot.backend import RobotState as RobotState
from craft_ui.robot.backend import StepResult as StepResult
