"""The GUI's state and its one update function: ``reduce(state, intent, services)``.

:class:`AppState` is an immutable snapshot (frozen dataclasses all the way down). viser
callbacks never touch it: they build an *intent* (a frozen dataclass below) and enqueue
it; the app's loop thread applies intents one at a time with :func:`reduce`, which returns
the next snapshot and the *effects* (notifications, files to write, downloads) for the
loop to carry out. Nothing here imports viser or does I/O, so every rule of the GUI
(snapping, ids, undo, control, route validation, calibration) is tested without a browser.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt

from craft_ui.board import (
    Arrangement,
    Board,
    Camera,
    Fixture,
    FixtureType,
    Route,
    board_to_json,
    parse_route,
)
from craft_ui.errors import BoardError, CraftError, RouteError
from craft_ui.planner import Difficulty, Plan, Step, difficulty

from .arm_preview import ArmPose, ArmTrajectory
from .board_view import fit_homography
from .errors import CalibrationError

Mode = Literal["annotate", "calibrate"]
ClickAction = Literal["place", "move"]
NoticeColor = Literal["red", "green", "blue", "yellow", "orange", "gray"]

UNDO_DEPTH = 200
"""Board edits kept for undo."""


# --------------------------------------------------------------------------------------
# Parts of the state


@dataclasses.dataclass(frozen=True, eq=False)
class Photo:
    """The overhead photo in memory (RGB, rows top to bottom), read once from ``path``.

    Two photos are equal when they come from the same file version (path, size, mtime),
    so snapshots compare cheaply and the scene re-uploads the texture only on a change.
    """

    path: Path
    rgb: npt.NDArray[np.uint8]
    mtime_ns: int

    @property
    def size_px(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return (int(self.rgb.shape[1]), int(self.rgb.shape[0]))

    def _key(self) -> tuple[str, int, tuple[int, int]]:
        return (str(self.path), self.mtime_ns, self.size_px)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Photo) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())


@dataclasses.dataclass(frozen=True)
class RouteProblem:
    """Why the route text does not parse, in the operator's words.

    Attributes:
        message: the one-line error.
        item: 0-based index of the offending item, or None.
        span: (start, end) offsets of the offending item in the text, or None.
    """

    message: str
    item: int | None
    span: tuple[int, int] | None


@dataclasses.dataclass(frozen=True)
class CalibPoint:
    """One calibration reference: a hole and the pixel where it was clicked."""

    hole: tuple[int, int]
    uv_px: tuple[float, float]


@dataclasses.dataclass(frozen=True)
class CalibFit:
    """A homography fitted to the reference points: RMS and per-point reprojection errors
    (px), and whether it mirrors the board (i and j swapped)."""

    H_pixel_from_board: tuple[tuple[float, ...], ...]
    rms_px: float
    n_points: int
    residuals_px: tuple[float, ...] = ()
    mirrored: bool = False


@dataclasses.dataclass(frozen=True)
class Grasp:
    """A grasp point chosen on the traced cable (board frame)."""

    xy_m: tuple[float, float]
    yaw_rad: float
    arc_m: float


@dataclasses.dataclass(frozen=True)
class CableTrace:
    """The cable traced in the photo from F0, as the perception layer reported it.

    Attributes:
        status: ``complete``, ``lost`` or ``ambiguous``.
        points_xy_m: the traced centreline in the board frame, F0 first.
        grasp_follow: where G_F grasps first, if chosen.
        grasp_lead: where G_L grasps first, if chosen.
    """

    status: str
    points_xy_m: tuple[tuple[float, float], ...]
    grasp_follow: Grasp | None = None
    grasp_lead: Grasp | None = None


@dataclasses.dataclass(frozen=True)
class AppState:
    """One snapshot of everything the GUI shows and edits.

    Attributes:
        board: the board being edited; its ``routes`` hold the named routes that still
            parse against its fixtures.
        source_path: the board.json it was loaded from (None for an upload).
        restored_at: when the autosave was written, if the board's unsaved edits were
            restored from one.
        photo: the overhead photo, if the board has one and it could be read.
        route_text: the route as typed (kept even when it does not parse).
        route: the parsed route, or None while ``route_problem`` is set.
        route_problem: why the text does not parse.
        difficulty: eq. 8 of ``route``.
        new_type / new_yaw_deg: what a click on an empty hole places.
        click_action: whether a click on an empty hole places a new fixture or moves the
            selected one there.
        selected: id of the selected fixture.
        drag: (fixture id, hole under the pointer or None) while a fixture is dragged.
        mode: ``annotate`` (clicks edit fixtures) or ``calibrate`` (clicks mark
            reference holes in the raw photo).
        calib_points / calib_pending_uv / calib_fit: the calibration in progress;
            calib_problem: why the points give no fit.
        plan / plan_problem: the last plan for (board, route), dropped on any edit.
        step_index / playing: the timeline.
        arm_trajectory: both arms' joints along ``plan`` (computed after planning, in the
            background); stale when it belongs to another plan.
        trace: the cable traced in the photo, when perception is available.
        trace_problem: why the cable could not be traced (the plan then assumes the
            default lay).
        trace_for: the route's first three fixtures when it was traced (they place the
            initial grasps).
        undo / redo: previous and undone boards.
        controller: the client id that holds control, or None.
        clients: connected client ids.
        edits: counts changes worth saving (board or route); autosave watches it.
    """

    board: Board
    source_path: Path | None = None
    restored_at: str | None = None
    photo: Photo | None = None
    route_text: str = ""
    route: Route | None = None
    route_problem: RouteProblem | None = None
    difficulty: Difficulty | None = None
    new_type: FixtureType = FixtureType.PEG
    new_yaw_deg: float = 0.0
    click_action: ClickAction = "place"
    selected: int | None = None
    drag: tuple[int, tuple[int, int] | None] | None = None
    mode: Mode = "annotate"
    calib_points: tuple[CalibPoint, ...] = ()
    calib_pending_uv: tuple[float, float] | None = None
    calib_fit: CalibFit | None = None
    calib_problem: str | None = None
    plan: Plan | None = None
    plan_problem: str | None = None
    step_index: int = 0
    playing: bool = False
    arm_trajectory: ArmTrajectory | None = None
    trace: CableTrace | None = None
    trace_problem: str | None = None
    trace_for: tuple[int, ...] | None = None
    undo: tuple[Board, ...] = ()
    redo: tuple[Board, ...] = ()
    controller: int | None = None
    clients: frozenset[int] = frozenset()
    edits: int = 0

    @property
    def selected_fixture(self) -> Fixture | None:
        if self.selected is None or self.selected not in self.board.fixtures:
            return None
        return self.board.fixtures.by_id(self.selected)

    @property
    def current_step(self) -> Step | None:
        """The step the timeline points at."""
        if self.plan is None or not self.plan.steps:
            return None
        return self.plan.steps[min(max(self.step_index, 0), len(self.plan.steps) - 1)]

    @property
    def arm_pose(self) -> ArmPose | None:
        """Both arms' joints at the current step, once computed for the current plan."""
        tr = self.arm_trajectory
        if tr is None or self.plan is None or tr.plan is not self.plan or not tr.poses:
            return None
        return tr.poses[min(max(self.step_index, 0), len(tr.poses) - 1)]

    @property
    def needs_calibration(self) -> bool:
        """A photo is loaded but there is no homography for it."""
        return self.photo is not None and self.board.camera is None


# --------------------------------------------------------------------------------------
# Intents: what a callback asks for. ``client_id`` is the viser client, None when the
# request comes from Python (tests, the command line), which is always allowed.


@dataclasses.dataclass(frozen=True)
class Intent:
    client_id: int | None = dataclasses.field(default=None, kw_only=True)


@dataclasses.dataclass(frozen=True)
class Click(Intent):
    """A click: where its ray meets the board plane (None: off the plate), the raw-photo
    pixel while calibrating, and the fixture the ray hits first, if any."""

    xy_board_m: tuple[float, float] | None
    uv_px: tuple[float, float] | None = None
    hit_fixture: int | None = None


@dataclasses.dataclass(frozen=True)
class SelectFixture(Intent):
    fixture_id: int | None


@dataclasses.dataclass(frozen=True)
class SetNewFixture(Intent):
    type: FixtureType
    yaw_deg: float = 0.0


@dataclasses.dataclass(frozen=True)
class SetClickAction(Intent):
    action: ClickAction


@dataclasses.dataclass(frozen=True)
class SetFixtureType(Intent):
    fixture_id: int
    type: FixtureType


@dataclasses.dataclass(frozen=True)
class SetFixtureYaw(Intent):
    fixture_id: int
    yaw_deg: float


@dataclasses.dataclass(frozen=True)
class MoveFixture(Intent):
    fixture_id: int
    hole: tuple[int, int]


@dataclasses.dataclass(frozen=True)
class DragFixture(Intent):
    """A fixture dragged over the board: where the pointer is (board frame, None: off the
    plate); ``done`` drops it there, snapped to the nearest hole (one undoable move)."""

    fixture_id: int
    xy_board_m: tuple[float, float] | None
    done: bool = False


@dataclasses.dataclass(frozen=True)
class DeleteFixture(Intent):
    fixture_id: int


@dataclasses.dataclass(frozen=True)
class Undo(Intent):
    pass


@dataclasses.dataclass(frozen=True)
class Redo(Intent):
    pass


@dataclasses.dataclass(frozen=True)
class SetRouteText(Intent):
    text: str


@dataclasses.dataclass(frozen=True)
class RequestPlan(Intent):
    pass


@dataclasses.dataclass(frozen=True)
class SetStep(Intent):
    index: int


@dataclasses.dataclass(frozen=True)
class StepBy(Intent):
    delta: int


@dataclasses.dataclass(frozen=True)
class SetPlaying(Intent):
    playing: bool


@dataclasses.dataclass(frozen=True)
class SetArmTrajectory(Intent):
    """The arms' joints along a plan, computed in the background (ignored if the plan has
    changed since)."""

    trajectory: ArmTrajectory


@dataclasses.dataclass(frozen=True)
class Tick(Intent):
    """Playback advances one step (sent by the loop's timer)."""


@dataclasses.dataclass(frozen=True)
class LoadBoard(Intent):
    """Open a board. ``restored_at`` marks edits restored from an autosave (when)."""

    board: Board
    source_path: Path | None = None
    route_text: str | None = None
    restored_at: str | None = None


@dataclasses.dataclass(frozen=True)
class SetPhoto(Intent):
    """Use the image file at ``path`` as the board's overhead photo."""

    path: Path


@dataclasses.dataclass(frozen=True)
class SetMode(Intent):
    mode: Mode


@dataclasses.dataclass(frozen=True)
class AddCalibPoint(Intent):
    """Pair the last clicked pixel with hole (i, j)."""

    hole: tuple[int, int]


@dataclasses.dataclass(frozen=True)
class RemoveCalibPoint(Intent):
    """Drop the last reference point (or the pending click)."""


@dataclasses.dataclass(frozen=True)
class ApplyCalibration(Intent):
    pass


@dataclasses.dataclass(frozen=True)
class SaveBoard(Intent):
    path: Path


@dataclasses.dataclass(frozen=True)
class DownloadBoard(Intent):
    pass


@dataclasses.dataclass(frozen=True)
class TakeControl(Intent):
    pass


@dataclasses.dataclass(frozen=True)
class ReleaseControl(Intent):
    pass


@dataclasses.dataclass(frozen=True)
class ClientJoined(Intent):
    pass


@dataclasses.dataclass(frozen=True)
class ClientLeft(Intent):
    pass


_NO_CONTROL_NEEDED = (TakeControl, ReleaseControl, ClientJoined, ClientLeft, Tick, SetArmTrajectory)


# --------------------------------------------------------------------------------------
# Effects: what the loop must do after a step.


@dataclasses.dataclass(frozen=True)
class Notice:
    """A notification for one client (None: every client)."""

    client_id: int | None
    title: str
    body: str = ""
    color: NoticeColor = "blue"


@dataclasses.dataclass(frozen=True)
class WriteBoard:
    """Save the board file (and copy its photo beside it) at ``path``."""

    client_id: int | None
    board: Board
    path: Path


@dataclasses.dataclass(frozen=True)
class SendDownload:
    client_id: int | None
    filename: str
    content: bytes


Effect = Notice | WriteBoard | SendDownload


@dataclasses.dataclass(frozen=True)
class Outcome:
    state: AppState
    effects: tuple[Effect, ...] = ()


# --------------------------------------------------------------------------------------
# Services: the few impure or heavy things the reducer needs, injected so tests can swap
# them.


PlanFn = Callable[[Board, Route, CableTrace | None], Plan]
PhotoFn = Callable[[Path], Photo]
ArmFn = Callable[[Board, Plan], tuple[ArmPose, ...]]
TraceFn = Callable[[Board, Photo, Route | None], CableTrace | None]


@dataclasses.dataclass(frozen=True)
class Services:
    """plan: the planner; load_photo: read an image (raises CraftError); trace: the
    perception tracer, or None where it is not available; arms: the arms' IK along a
    plan (a picklable module-level function: the app runs it in a worker process), or
    None."""

    plan: PlanFn
    load_photo: PhotoFn
    trace: TraceFn | None = None
    arms: ArmFn | None = None


# --------------------------------------------------------------------------------------
# Construction


def initial_state(
    board: Board,
    services: Services,
    *,
    source_path: Path | None = None,
    route_text: str | None = None,
    restored_at: str | None = None,
) -> tuple[AppState, tuple[Effect, ...]]:
    """The state for a freshly opened board (photo read, route parsed, trace run);
    ``restored_at`` says the board comes from an autosave written then."""
    out = _load(AppState(board=board), board, source_path, route_text, services, None)
    return dataclasses.replace(out.state, restored_at=restored_at), out.effects


def _load(
    state: AppState,
    board: Board,
    source_path: Path | None,
    route_text: str | None,
    services: Services,
    client_id: int | None,
) -> Outcome:
    effects: list[Effect] = []
    photo: Photo | None = None
    path = board.image_path()
    if path is not None:
        try:
            photo = services.load_photo(path)
        except CraftError as err:
            effects.append(Notice(client_id, "Photo not shown", str(err), "orange"))
    if photo is not None and board.camera is not None:
        cam, note = camera_for_photo(board.camera, photo.size_px)
        if cam != board.camera:
            board = board.with_(camera=cam)
        if note:
            effects.append(Notice(client_id, "Photo size", note, "orange"))
    if route_text is None:
        route_text = board.routes.get("default", "0")
    s = dataclasses.replace(
        AppState(board=board),
        source_path=source_path,
        photo=photo,
        controller=state.controller,
        clients=state.clients,
        edits=state.edits + 1,
        new_type=state.new_type,
        new_yaw_deg=state.new_yaw_deg,
    )
    s = _with_route_text(s, route_text)
    if s.needs_calibration:
        s = dataclasses.replace(s, mode="calibrate")
        effects.append(
            Notice(
                client_id,
                "Calibrate the photo",
                "This photo has no homography: click at least 4 holes and enter their (i, j).",
                "yellow",
            )
        )
    s = _with_trace(s, services)
    return Outcome(s, tuple(effects))


# --------------------------------------------------------------------------------------
# The reducer


def reduce(state: AppState, intent: Intent, services: Services) -> Outcome:
    """Apply one intent. Never raises for bad input: a refused request leaves the state as
    it was and returns a :class:`Notice` saying why, for the client that asked."""
    cid = intent.client_id
    if not isinstance(intent, _NO_CONTROL_NEEDED) and cid is not None:
        if state.controller is None:
            state = dataclasses.replace(state, controller=cid)
        elif state.controller != cid:
            return _refuse(
                state,
                cid,
                "You are watching",
                f"Client {state.controller} holds control; press 'Take control' to edit.",
            )
    try:
        return _reduce(state, intent, services)
    except (BoardError, RouteError, CalibrationError) as err:
        return _refuse(state, cid, "Not changed", str(err))


def _refuse(state: AppState, cid: int | None, title: str, body: str) -> Outcome:
    return Outcome(state, (Notice(cid, title, body, "red"),))


def _reduce(s: AppState, it: Intent, services: Services) -> Outcome:
    cid = it.client_id
    match it:
        case Click():
            return _click(s, it)
        case SelectFixture(fixture_id=fid):
            if fid is not None and fid not in s.board.fixtures:
                return _refuse(s, cid, "No such fixture", f"there is no fixture {fid}")
            return Outcome(dataclasses.replace(s, selected=fid))
        case SetNewFixture(type=t, yaw_deg=yaw):
            return Outcome(dataclasses.replace(s, new_type=t, new_yaw_deg=_norm_yaw(yaw)))
        case SetClickAction(action=a):
            return Outcome(dataclasses.replace(s, click_action=a))
        case SetFixtureType(fixture_id=fid, type=t):
            f = _fixture(s, fid)
            if f.type is t:
                return Outcome(s)
            if fid == 0:
                raise BoardError(
                    "fixture 0 is the connector F0 where the cable is fixed; it stays a connector"
                )
            yaw = (
                None
                if t is FixtureType.PEG
                else (f.yaw_deg if f.yaw_deg is not None else s.new_yaw_deg)
            )
            return _edit(s, s.board.fixtures.replace(f.with_(type=t, yaw_deg=yaw)), services)
        case SetFixtureYaw(fixture_id=fid, yaw_deg=yaw):
            f = _fixture(s, fid)
            if not f.type.has_yaw:
                raise BoardError(f"fixture {fid} is a peg; a peg is round and takes no yaw")
            yaw = _norm_yaw(yaw)
            if f.yaw_deg == yaw:
                return Outcome(s)
            return _edit(s, s.board.fixtures.replace(f.with_(yaw_deg=yaw)), services)
        case MoveFixture(fixture_id=fid, hole=hole):
            return _move(s, fid, hole, services)
        case DragFixture(fixture_id=fid, xy_board_m=xy, done=done):
            _fixture(s, fid)
            hole = None if xy is None else s.board.grid.nearest_hole(xy)
            if not done:
                return Outcome(dataclasses.replace(s, drag=(fid, hole), selected=fid))
            t = dataclasses.replace(s, drag=None, selected=fid)
            if hole is None:
                return _refuse(
                    t, cid, "Dropped off the board", "nothing moved; drop the fixture on a hole"
                )
            other = s.board.fixtures.at_hole(hole)
            if other is not None and other.id != fid:
                return _refuse(
                    t,
                    cid,
                    "Hole taken",
                    f"hole {list(hole)} holds fixture {other.id}; pick a free hole",
                )
            return _move(t, fid, hole, services)
        case DeleteFixture(fixture_id=fid):
            _fixture(s, fid)
            if fid == 0:
                raise BoardError(
                    "fixture 0 is the connector F0 where the cable is fixed; move it instead"
                )
            out = _edit(s, s.board.fixtures.without(fid), services)
            return Outcome(dataclasses.replace(out.state, selected=None), out.effects)
        case Undo():
            if not s.undo:
                return _refuse(s, cid, "Nothing to undo", "")
            prev = s.undo[-1]
            t = dataclasses.replace(s, undo=s.undo[:-1], redo=(*s.redo, s.board))
            return Outcome(_after_board_change(t, prev, services))
        case Redo():
            if not s.redo:
                return _refuse(s, cid, "Nothing to redo", "")
            nxt = s.redo[-1]
            t = dataclasses.replace(s, redo=s.redo[:-1], undo=(*s.undo, s.board)[-UNDO_DEPTH:])
            return Outcome(_after_board_change(t, nxt, services))
        case SetRouteText(text=text):
            if text == s.route_text:
                return Outcome(s)
            t = _with_route_text(s, text)
            # The initial grasps sit between F0, F1 and F2: re-trace only when those change.
            if t.route is not None and _route_head(t.route) != s.trace_for:
                t = _with_trace(t, services)
            return Outcome(dataclasses.replace(t, edits=s.edits + 1))
        case RequestPlan():
            return _plan(s, services, cid)
        case SetStep(index=k):
            return Outcome(_set_step(s, k))
        case StepBy(delta=d):
            return Outcome(_set_step(dataclasses.replace(s, playing=False), s.step_index + d))
        case SetPlaying(playing=p):
            if p and s.plan is None:
                return _refuse(s, cid, "No plan", "press Plan first")
            k = s.step_index
            if p and s.plan is not None and k >= len(s.plan.steps) - 1:
                k = 0  # play from the start again once at the end
            return Outcome(dataclasses.replace(s, playing=p, step_index=k))
        case SetArmTrajectory(trajectory=tr):
            if tr.plan is not s.plan:
                return Outcome(s)
            return Outcome(dataclasses.replace(s, arm_trajectory=tr))
        case Tick():
            if not s.playing or s.plan is None:
                return Outcome(s)
            last = len(s.plan.steps) - 1
            k = min(s.step_index + 1, last)
            return Outcome(dataclasses.replace(s, step_index=k, playing=k < last))
        case LoadBoard(board=b, source_path=p, route_text=rt, restored_at=when):
            out = _load(s, b, p, rt, services, cid)
            return Outcome(dataclasses.replace(out.state, restored_at=when), out.effects)
        case SetPhoto(path=p):
            photo = services.load_photo(p)
            cam, note = (
                (None, None)
                if s.board.camera is None
                else camera_for_photo(s.board.camera, photo.size_px)
            )
            board = s.board.with_(image=str(p), camera=cam)
            t = _push_undo(s)
            t = dataclasses.replace(
                t, photo=photo, calib_points=(), calib_pending_uv=None, calib_fit=None
            )
            t = _after_board_change(t, board, services)
            effects: tuple[Effect, ...] = (
                () if note is None else (Notice(cid, "Photo size", note, "orange"),)
            )
            if t.needs_calibration:
                t = dataclasses.replace(t, mode="calibrate")
                effects = (
                    Notice(
                        cid,
                        "Calibrate the photo",
                        "Click at least 4 holes and enter their (i, j).",
                        "yellow",
                    ),
                )
            return Outcome(t, effects)
        case SetMode(mode=m):
            if m == "calibrate" and s.photo is None:
                return _refuse(
                    s, cid, "No photo", "upload an overhead photo first, then calibrate it"
                )
            return Outcome(dataclasses.replace(s, mode=m))
        case AddCalibPoint(hole=hole):
            if s.calib_pending_uv is None:
                return _refuse(
                    s,
                    cid,
                    "Click a hole first",
                    "click the hole in the photo, then enter its (i, j)",
                )
            if not s.board.grid.contains(hole):
                raise BoardError(
                    f"hole {list(hole)} is off the {s.board.grid.nx}×{s.board.grid.ny} grid; "
                    f"holes run from [1, 1] to [{s.board.grid.nx}, {s.board.grid.ny}]"
                )
            pts = tuple(p for p in s.calib_points if p.hole != hole)
            pts = (*pts, CalibPoint(hole, s.calib_pending_uv))
            return Outcome(_with_calib_points(dataclasses.replace(s, calib_pending_uv=None), pts))
        case RemoveCalibPoint():
            if s.calib_pending_uv is not None:
                return Outcome(dataclasses.replace(s, calib_pending_uv=None))
            return Outcome(_with_calib_points(s, s.calib_points[:-1]))
        case ApplyCalibration():
            if s.calib_fit is not None and s.calib_fit.mirrored:
                raise CalibrationError(
                    "calibration: the fit mirrors the board, so some (i, j) have i and j "
                    "swapped; check the entries (i is the column, j the row)"
                )
            if s.calib_problem is not None:
                raise CalibrationError(s.calib_problem)
            if s.calib_fit is None or s.photo is None:
                n = len(s.calib_points)
                raise CalibrationError(
                    f"calibration: {n} reference point(s); click at least 4 holes, spread over the board"
                )
            cam = Camera(
                H_pixel_from_board=_mat3(s.calib_fit.H_pixel_from_board),
                image_size_px=s.photo.size_px,
                reprojection_error_px=s.calib_fit.rms_px,
            )
            t = _after_board_change(_push_undo(s), s.board.with_(camera=cam), services)
            t = dataclasses.replace(t, mode="annotate")
            return Outcome(
                t,
                (
                    Notice(
                        cid,
                        "Calibrated",
                        f"RMS reprojection error {s.calib_fit.rms_px:.2f} px",
                        "green",
                    ),
                ),
            )
        case SaveBoard(path=p):
            return Outcome(s, (WriteBoard(cid, board_for_file(s), p),))
        case DownloadBoard():
            content = board_to_json(board_for_file(s)).encode("utf-8")
            return Outcome(s, (SendDownload(cid, "board.json", content),))
        case TakeControl():
            if cid is None or s.controller == cid:
                return Outcome(s)
            notes = [Notice(cid, "You hold control", "other browsers now watch", "green")]
            if s.controller is not None:
                notes.append(
                    Notice(
                        s.controller,
                        "Control taken",
                        f"client {cid} took control; you now watch",
                        "orange",
                    )
                )
            return Outcome(dataclasses.replace(s, controller=cid), tuple(notes))
        case ReleaseControl():
            if cid is not None and s.controller != cid:
                return Outcome(s)
            return Outcome(dataclasses.replace(s, controller=None))
        case ClientJoined():
            if cid is None:
                return Outcome(s)
            return Outcome(dataclasses.replace(s, clients=s.clients | {cid}))
        case ClientLeft():
            if cid is None:
                return Outcome(s)
            ctrl = None if s.controller == cid else s.controller
            return Outcome(dataclasses.replace(s, clients=s.clients - {cid}, controller=ctrl))
        case _:
            raise TypeError(f"unknown intent {type(it).__name__}")


# --------------------------------------------------------------------------------------
# Helpers


def camera_for_photo(camera: Camera, size_px: tuple[int, int]) -> tuple[Camera | None, str | None]:
    """The calibration to use with a photo of ``size_px``: unchanged when the sizes agree
    (or the calibration's size is unknown); rescaled when the photo is the same view at
    another resolution (same aspect ratio); None when it cannot be the same view.
    Returns (camera, a note for the operator or None)."""
    known = camera.image_size_px
    if known is None or tuple(known) == tuple(size_px):
        return camera, None
    (w0, h0), (w1, h1) = known, size_px
    sx, sy = w1 / w0, h1 / h0
    if abs(sx - sy) > 0.01 * max(sx, sy):
        return None, (
            f"the photo is {w1}×{h1} px but the calibration is for {w0}×{h0} px; "
            "calibrate this photo (Photo calibration)"
        )
    H = np.diag([sx, sy, 1.0]) @ camera.H
    scaled = Camera(
        H_pixel_from_board=_mat3(tuple(tuple(float(v) for v in row) for row in H)),
        image_size_px=(w1, h1),
        reprojection_error_px=(
            None if camera.reprojection_error_px is None else camera.reprojection_error_px * sx
        ),
    )
    return scaled, f"the calibration for {w0}×{h0} px was scaled to this {w1}×{h1} px photo"


def _norm_yaw(yaw_deg: float) -> float:
    if not math.isfinite(yaw_deg):
        raise BoardError(f"yaw {yaw_deg!r} is not a number; enter degrees, e.g. 90")
    return float(yaw_deg % 360.0)


def _mat3(
    rows: tuple[tuple[float, ...], ...],
) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]:
    r0, r1, r2 = (tuple(float(v) for v in r) for r in rows)
    return ((r0[0], r0[1], r0[2]), (r1[0], r1[1], r1[2]), (r2[0], r2[1], r2[2]))


def _fixture(s: AppState, fid: int) -> Fixture:
    if fid not in s.board.fixtures:
        raise BoardError(
            f"there is no fixture {fid} (fixtures: {', '.join(map(str, s.board.fixtures.ids))})"
        )
    return s.board.fixtures.by_id(fid)


def _click(s: AppState, it: Click) -> Outcome:
    cid = it.client_id
    if s.mode == "calibrate":
        if s.photo is None or it.uv_px is None:
            return _refuse(
                s, cid, "Click on the photo", "in calibration mode, click a hole in the photo"
            )
        u, v = it.uv_px
        w, h = s.photo.size_px
        if not (0 <= u < w and 0 <= v < h):
            return _refuse(
                s, cid, "Click on the photo", "that click is outside the photo; click a hole in it"
            )
        return Outcome(dataclasses.replace(s, calib_pending_uv=(float(u), float(v))))
    if it.hit_fixture is not None and it.hit_fixture in s.board.fixtures:
        return Outcome(dataclasses.replace(s, selected=it.hit_fixture))
    hole = None if it.xy_board_m is None else s.board.grid.nearest_hole(it.xy_board_m)
    if hole is None:
        return _refuse(
            s, cid, "Click off the board", "nothing changed; click on the board plate, near a hole"
        )
    occupant = s.board.fixtures.at_hole(hole)
    if occupant is not None:
        return Outcome(dataclasses.replace(s, selected=occupant.id))
    if s.click_action == "move" and s.selected_fixture is not None:
        return _move(s, s.selected_fixture.id, hole, None)
    t = s.new_type
    fid = s.board.fixtures.next_id()
    yaw = None if t is FixtureType.PEG else s.new_yaw_deg
    f = Fixture(fid, t, hole, yaw)
    out = _edit(s, s.board.fixtures.replace(f), None)
    return Outcome(dataclasses.replace(out.state, selected=fid), out.effects)


def _move(s: AppState, fid: int, hole: tuple[int, int], services: Services | None) -> Outcome:
    f = _fixture(s, fid)
    if not s.board.grid.contains(hole):
        raise BoardError(
            f"hole {list(hole)} is off the {s.board.grid.nx}×{s.board.grid.ny} grid; "
            f"holes run from [1, 1] to [{s.board.grid.nx}, {s.board.grid.ny}]"
        )
    if f.hole == hole:
        return Outcome(s)
    other = s.board.fixtures.at_hole(hole)
    if other is not None:
        raise BoardError(f"hole {list(hole)} holds fixture {other.id}; pick a free hole")
    return _edit(s, s.board.fixtures.replace(f.with_(hole=hole)), services)


def _valid_routes(routes: Mapping[str, str], arr: Arrangement) -> dict[str, str]:
    out: dict[str, str] = {}
    for name, text in routes.items():
        try:
            parse_route(text, arr)
        except RouteError:
            continue
        out[name] = text
    return out


def _edit(s: AppState, arr: Arrangement, services: Services | None) -> Outcome:
    """Replace the fixtures (an undoable edit). Named routes that no longer parse are left
    out of the board (undo brings them back) and reported."""
    routes = _valid_routes(s.board.routes, arr)
    dropped = sorted(set(s.board.routes) - set(routes))
    board = s.board.with_(fixtures=arr, routes=routes)
    t = _after_board_change(_push_undo(s), board, services)
    effects: tuple[Effect, ...] = ()
    if dropped:
        effects = (
            Notice(
                s.controller,
                "Route set aside",
                f"route(s) {', '.join(dropped)} no longer fit the fixtures; undo brings them back",
                "orange",
            ),
        )
    return Outcome(t, effects)


def _push_undo(s: AppState) -> AppState:
    return dataclasses.replace(s, undo=(*s.undo, s.board)[-UNDO_DEPTH:], redo=())


def _after_board_change(s: AppState, board: Board, services: Services | None) -> AppState:
    keep_trace = (
        s.trace is not None
        and board.camera == s.board.camera
        and board.image == s.board.image
        and board.fixtures.by_id(0) == s.board.fixtures.by_id(0)
    )
    sel = s.selected if s.selected in board.fixtures else None
    # Any board change invalidates the plan, even one off the route (new obstacles).
    t = dataclasses.replace(
        s, board=board, selected=sel, edits=s.edits + 1, plan=None, step_index=0, playing=False
    )
    t = _with_route_text(t, t.route_text)
    if not keep_trace:
        t = dataclasses.replace(t, trace=None)
        if services is not None:
            t = _with_trace(t, services)
    return t


def _with_route_text(s: AppState, text: str) -> AppState:
    """Re-parse the route; any change drops the plan, which no longer matches."""
    try:
        route = parse_route(text, s.board.fixtures)
    except RouteError as err:
        problem = RouteProblem(str(err), err.item, err.span)
        return dataclasses.replace(
            s,
            route_text=text,
            route=None,
            route_problem=problem,
            difficulty=None,
            plan=None,
            plan_problem=None,
            step_index=0,
            playing=False,
        )
    same = route == s.route and s.plan is not None
    return dataclasses.replace(
        s,
        route_text=text,
        route=route,
        route_problem=None,
        difficulty=difficulty(s.board, route),
        plan=s.plan if same else None,
        plan_problem=None if not same else s.plan_problem,
        step_index=s.step_index if same else 0,
        playing=s.playing if same else False,
    )


def _route_head(route: Route | None) -> tuple[int, ...] | None:
    return None if route is None else route.fixture_ids[:3]


def _with_trace(s: AppState, services: Services) -> AppState:
    head = _route_head(s.route)
    if services.trace is None or s.photo is None or s.board.camera is None:
        return dataclasses.replace(s, trace=None, trace_problem=None, trace_for=head)
    try:
        trace = services.trace(s.board, s.photo, s.route)
        return dataclasses.replace(s, trace=trace, trace_problem=None, trace_for=head)
    except CraftError as err:
        return dataclasses.replace(s, trace=None, trace_problem=str(err), trace_for=head)


def _with_calib_points(s: AppState, pts: tuple[CalibPoint, ...]) -> AppState:
    fit: CalibFit | None = None
    problem: str | None = None
    if len(pts) >= 4:
        xy = np.array([s.board.grid.xy_of_hole(p.hole) for p in pts])
        uv = np.array([p.uv_px for p in pts])
        try:
            f = fit_homography(xy, uv)
            fit = CalibFit(
                tuple(tuple(float(v) for v in row) for row in f.H),
                f.rms_px,
                len(pts),
                f.residuals_px,
                f.mirrored,
            )
        except CalibrationError as err:
            problem = str(err)
    return dataclasses.replace(s, calib_points=pts, calib_fit=fit, calib_problem=problem)


def _set_step(s: AppState, k: int) -> AppState:
    if s.plan is None or not s.plan.steps:
        return dataclasses.replace(s, step_index=0)
    return dataclasses.replace(s, step_index=min(max(int(k), 0), len(s.plan.steps) - 1))


def _plan(s: AppState, services: Services, cid: int | None) -> Outcome:
    if s.route is None:
        msg = s.route_problem.message if s.route_problem else "type a route first"
        return _refuse(s, cid, "Route has an error", msg)
    try:
        plan = services.plan(s.board, s.route, s.trace)
    except CraftError as err:
        t = dataclasses.replace(s, plan=None, plan_problem=str(err), step_index=0, playing=False)
        return Outcome(t, (Notice(cid, "No plan", str(err), "red"),))
    t = dataclasses.replace(s, plan=plan, plan_problem=None, step_index=0, playing=False)
    return Outcome(
        t, (Notice(cid, "Plan ready", f"{len(plan.steps)} steps for route {plan.route}", "green"),)
    )


def board_for_file(s: AppState) -> Board:
    """The board as it should be written: the typed route becomes ``routes["default"]``
    when it parses."""
    routes = dict(s.board.routes)
    if s.route is not None:
        routes["default"] = str(s.route)
    return s.board.with_(routes=routes)
