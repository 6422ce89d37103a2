"""Running a plan on a robot from the GUI: the execution session on the one runner, the
rehearsal in sim, the live-robot drawing and the "Execution" panel.

Modules: ``session`` (the backend and the run's lifecycle, off the GUI's threads, with
``intents``, the requests its loop applies, and ``connected``, what it does with a connected
backend besides running on it),
``views`` (what the panel shows of it), ``wiring`` (the backends offered and what a
connected backend's runs can see: the runner's perception), ``rehearsal`` (Rehearse in
sim), ``live_robot`` (the run drawn under ``/execution``) and ``panel`` (the widgets, and
the extension ``craft-ui serve --backend`` installs).
"""

from .live_robot import ExecutionScene as ExecutionScene
from .live_robot import LiveRobot as LiveRobot
from .panel import ExecutionPanel as ExecutionPanel
from .panel import execution_extension as execution_extension
from .panel import install_execution as install_execution
from .rehearsal import Rehearsal as Rehearsal
from .rehearsal import RehearsalOutcome as RehearsalOutcome
from .rehearsal import rehearse as rehearse
from .session import ExecutionError as ExecutionError
from .session import ExecutionSession as ExecutionSession
from .views import ConnectionState as ConnectionState
from .views import ExecutionView as ExecutionView
from .views import LogLine as LogLine
from .views import fixture_status_md as fixture_status_md
from .views import log_md as log_md
from .views import prediction_md as prediction_md
from .views import status_md as status_md
from .wiring import BACKEND_KINDS as BACKEND_KINDS
from .wiring import DEFAULT_FACTORIES as DEFAULT_FACTORIES
from .wiring import BackendFactory as BackendFactory
from .wiring import BackendKind as BackendKind
from .wiring import PerceptionFactory as PerceptionFactory
from .wiring import backend_perception as backend_perception
