"""The operator GUI: one :class:`OperatorApp` owns the viser server, the state and the loop.

Threading model. viser runs sync callbacks on a thread pool, concurrently. Callbacks here
only build an intent and call :meth:`OperatorApp.enqueue`; a single loop thread
(:class:`~craft_ui.app.loop.SerialLoop`) takes intents off the queue, applies them with
:func:`craft_ui.app.state.reduce`, and then, once per batch, redraws the scene (``scene.py``), mirrors the state into the widgets (one
``panel_*.py`` module per panel), carries out the effects (notifications, files,
downloads), autosaves, and calls the subscribers.

Extension point (used by the execution panel, ``app/execution/``)::

    def install(app: OperatorApp) -> None:
        with app.extension_tab("Execution"):        # a GUI tab of its own
            stop = app.server.gui.add_button("STOP")
        stop.on_click(lambda e: app.call_in_loop(lambda: backend.stop()))
        app.subscribe(lambda old, new: ...)         # called on the loop thread after changes
        # draw under /execution in app.server.scene; read app.state (a frozen snapshot)

    OperatorApp(server, ..., extensions=(install,))

``app.enqueue(intent)`` accepts the intents of ``state/intents.py``; ``app.call_in_loop(fn)`` runs
any function on the loop thread (for work that must not race the state); subscribers get
``(previous, current)`` snapshots.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import hashlib
import logging
import multiprocessing
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import viser

from craft_ui.board import Board, board_from_text, resolve_board_path
from craft_ui.errors import CraftError

from . import state as st
from .arm_preview import ArmTrajectory
from .autosave import AutosaveStore
from .board_files import open_board_with_autosave, write_board_with_photo
from .board_view import pick_fixture, plate_extent, ray_hit_plane
from .loop import SerialLoop
from .page_script import TOKEN_LABEL, install_page_script
from .panel_calibration import CalibrationPanel
from .panel_control import ClientBar, ControlPanel
from .panel_files import FilesPanel
from .panel_fixtures import FixturesPanel
from .panel_plan import PlanPanel
from .panel_route import RoutePanel
from .panel_view import ViewPanel, initial_camera
from .robot_model import YumiModel
from .scene import SceneView

log = logging.getLogger(__name__)

Subscriber = Callable[[st.AppState, st.AppState], None]
Extension = Callable[["OperatorApp"], None]


class _Panel(Protocol):
    def sync(self, s: st.AppState) -> None: ...


@dataclasses.dataclass(frozen=True)
class _Call:
    """Run a function on the loop thread."""

    fn: Callable[[], None]


class OperatorApp:
    """The GUI on a viser server.

    Args:
        server: the viser server (the GUI uses its shared scene and GUI, so every browser
            sees the same board).
        state: the first snapshot (see :func:`craft_ui.app.state.initial_state`).
        services: planner, photo reader, tracer.
        autosave: where edits are autosaved; None disables autosave.
        robot: the YuMi to draw (``robot_model.load_yumi()``), posed along the plan.
        extensions: functions called with the app once the GUI is built.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        state: st.AppState,
        services: st.Services,
        *,
        autosave: AutosaveStore | None = None,
        robot: YumiModel | None = None,
        extensions: tuple[Extension, ...] = (),
        initial_effects: tuple[st.Effect, ...] = (),
    ) -> None:
        self.server = server
        self.services = services
        self.autosave = autosave
        self._state = state
        self._loop: SerialLoop[st.Intent | _Call] = SerialLoop(
            "craft-ui-gui", self._run_batch, wait_s=self._wait_s, on_timeout=st.Tick
        )
        self._subscribers: list[Subscriber] = []
        self._client_bars: dict[int, ClientBar] = {}
        self._syncing = False
        self._pending_notices: list[st.Notice] = list(
            e for e in initial_effects if isinstance(e, st.Notice)
        )
        self.notices: deque[st.Notice] = deque(maxlen=200)
        """Recent notifications (also those for Python-side requests), newest last."""
        self.last_autosave: Path | None = None
        self._autosaved_edits = state.edits
        self._next_tick = 0.0
        self._arm_pool: concurrent.futures.ProcessPoolExecutor | None = None
        self._arm_job: concurrent.futures.Future[Any] | None = None

        server.scene.set_up_direction("+z")
        install_page_script(server)
        self.scene = SceneView(server, robot=robot, on_fixture_drag=self._on_fixture_drag)
        self._set_initial_camera(state.board)
        tabs = server.gui.add_tab_group()
        self._tabs = tabs
        with tabs.add_tab("Board"):
            self.files = FilesPanel(self)
            self.fixtures = FixturesPanel(self)
            self.calibration = CalibrationPanel(self)
        with tabs.add_tab("Route & plan"):
            self.route = RoutePanel(self)
            self.plan = PlanPanel(self)
        with tabs.add_tab("Control"):
            self.control = ControlPanel(self)
            self.view = ViewPanel(self)
        self._panels: list[_Panel] = [
            self.files,
            self.fixtures,
            self.calibration,
            self.route,
            self.plan,
            self.control,
        ]
        server.scene.on_click()(self._on_scene_click)
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)
        self._redraw(state, None)
        for ext in extensions:
            ext(self)
        self._loop.start()

    # -- public surface ----------------------------------------------------------------

    @property
    def state(self) -> st.AppState:
        """The latest snapshot (immutable; safe to read from any thread)."""
        return self._state

    @property
    def pending_notices(self) -> tuple[st.Notice, ...]:
        """Notices from opening the board, held until the first browser connects."""
        return tuple(self._pending_notices)

    def enqueue(self, intent: st.Intent) -> None:
        """Queue an intent for the loop thread (safe from any thread)."""
        self._loop.put(intent)

    def call_in_loop(self, fn: Callable[[], None]) -> None:
        """Run ``fn`` on the loop thread, in order with the queued intents."""
        self._loop.put(_Call(fn))

    def subscribe(self, fn: Subscriber) -> None:
        """Call ``fn(previous, current)`` on the loop thread after every state change."""
        self._subscribers.append(fn)

    @contextlib.contextmanager
    def extension_tab(self, label: str) -> Iterator[None]:
        """A GUI tab for an extension panel; build its widgets inside the ``with``."""
        with self._tabs.add_tab(label):
            yield

    def wait_idle(self, timeout_s: float = 10.0) -> None:
        """Block until every intent queued so far is applied and drawn (tests, benchmarks)."""
        self._loop.wait_idle(timeout_s, "the GUI loop")

    def close(self) -> None:
        """Stop the loop thread (the server is the caller's to stop)."""
        self._loop.close(join_s=5.0)
        if self._arm_pool is not None:
            self._arm_pool.shutdown(wait=False, cancel_futures=True)

    def notify(
        self, client_id: int | None, title: str, body: str = "", color: st.NoticeColor = "blue"
    ) -> None:
        """Show a notification to one client (None: every client); safe from any thread."""
        self.call_in_loop(lambda: self._deliver(st.Notice(client_id, title, body, color)))

    # -- helpers for the panels ----------------------------------------------------------

    def on_gui(self, handle: Any, make: Callable[[int | None], st.Intent | None]) -> None:
        """Wire a widget: on a change by a user, ``make(client_id)`` builds the intent.

        Changes the loop itself makes while mirroring the state are ignored, so a widget
        never feeds its own update back.
        """

        def cb(event: Any) -> None:
            if self._syncing and self._loop.in_loop():
                return
            intent = make(event.client_id)
            if intent is not None:
                self.enqueue(intent)

        if isinstance(handle, viser.GuiButtonHandle):
            handle.on_click(cb)
        else:
            handle.on_update(cb)

    def set_widget(self, handle: Any, value: Any) -> None:
        """Set a widget's value from the state (only when it differs)."""
        if handle.value != value:
            handle.value = value

    def request_open_static(self, name: str, client_id: int | None) -> None:
        self.call_in_loop(lambda: self._open_path(resolve_board_path(name), client_id))

    def request_open_path(self, path: Path, client_id: int | None = None) -> None:
        self.call_in_loop(lambda: self._open_path(Path(path), client_id))

    def request_revert(self, client_id: int | None) -> None:
        def revert() -> None:
            s = self._state
            if s.source_path is None:
                return
            if self.autosave is not None:
                self.autosave.discard(s.source_path, s.board.name)
            self._open_path(s.source_path, client_id, restore=False)

        self.call_in_loop(revert)

    def request_open_upload(self, filename: str, content: bytes, client_id: int | None) -> None:
        def open_upload() -> None:
            try:
                text = content.decode("utf-8")
                board = board_from_text(text, source_dir=None, origin=filename)
            except UnicodeDecodeError:
                self._deliver(
                    st.Notice(
                        client_id, "Not a board file", f"{filename} is not UTF-8 JSON text", "red"
                    )
                )
                return
            except CraftError as err:
                self._deliver(st.Notice(client_id, "Board not opened", str(err), "red"))
                return
            self._apply(st.LoadBoard(board, None, client_id=client_id))

        self.call_in_loop(open_upload)

    def request_photo_upload(self, filename: str, content: bytes, client_id: int | None) -> None:
        def store_photo() -> None:
            root = self.autosave.root if self.autosave is not None else Path.cwd()
            digest = hashlib.sha1(content).hexdigest()[:12]
            path = root / "photos" / f"{digest}{Path(filename).suffix.lower()}"
            path.parent.mkdir(parents=True, exist_ok=True)
            if not path.exists():
                path.write_bytes(content)
            self._apply(st.SetPhoto(path, client_id=client_id))

        self.call_in_loop(store_photo)

    # -- viser callbacks (thread pool): translate, enqueue, return ----------------------

    def _on_connect(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        bar = ClientBar(client, self)

        def register() -> None:  # the bars are the loop thread's, like the other widgets
            self._client_bars[cid] = bar
            bar.sync(self._state)

        self.call_in_loop(register)
        if self._state.token_required:
            # Per browser: a field on server.gui would show one browser's token to all.
            field = client.gui.add_text(
                TOKEN_LABEL,
                "",
                order=-999,
                hint="the secret printed by 'craft-ui serve'; without it this browser watches",
            )
            field.on_update(lambda _e: self.enqueue(st.GiveToken(field.value, client_id=cid)))
        self.enqueue(st.ClientJoined(client_id=cid))

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        self.call_in_loop(lambda: self._drop_bar(cid))
        self.enqueue(st.ClientLeft(client_id=client.client_id))

    def _drop_bar(self, client_id: int) -> None:
        self._client_bars.pop(client_id, None)

    def _on_scene_click(self, event: viser.SceneClickEvent) -> None:
        self.enqueue(self.click_intent(event.ray_origin, event.ray_direction, event.client_id))

    def _on_fixture_drag(self, fixture_id: int, event: viser.SceneNodeDragEvent[Any]) -> None:
        xy = self.drag_point(event.client.camera.position, event.end_position)
        self.enqueue(
            st.DragFixture(fixture_id, xy, done=event.phase == "end", client_id=event.client_id)
        )

    def drag_point(self, camera_position: Any, pointer_world: Any) -> tuple[float, float] | None:
        """Where the pointer of a drag is over the board: the ray from the camera through
        the dragged point (viser reports it on a camera-facing plane) meets the board."""
        o = np.asarray(camera_position, dtype=float)
        d = np.asarray(pointer_world, dtype=float) - o
        if not np.any(d):
            return None
        s = self._state
        xy = ray_hit_plane(o, d / np.linalg.norm(d), s.board.placement.T_robot_board)
        if xy is None or not plate_extent(s.board).contains(xy):
            return None
        return (float(xy[0]), float(xy[1]))

    def click_intent(
        self, ray_origin: Any, ray_direction: Any, client_id: int | None = None
    ) -> st.Click:
        """The intent for a click ray in the world (robot) frame: where it meets the board
        plane, the fixture it hits first, and (while calibrating) the raw-photo pixel."""
        s = self._state
        T = s.board.placement.T_robot_board
        xy = ray_hit_plane(ray_origin, ray_direction, T)
        ext = plate_extent(s.board)
        hit = pick_fixture(s.board, ray_origin, ray_direction)
        uv = None
        if (
            xy is not None
            and s.mode == "calibrate"
            and self.scene.T_board_from_raw_photo is not None
        ):
            q = np.linalg.inv(self.scene.T_board_from_raw_photo) @ (xy[0], xy[1], 1.0)
            uv = (float(q[0] / q[2]), float(q[1] / q[2]))
        if xy is None or not ext.contains(xy):
            return st.Click(None, uv, hit_fixture=hit, client_id=client_id)
        return st.Click((float(xy[0]), float(xy[1])), uv, hit_fixture=hit, client_id=client_id)

    # -- the loop ---------------------------------------------------------------------

    def _wait_s(self) -> float | None:
        """While playing, the loop waits no longer than the next playback tick."""
        if not self._state.playing:
            return None
        return max(0.0, self._next_tick - time.monotonic())

    def _run_batch(self, batch: Sequence[st.Intent | _Call]) -> None:
        before = self._state
        for item in batch:
            cid = item.client_id if isinstance(item, st.Intent) else None
            try:
                if isinstance(item, _Call):
                    item.fn()
                else:
                    self._apply(item)
            except CraftError as err:
                self._deliver(st.Notice(cid, "Not done", str(err), "red"))
            except Exception:
                log.exception("GUI request %r failed", item)
                self._deliver(st.Notice(cid, "Internal error", "see the server log", "red"))
        ticked = bool(batch) and isinstance(batch[0], st.Tick)
        if self._state.playing and (not before.playing or ticked):
            self._next_tick = time.monotonic() + 1.0 / max(self.plan.steps_per_s, 0.1)
        try:
            self._redraw(self._state, before)
        except Exception:
            log.exception("redraw failed")

    def _apply(self, intent: st.Intent) -> None:
        out = st.reduce(self._state, intent, self.services)
        self._state = out.state
        for eff in out.effects:
            self._effect(eff)

    def _effect(self, eff: st.Effect) -> None:
        match eff:
            case st.Notice():
                self._deliver(eff)
            case st.WriteBoard(client_id=cid, board=board, path=path):
                try:
                    written = write_board_with_photo(board, path)
                except (OSError, CraftError) as err:
                    self._deliver(st.Notice(cid, "Not saved", f"cannot write {path}: {err}", "red"))
                    return
                self._deliver(st.Notice(cid, "Saved", str(written), "green"))
            case st.SendDownload(client_id=cid, filename=name, content=content):
                clients = self.server.get_clients()
                if cid is not None and cid in clients:
                    clients[cid].send_file_download(name, content)
                else:
                    self.server.send_file_download(name, content)

    def _deliver(self, n: st.Notice) -> None:
        self.notices.append(n)
        clients = self.server.get_clients()
        targets = (
            clients.values()
            if n.client_id is None
            else [clients[n.client_id]]
            if n.client_id in clients
            else []
        )
        for c in targets:
            c.add_notification(
                n.title, n.body, color=n.color, auto_close_seconds=6.0 if n.color != "red" else 10.0
            )
        if n.color == "red":
            log.info("refused (client %s): %s: %s", n.client_id, n.title, n.body)

    def _redraw(self, s: st.AppState, before: st.AppState | None) -> None:
        self.scene.draw(s)
        self._syncing = True
        try:
            for p in self._panels:
                p.sync(s)
            for bar in self._client_bars.values():
                bar.sync(s)
        finally:
            self._syncing = False
        # Notices from opening the board (restored edits, a missing photo) wait for the
        # first browser, which then learns why the board looks as it does.
        if self._pending_notices and self.server.get_clients():
            for n in self._pending_notices:
                self._deliver(n)
            self._pending_notices.clear()
        if self.autosave is not None and s.edits != self._autosaved_edits:
            try:
                self.last_autosave = self.autosave.save(
                    st.board_for_file(s), s.route_text, s.source_path
                )
                self._autosaved_edits = s.edits
            except (OSError, CraftError) as err:
                log.warning("autosave failed: %s", err)
        if (
            self.services.arms is not None
            and s.plan is not None
            and (before is None or before.plan is not s.plan)
        ):
            self._solve_arms_in_background(s.board, s.plan)
        if before is not None and before is not s:
            for fn in self._subscribers:
                try:
                    fn(before, s)
                except Exception:
                    log.exception("state subscriber failed")

    def _solve_arms_in_background(self, board: Board, plan: Any) -> None:
        """The arms' IK along a new plan, in a worker process: it takes seconds of pure
        Python, which in a thread would hold the GIL against the GUI loop and viser."""
        arms = self.services.arms
        assert arms is not None
        if self._arm_job is not None:
            self._arm_job.cancel()  # only if not started; a running one is ignored later
        if self._arm_pool is None:
            ctx = multiprocessing.get_context("spawn")  # never fork viser's threads
            self._arm_pool = concurrent.futures.ProcessPoolExecutor(max_workers=1, mp_context=ctx)
        job = self._arm_pool.submit(arms, board, plan)
        self._arm_job = job

        def done(f: concurrent.futures.Future[Any]) -> None:
            if f.cancelled():
                return
            err = f.exception()
            if err is not None:
                log.warning("arm IK along the plan failed: %s", err)
                return
            self.enqueue(st.SetArmTrajectory(ArmTrajectory(plan, f.result())))

        job.add_done_callback(done)

    def _open_path(self, path: Path, client_id: int | None, *, restore: bool = True) -> None:
        opened = open_board_with_autosave(path, self.autosave, restore=restore)
        for n in opened.notices:
            self._deliver(dataclasses.replace(n, client_id=client_id))
        self._apply(
            st.LoadBoard(
                opened.board,
                opened.path,
                opened.route_text,
                opened.restored_at,
                client_id=client_id,
            )
        )
        self._set_initial_camera(opened.board)

    def _set_initial_camera(self, board: Board) -> None:
        position, look_at = initial_camera(board)
        cam = self.server.initial_camera
        cam.position = tuple(position)
        cam.look_at = tuple(look_at)
        cam.up = (0.0, 0.0, 1.0)
