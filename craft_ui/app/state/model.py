"""The GUI's snapshot: :class:`AppState` and its parts, and the :class:`Services` the
reducer is given (frozen dataclasses all the way down; nothing here imports viser)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Fixture, FixtureType, Route
from craft_ui.geometry import Grasp
from craft_ui.planner import Difficulty, Plan, Step

from ..arm_preview import ArmPose, ArmTrajectory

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


CalibSource = Literal["clicks", "grid"]


@dataclasses.dataclass(frozen=True)
class CalibFit:
    """A homography on offer: RMS and per-point reprojection errors (px), whether it
    mirrors the board (i and j swapped), and where it comes from: the clicked reference
    points, or the hole grid found in the photo (``n_points`` then counts its holes)."""

    H_pixel_from_board: tuple[tuple[float, ...], ...]
    rms_px: float
    n_points: int
    residuals_px: tuple[float, ...] = ()
    mirrored: bool = False
    source: CalibSource = "clicks"


@dataclasses.dataclass(frozen=True, eq=False)
class Prediction:
    """What a rehearsal in the simulator predicts for one plan, as the timeline shows it.

    Attributes:
        plan: the plan rehearsed (the timeline shows the prediction only for this plan).
        fail_step: index of the step predicted to fail; None where none fails.
        reason: why it fails there (the runner's failure, with its category).
        summary: the prediction in one sentence.
    """

    plan: Plan
    fail_step: int | None
    reason: str | None
    summary: str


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
        token_required: the server was started with an access token; only the browsers
            in ``trusted`` (they gave it) may take control.
        trusted: the browsers that gave the access token.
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
    prediction: Prediction | None = None
    trace: CableTrace | None = None
    trace_problem: str | None = None
    trace_for: tuple[int, ...] | None = None
    undo: tuple[Board, ...] = ()
    redo: tuple[Board, ...] = ()
    controller: int | None = None
    clients: frozenset[int] = frozenset()
    token_required: bool = False
    trusted: frozenset[int] = frozenset()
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
    None; access_token: the secret a browser must give before it may take control (None:
    served on loopback, no secret)."""

    plan: PlanFn
    load_photo: PhotoFn
    trace: TraceFn | None = None
    arms: ArmFn | None = None
    access_token: str | None = None
