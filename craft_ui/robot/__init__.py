"""Robot layer: the :class:`Backend` protocol, the supervisor, and the sim and real backends."""

from craft_ui.robot.backend import ArmState as ArmState
from craft_ui.robot.backend import Backend as Backend
from craft_ui.robot.backend import BackendError as BackendError
from craft_ui.robot.backend import GripperState as GripperState
from craft_ui.robot.backend import RobotState as RobotState
from craft_ui.robot.backend import StepResult as StepResult
from craft_ui.robot.supervisor import ALLOWED_TRANSITIONS as ALLOWED_TRANSITIONS
from craft_ui.robot.supervisor import EventKind as EventKind
from craft_ui.robot.supervisor import GraspRefiner as GraspRefiner
from craft_ui.robot.supervisor import Supervisor as Supervisor
from craft_ui.robot.supervisor import SupervisorError as SupervisorError
from craft_ui.robot.supervisor import SupervisorEvent as SupervisorEvent
from craft_ui.robot.supervisor import SupervisorLimits as SupervisorLimits
from craft_ui.robot.supervisor import SupervisorSnapshot as SupervisorSnapshot
from craft_ui.robot.supervisor import SupervisorState as SupervisorState
from craft_ui.robot.supervisor import check_step as check_step
