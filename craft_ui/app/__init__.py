"""The viser operator GUI: board view, annotation, calibration, route, plan preview, and
execution on a robot.

Layers: ``state/`` (pure snapshots, intents, one reducer per domain) → ``app`` (the loop
that applies intents, ``loop.SerialLoop``; one ``panel_*`` module per panel, each taking a
narrow ``seams.PanelHost``) → ``scene`` (drawing only). ``execution/`` is an extension: the
robot session, its supervisor wiring, the live drawing and the Execution tab.
``board_view`` and ``preview`` are pure geometry and image drawing, usable without a server.
"""

from craft_ui.app.app import OperatorApp as OperatorApp
from craft_ui.app.autosave import AutosaveStore as AutosaveStore
from craft_ui.app.autosave import state_dir as state_dir
from craft_ui.app.board_view import pick_fixture as pick_fixture
from craft_ui.app.errors import AppError as AppError
from craft_ui.app.errors import CalibrationError as CalibrationError
from craft_ui.app.errors import PhotoError as PhotoError
from craft_ui.app.preview import render_preview as render_preview
from craft_ui.app.state import AppState as AppState
from craft_ui.app.state import Intent as Intent
from craft_ui.app.state import Services as Services
from craft_ui.app.state import initial_state as initial_state
from craft_ui.app.state import reduce as reduce
