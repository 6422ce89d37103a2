"""Intents: what a viser callback asks for, as frozen dataclasses. ``client_id`` is the
viser client, None when the request comes from Python (tests, the command line), which is
always allowed."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from craft_ui.board import Board, Camera, FixtureType

from ..arm_preview import ArmTrajectory
from .model import ClickAction, Mode, Prediction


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
class SetPrediction(Intent):
    """A rehearsal's prediction for a plan (ignored if the plan has changed since)."""

    prediction: Prediction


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
class UseBackendView(Intent):
    """Show, trace and plan from the connected backend's own overhead view (the image file
    at ``path``, taken by ``camera``) instead of the board's photo; ``source`` names the
    backend in the operator's words."""

    path: Path
    camera: Camera
    source: str = "simulator"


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
class DetectGrid(Intent):
    """Find the board's hole grid in the photo and offer its homography (no clicks)."""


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
class GiveToken(Intent):
    """A browser gives the server's access token (typed, or from ``?token=`` in its
    address)."""

    token: str


@dataclasses.dataclass(frozen=True)
class ClientJoined(Intent):
    pass


@dataclasses.dataclass(frozen=True)
class ClientLeft(Intent):
    pass
