"""The session reducer: opening a board (the photo read, the route parsed, the cable
traced), saving and downloading it, who holds control, and the browsers connected."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

from craft_ui.board import Board, board_to_json
from craft_ui.errors import CraftError

from .derive import board_for_file, camera_for_photo, with_route_text, with_trace
from .effects import Effect, Notice, Outcome, Reducer, SendDownload, WriteBoard
from .intents import (
    ClientJoined,
    ClientLeft,
    DownloadBoard,
    Intent,
    LoadBoard,
    ReleaseControl,
    SaveBoard,
    TakeControl,
)
from .model import AppState, Photo, Services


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
    s = with_route_text(s, route_text)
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
    s = with_trace(s, services)
    return Outcome(s, tuple(effects))


def _load_board(s: AppState, it: LoadBoard, services: Services) -> Outcome:
    out = _load(s, it.board, it.source_path, it.route_text, services, it.client_id)
    return Outcome(dataclasses.replace(out.state, restored_at=it.restored_at), out.effects)


def _save(s: AppState, it: SaveBoard, _services: Services) -> Outcome:
    return Outcome(s, (WriteBoard(it.client_id, board_for_file(s), it.path),))


def _download(s: AppState, it: DownloadBoard, _services: Services) -> Outcome:
    content = board_to_json(board_for_file(s)).encode("utf-8")
    return Outcome(s, (SendDownload(it.client_id, "board.json", content),))


def _take_control(s: AppState, it: TakeControl, _services: Services) -> Outcome:
    cid = it.client_id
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


def _release_control(s: AppState, it: ReleaseControl, _services: Services) -> Outcome:
    if it.client_id is not None and s.controller != it.client_id:
        return Outcome(s)
    return Outcome(dataclasses.replace(s, controller=None))


def _client_joined(s: AppState, it: ClientJoined, _services: Services) -> Outcome:
    if it.client_id is None:
        return Outcome(s)
    return Outcome(dataclasses.replace(s, clients=s.clients | {it.client_id}))


def _client_left(s: AppState, it: ClientLeft, _services: Services) -> Outcome:
    cid = it.client_id
    if cid is None:
        return Outcome(s)
    ctrl = None if s.controller == cid else s.controller
    return Outcome(dataclasses.replace(s, clients=s.clients - {cid}, controller=ctrl))


REDUCERS: Mapping[type[Intent], Reducer] = {
    LoadBoard: _load_board,
    SaveBoard: _save,
    DownloadBoard: _download,
    TakeControl: _take_control,
    ReleaseControl: _release_control,
    ClientJoined: _client_joined,
    ClientLeft: _client_left,
}
