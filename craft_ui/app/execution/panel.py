"""The execution panel: choose a backend, connect, step / run / pause / resume, STOP; live
progress, the overhead camera's image, and "Rehearse in sim".

:class:`ExecutionPanel` builds the widgets in the app's "Execution" tab (the extension
point of :mod:`craft_ui.app.app`), turns clicks into session requests, and a refresh
thread draws :meth:`ExecutionSession.view` snapshots at ``refresh_hz`` (10 Hz or more):
the widgets, and (:class:`ExecutionScene`) the live robot, the cable and a status marker
per route item. Runs go through the one runner (:mod:`craft_ui.robot.runner`), as
``craft-ui run`` does; "Rehearse in sim" runs the current plan through it on a simulated
copy of the board in the background (:mod:`.rehearsal`).

STOP is a big red button, always enabled, and the Escape key (a viser command hotkey) in
every browser. Only the browser that holds control may connect or move the robot
(:func:`craft_ui.app.state.why_not_drive`, the rule the board edits follow); anyone may STOP.
"""

from __future__ import annotations

import atexit
import logging
import tempfile
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

from craft_ui.robot.supervisor import SupervisorState

from .. import state as st
from ..seams import ExtensionHost
from .live_robot import ExecutionScene
from .rehearsal import Rehearsal
from .session import ExecutionSession
from .views import (
    BackendView,
    ExecutionView,
    LogLine,
    fixture_status_md,
    log_md,
    prediction_md,
    status_md,
)
from .wiring import (
    BACKEND_KINDS,
    DEFAULT_FACTORIES,
    BackendFactory,
    PerceptionFactory,
    backend_perception,
    real_factory,
)

if TYPE_CHECKING:
    import viser

log = logging.getLogger(__name__)


_ACTIVE = frozenset({SupervisorState.RUNNING, SupervisorState.STEPPING})

CAMERA_WIDTH_PX = 640
"""The overhead camera's frames are shown (and sent to the browsers) at most this wide."""


class ExecutionPanel:
    """The "Execution" tab of the operator GUI (see the module docstring).

    Args:
        app: the running GUI.
        backend_kind: the backend preselected in the dropdown.
        controller: the controller address preselected (real backend).
        factories: backend builders by kind.
        refresh_hz: redraw rate of the panel and the live robot.
        perceptions: what the runs on a connected backend can see.
        rehearsal: runs "Rehearse in sim" (a new one by default).
    """

    def __init__(
        self,
        app: ExtensionHost,
        *,
        backend_kind: str = "sim",
        controller: str = "127.0.0.1",
        factories: Mapping[str, BackendFactory] = DEFAULT_FACTORIES,
        refresh_hz: float = 15.0,
        perceptions: PerceptionFactory = backend_perception,
        rehearsal: Rehearsal | None = None,
    ) -> None:
        self.app = app
        self.session = ExecutionSession(factories, perceptions=perceptions)
        self.rehearsal = rehearsal or Rehearsal()
        self.refresh_s = 1.0 / max(refresh_hz, 10.0)
        gui = app.server.gui
        kinds = [k for k in BACKEND_KINDS if k == "none" or k in factories]
        with app.extension_tab("Execution"):
            self.stop_button = gui.add_button(
                "STOP (Esc)",
                color="red",
                icon=None,
                hint="Halt the robot now; works from every browser",
            )
            self.status = gui.add_markdown("")
            self.progress = gui.add_progress_bar(0.0, color="blue")
            with gui.add_folder("Robot"):
                self.kind = gui.add_dropdown(
                    "Backend",
                    tuple(kinds),
                    initial_value=backend_kind if backend_kind in kinds else kinds[0],
                )
                self.address = gui.add_text(
                    "Controller", initial_value=controller, visible=backend_kind == "real"
                )
                self.connect_button = gui.add_button(
                    "Connect", color="green", hint="Connect (or, after STOP, re-arm) the backend"
                )
                self.disconnect_button = gui.add_button(
                    "Disconnect", hint="Stop any run and release the robot"
                )
            with gui.add_folder("Run"):
                self.step_button = gui.add_button("Step", hint="Send the next step, then pause")
                self.run_button = gui.add_button(
                    "Run", color="blue", hint="Send the plan's steps one after another"
                )
                self.pause_button = gui.add_button(
                    "Pause", hint="Pause after the current step (the arms hold still)"
                )
                self.resume_button = gui.add_button("Resume", hint="Go on with the paused run")
            with gui.add_folder("Rehearse in sim"):
                self.rehearse_button = gui.add_button(
                    "Rehearse in sim",
                    color="violet",
                    hint="Run the current plan in the simulator first: no robot moves",
                )
                self.rehearse_cancel = gui.add_button("Cancel rehearsal", disabled=True)
                self.rehearse_progress = gui.add_progress_bar(0.0, color="violet")
                self.rehearse_md = gui.add_markdown(self.rehearsal.view().words())
            # Shown once a backend with an overhead camera is connected.
            self.camera_folder = gui.add_folder("Camera", visible=False)
            with self.camera_folder:
                self.camera_md = gui.add_markdown("No overhead camera connected.")
                self.camera_image = gui.add_image(
                    np.zeros((9, 16, 3), np.uint8), format="jpeg", visible=False
                )
            with gui.add_folder("Fixtures"):
                self.fixtures = gui.add_markdown("No run yet.")
            with gui.add_folder("Log"):
                self.log = gui.add_markdown("Log is empty.")
        # Escape triggers STOP in every browser (viser command-palette hotkey).
        self.stop_command = gui.add_command(
            "STOP the robot", description="Halt the robot now", hotkey="escape"
        )
        self.stop_command.on_trigger(lambda _e: self.session.stop("STOP (Escape key)"))
        self.stop_button.on_click(
            lambda e: self.session.stop(f"STOP pressed in {st.client_name(e.client_id)}")
        )
        self.kind.on_update(lambda _e: setattr(self.address, "visible", self.kind.value == "real"))
        self.connect_button.on_click(self._guarded(self._connect))
        self.disconnect_button.on_click(self._guarded(lambda _c: self.session.disconnect()))
        self.step_button.on_click(self._guarded(self._go(self.session.step)))
        self.run_button.on_click(self._guarded(self._go(self.session.run)))
        self.pause_button.on_click(self._guarded(lambda _c: self.session.pause()))
        self.resume_button.on_click(self._guarded(lambda _c: self.session.resume()))
        self.rehearse_button.on_click(self._guarded(self._rehearse))
        self.rehearse_cancel.on_click(self._guarded(lambda _c: self.rehearsal.cancel()))
        self._rehearsed_for: Any = None
        self._predicted_outcome: Any = None
        self._toasted: deque[tuple[float, str]] = deque(maxlen=8)
        self.session.subscribe_log(self._notify_errors)
        self._views = 0
        self._view_dir: Path | None = None
        self._view_awaited: Path | None = None
        self.session.subscribe_view(self._use_view)
        self.live = ExecutionScene(app.server.scene)
        self._last: dict[str, Any] = {}
        self._draw_lock = threading.Lock()
        self._closing = threading.Event()
        self._thread = threading.Thread(
            target=self._refresh_loop, name="execution-draw", daemon=True
        )
        self._thread.start()

    # -- callbacks (viser's thread pool): check, forward, return ----------------------

    def _guarded(self, fn: Callable[[int | None], None]) -> Callable[[viser.GuiEvent[Any]], None]:
        """Only the browser holding control (or anyone while nobody does) may drive."""

        def cb(event: viser.GuiEvent[Any]) -> None:
            cid = event.client_id
            s = self.app.state
            why = st.why_not_drive(
                s.controller, cid, token_required=s.token_required, trusted=s.trusted
            )
            if why is not None:
                self.app.notify(
                    cid, "Not yours to drive", f"{why}; STOP works for everyone", "yellow"
                )
                return
            fn(cid)

        return cb

    def _go(self, send: Callable[[Any, Any], None]) -> Callable[[int | None], None]:
        """Run or Step with the GUI's plan, once it is made from the backend's view."""

        def go(client_id: int | None) -> None:
            awaited, photo = self._view_awaited, self.app.state.photo
            if awaited is not None and (photo is None or photo.path != awaited):
                self.app.notify(
                    client_id,
                    "Not yet",
                    "the plan is being made again from the simulator's view; press again "
                    "once the view shows",
                    "yellow",
                )
                return
            plan = self.app.state.plan
            if self.session.view().backend_kind == "real":
                self._before_real_run(client_id, plan)
            send(plan, self.app.state.board)

        return go

    def _before_real_run(self, client_id: int | None, plan: Any) -> None:
        """The robot is about to move: a rehearsal still under way is cancelled (a
        simulation beside the robot's 250 Hz stream would slow it), and a prediction of
        failure for this very plan is shown once more; the operator may run anyway."""
        rv = self.rehearsal.view()
        if rv.phase == "running":
            self.rehearsal.cancel()
            self.app.notify(
                client_id,
                "Rehearsal cancelled",
                "the real robot runs now; a simulation beside it would slow its stream",
                "yellow",
            )
        elif (
            rv.phase == "done"
            and rv.outcome is not None
            and not rv.outcome.ok
            and self._rehearsed_for is plan
        ):
            self.app.notify(client_id, "Rehearsal predicted a failure", rv.words(), "yellow")

    def _rehearse(self, client_id: int | None) -> None:
        """Rehearse the current plan, on the cable it was made from (the plan's record of
        it; a baseline plan keeps none, so the traced cable of the photo)."""
        s = self.app.state
        if s.plan is None:
            self.app.notify(client_id, "Nothing to rehearse", "press Plan first", "yellow")
            return
        v = self.session.view()
        if v.backend_kind == "real" and v.supervisor is not None and v.supervisor.state in _ACTIVE:
            self.app.notify(
                client_id,
                "Not while the robot runs",
                "a simulation beside the real robot would slow its stream; rehearse after it",
                "yellow",
            )
            return
        cable = None
        if s.plan.inputs is None and s.trace is not None and s.trace.status == "complete":
            cable = s.trace.points_xy_m
        self._rehearsed_for = s.plan
        self.rehearsal.start(s.board, s.plan, cable)

    def _connect(self, _client_id: int | None) -> None:
        self.session.connect(str(self.kind.value), self.app.state.board, str(self.address.value))

    def _use_view(self, view: BackendView) -> None:
        """Show the backend's overhead view in place of the photo (session thread): the
        GUI then traces and plans from what the backend runs."""
        if self._view_dir is None:
            self._view_dir = Path(tempfile.mkdtemp(prefix="craft-ui-view-"))
        self._views += 1
        path = self._view_dir / f"{view.kind}_overhead_{self._views}.png"
        if not cv2.imwrite(str(path), cv2.cvtColor(view.rgb, cv2.COLOR_RGB2BGR)):
            log.warning("could not write the %s view to %s", view.kind, path)
            return
        source = "simulator" if view.kind == "sim" else f"{view.kind} backend"
        self._view_awaited = path.resolve()
        self.app.enqueue(st.UseBackendView(path, view.camera, source))

    def _notify_errors(self, line: LogLine) -> None:
        """One toast per failure: a failed step is logged twice (the step, then the run's
        transition to failed, which repeats its reason); the repeat is not toasted."""
        if line.level != "error":
            return
        recent = [text for t, text in self._toasted if line.time_s - t < 10.0]
        if any(text in line.text for text in recent):
            return
        self._toasted.append((line.time_s, line.text))
        self.app.notify(None, "Execution", line.text, "red")

    # -- drawing ----------------------------------------------------------------------

    def _refresh_loop(self) -> None:
        while not self._closing.is_set():
            t = time.monotonic()
            try:
                self.draw(self.session.view())
            except Exception:
                log.exception("execution panel redraw failed")
            self._closing.wait(max(0.0, self.refresh_s - (time.monotonic() - t)))

    def _set(self, key: str, handle: Any, attr: str, value: Any) -> None:
        if self._last.get(key) != value:
            self._last[key] = value
            setattr(handle, attr, value)

    def draw(self, view: ExecutionView) -> None:
        """Mirror a view into the widgets and the scene (called by the refresh thread, and
        by whoever wants it drawn now)."""
        # One draw at a time: a draw marks what it drew before drawing it, so a second one
        # under way would find it marked and skip it while the first has not drawn it yet.
        with self._draw_lock:
            self._draw(view)

    def _draw(self, view: ExecutionView) -> None:
        sup = view.supervisor
        connected = view.connection == "connected"
        active = sup is not None and sup.state in (
            SupervisorState.RUNNING,
            SupervisorState.STEPPING,
        )
        self._set("status", self.status, "content", status_md(view))
        self._set("fixtures", self.fixtures, "content", fixture_status_md(view))
        self._set("log", self.log, "content", log_md(view))
        pct = (
            0.0
            if sup is None or sup.n_steps == 0
            else 100.0 * min(sup.next_step, sup.n_steps) / sup.n_steps
        )
        self._set("progress", self.progress, "value", round(pct, 1))
        self._set("progress_anim", self.progress, "animated", active)
        can_go = connected and view.armed and not active
        self._set("step", self.step_button, "disabled", not can_go)
        self._set("run", self.run_button, "disabled", not can_go)
        self._set(
            "pause",
            self.pause_button,
            "disabled",
            not (sup is not None and sup.state is SupervisorState.RUNNING),
        )
        self._set(
            "resume",
            self.resume_button,
            "disabled",
            not (view.armed and sup is not None and sup.state is SupervisorState.PAUSED),
        )
        self._set(
            "connect", self.connect_button, "disabled", view.connection == "connecting" or active
        )
        self._set("disconnect", self.disconnect_button, "disabled", view.connection != "connected")
        self._set("kind", self.kind, "disabled", connected)
        self._set("address", self.address, "disabled", connected)
        self._draw_rehearsal(real_active=active and view.backend_kind == "real")
        self._draw_camera(view)
        with self.app.server.atomic():
            self.live.draw(view, self.app.state.board)
            self.live.draw_predicted_cable(self._predicted_cable(), self.app.state.board)

    def _predicted_cable(self) -> Any:
        """The rehearsal's cable at the timeline's step, while the rehearsal is of the plan
        the timeline shows (not one planned again on the simulator's own cable)."""
        outcome = self.rehearsal.view().outcome
        s = self.app.state
        if outcome is None or outcome.replanned or self._rehearsed_for is not s.plan:
            return None
        return outcome.cable_at(s.step_index)

    def _draw_rehearsal(self, *, real_active: bool) -> None:
        """The rehearsal's progress and prediction; no rehearsal beside a real run."""
        rv = self.rehearsal.view()
        words = rv.words()
        if rv.outcome is not None:
            words += "\n\n" + prediction_md(rv.outcome)
            fresh = rv.outcome is not self._predicted_outcome
            if fresh and not rv.outcome.replanned and self._rehearsed_for is not None:
                # The timeline shows the prediction at its step (for this plan only).
                self._predicted_outcome = rv.outcome
                self.app.enqueue(st.SetPrediction(rv.outcome.prediction(self._rehearsed_for)))
        if rv.phase in ("done", "error") and self._rehearsed_for is not self.app.state.plan:
            words += "\n\n*(for an earlier plan: rehearse again)*"
        self._set("rehearse_md", self.rehearse_md, "content", words)
        pct = 100.0 * rv.steps_done / rv.steps_total if rv.steps_total else 0.0
        self._set("rehearse_progress", self.rehearse_progress, "value", round(pct, 1))
        running = rv.phase == "running"
        self._set("rehearse_anim", self.rehearse_progress, "animated", running)
        self._set("rehearse_cancel", self.rehearse_cancel, "disabled", not running)
        self._set(
            "rehearse_button",
            self.rehearse_button,
            "disabled",
            running or self.app.state.plan is None or real_active,
        )

    def _draw_camera(self, view: ExecutionView) -> None:
        """The newest overhead frame (sent only when a new one came)."""
        image = view.camera
        key = None if image is None else (image.origin, image.time_s)
        if self._last.get("camera") == key:
            return
        self._last["camera"] = key
        if image is None:
            self.camera_image.visible = False
            self.camera_folder.visible = False
            self.camera_md.content = "No overhead camera connected."
            return
        self.camera_folder.visible = True
        rgb = image.rgb
        if rgb.shape[1] > CAMERA_WIDTH_PX:
            h = round(rgb.shape[0] * CAMERA_WIDTH_PX / rgb.shape[1])
            rgb = cv2.resize(rgb, (CAMERA_WIDTH_PX, h), interpolation=cv2.INTER_AREA)
        self.camera_image.image = rgb
        self.camera_image.visible = True
        self.camera_md.content = f"Overhead camera `{image.origin}`"

    def close(self) -> None:
        """Stop redrawing, STOP a run in progress, close the backend (idempotent)."""
        if self._closing.is_set():
            return
        self._closing.set()
        self._thread.join(timeout=2.0)
        self.rehearsal.close()
        self.session.close()


def install_execution(
    app: ExtensionHost,
    *,
    backend_kind: str = "sim",
    controller: str = "127.0.0.1",
    factories: Mapping[str, BackendFactory] = DEFAULT_FACTORIES,
    perceptions: PerceptionFactory = backend_perception,
    rehearsal: Rehearsal | None = None,
) -> ExecutionPanel:
    """Add the execution panel to a running app (and close it with the app's server)."""
    panel = ExecutionPanel(
        app,
        backend_kind=backend_kind,
        controller=controller,
        factories=factories,
        perceptions=perceptions,
        rehearsal=rehearsal,
    )
    # The GUI has no shutdown hook for extensions; a real robot must not be left streaming.
    atexit.register(panel.close)
    return panel


def execution_extension(
    backend_kind: str = "sim", controller: str = "127.0.0.1", camera: str | None = None
) -> Callable[[ExtensionHost], None]:
    """The extension ``craft-ui serve --backend sim|real [--controller ADDR] [--camera C]``
    installs."""
    factories = {**DEFAULT_FACTORIES, "real": real_factory(camera)}

    def install(app: ExtensionHost) -> None:
        install_execution(
            app, backend_kind=backend_kind, controller=controller, factories=factories
        )

    return install
