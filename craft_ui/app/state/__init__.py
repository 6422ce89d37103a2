"""The GUI's state and its one update function: ``reduce(state, intent, services)``.

:class:`AppState` is an immutable snapshot (frozen dataclasses all the way down). viser
callbacks never touch it: they build an *intent* (``intents``) and enqueue it; the app's
loop thread applies intents one at a time with :func:`reduce`, which returns the next
snapshot and the *effects* (``effects``: notifications, files to write, downloads) for the
loop to carry out. Nothing here imports viser or does I/O, so every rule of the GUI
(snapping, ids, undo, control, route validation, calibration) is tested without a browser.

Modules: ``model`` (the snapshot and the services), ``intents``, ``effects``, ``control``
(who may edit), ``derive`` (what follows a board or route change), one reducer per domain
(``fixtures``, ``route_plan``, ``calibration``, ``session``) and ``reducer`` (the dispatch
table from intent type to domain reducer).
"""

from .control import NO_CONTROL_NEEDED as NO_CONTROL_NEEDED
from .control import client_name as client_name
from .control import may_drive as may_drive
from .control import why_not_drive as why_not_drive
from .derive import board_for_file as board_for_file
from .derive import camera_for_photo as camera_for_photo
from .effects import Effect as Effect
from .effects import Notice as Notice
from .effects import Outcome as Outcome
from .effects import Reducer as Reducer
from .effects import SendDownload as SendDownload
from .effects import WriteBoard as WriteBoard
from .intents import AddCalibPoint as AddCalibPoint
from .intents import ApplyCalibration as ApplyCalibration
from .intents import Click as Click
from .intents import ClientJoined as ClientJoined
from .intents import ClientLeft as ClientLeft
from .intents import DeleteFixture as DeleteFixture
from .intents import DetectGrid as DetectGrid
from .intents import DownloadBoard as DownloadBoard
from .intents import DragFixture as DragFixture
from .intents import GiveToken as GiveToken
from .intents import Intent as Intent
from .intents import LoadBoard as LoadBoard
from .intents import MoveFixture as MoveFixture
from .intents import Redo as Redo
from .intents import ReleaseControl as ReleaseControl
from .intents import RemoveCalibPoint as RemoveCalibPoint
from .intents import RequestPlan as RequestPlan
from .intents import SaveBoard as SaveBoard
from .intents import SelectFixture as SelectFixture
from .intents import SetArmTrajectory as SetArmTrajectory
from .intents import SetClickAction as SetClickAction
from .intents import SetFixtureType as SetFixtureType
from .intents import SetFixtureYaw as SetFixtureYaw
from .intents import SetMode as SetMode
from .intents import SetNewFixture as SetNewFixture
from .intents import SetPhoto as SetPhoto
from .intents import SetPlaying as SetPlaying
from .intents import SetPrediction as SetPrediction
from .intents import SetRouteText as SetRouteText
from .intents import SetStep as SetStep
from .intents import StepBy as StepBy
from .intents import TakeControl as TakeControl
from .intents import Tick as Tick
from .intents import Undo as Undo
from .intents import UseBackendView as UseBackendView
from .model import UNDO_DEPTH as UNDO_DEPTH
from .model import AppState as AppState
from .model import ArmFn as ArmFn
from .model import CableTrace as CableTrace
from .model import CalibFit as CalibFit
from .model import CalibPoint as CalibPoint
from .model import ClickAction as ClickAction
from .model import Mode as Mode
from .model import NoticeColor as NoticeColor
from .model import Photo as Photo
from .model import PhotoFn as PhotoFn
from .model import PlanFn as PlanFn
from .model import Prediction as Prediction
from .model import RouteProblem as RouteProblem
from .model import Services as Services
from .model import TraceFn as TraceFn
from .reducer import DISPATCH as DISPATCH
from .reducer import reduce as reduce
from .session import initial_state as initial_state
