"""The session reducer: opening a board (the photo read, the route parsed, the cable
traced), saving and downloading it, who holds control, and the browsers connected."""

from __future__ import annotations

import dataclasses
import hmac
from collections.abc import Mapping
from pathlib import Path

from craft_ui.board import Board, board_to_json
from craft_ui.errors import CraftError

from .control import TOKEN_MISSING, client_name
from .derive import board_for_file, camera_for_photo, with_route_text, with_trace
from .effects import Effect, Notice, Outcome, Reducer, SendDownload, WriteBoard, refuse
from .intents import (
    ClientJoined,
    ClientLeft,
    DownloadBoard,
    GiveToken,
    Intent,
    LoadBoard,
    ReleaseControl,
    SaveBoard,
    TakeControl,
    UseBackendView,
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
    first = AppState(board=board, token_required=services.access_token is not None)
    out = _load(first, board, source_path, route_text, services, None)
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
        token_required=state.token_required,
        trusted=state.trusted,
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
    if s.token_required and cid not in s.trusted:
        return refuse(s, cid, "Control not given", TOKEN_MISSING)
    notes = [Notice(cid, "You hold control", "other browsers now watch", "green")]
    if s.controller is not None:
        notes.append(
            Notice(
                s.controller,
                "Control taken",
                f"{client_name(cid)} took control; you now watch",
                "orange",
            )
        )
    return Outcome(dataclasses.replace(s, controller=cid), tuple(notes))


def _release_control(s: AppState, it: ReleaseControl, _services: Services) -> Outcome:
    if it.client_id is not None and s.controller != it.client_id:
        return Outcome(s)
    return Outcome(dataclasses.replace(s, controller=None))


def _give_token(s: AppState, it: GiveToken, services: Services) -> Outcome:
    cid = it.client_id
    if cid is None or not s.token_required or not it.token:
        return Outcome(s)
    # Compared in constant time: the token guards the robot.
    if services.access_token is None or not hmac.compare_digest(
        it.token.encode(), services.access_token.encode()
    ):
        return refuse(s, cid, "Wrong access token", "check the token printed by 'craft-ui serve'")
    if cid in s.trusted:
        return Outcome(s)
    return Outcome(
        dataclasses.replace(s, trusted=s.trusted | {cid}),
        (Notice(cid, "Access token accepted", "this browser may now take control", "green"),),
    )


def _use_backend_view(s: AppState, it: UseBackendView, services: Services) -> Outcome:
    try:
        photo = services.load_photo(it.path)
    except CraftError as err:
        return refuse(s, it.client_id, f"The {it.source}'s view is not shown", str(err))
    board = s.board.with_(image=str(it.path), camera=it.camera)
    t = dataclasses.replace(
        s,
        board=board,
        photo=photo,
        mode="annotate",
        calib_points=(),
        calib_pending_uv=None,
        calib_fit=None,
        calib_problem=None,
        plan=None,
        plan_problem=None,
        step_index=0,
        playing=False,
        arm_trajectory=None,
    )
    t = with_trace(t, services)
    said = (
        f"The photo is now the {it.source}'s overhead view: the {it.source}'s cable lies "
        "where it settled, not where your photo showed it, so the traced cable and the plan "
        f"now come from this view. Edit the board and the {it.source} must connect again."
    )
    if t.trace is None or t.trace.status != "complete":
        why = t.trace_problem or (t.trace.status if t.trace is not None else "no tracer")
        said += f" The cable could not be traced in it ({why}): the plan assumes the default lay."
    if t.route is None:
        return Outcome(t, (Notice(None, f"Showing the {it.source}'s view", said, "yellow"),))
    try:
        plan = services.plan(t.board, t.route, t.trace)
    except CraftError as err:
        t = dataclasses.replace(t, plan_problem=str(err))
        return Outcome(
            t,
            (Notice(None, f"Showing the {it.source}'s view", f"{said} No plan: {err}", "red"),),
        )
    t = dataclasses.replace(t, plan=plan)
    said += f" Planned again: {len(plan.steps)} steps."
    return Outcome(t, (Notice(None, f"Showing the {it.source}'s view", said, "yellow"),))


def _client_joined(s: AppState, it: ClientJoined, _services: Services) -> Outcome:
    if it.client_id is None:
        return Outcome(s)
    return Outcome(dataclasses.replace(s, clients=s.clients | {it.client_id}))


def _client_left(s: AppState, it: ClientLeft, _services: Services) -> Outcome:
    cid = it.client_id
    if cid is None:
        return Outcome(s)
    ctrl = None if s.controller == cid else s.controller
    return Outcome(
        dataclasses.replace(
            s, clients=s.clients - {cid}, controller=ctrl, trusted=s.trusted - {cid}
        )
    )


REDUCERS: Mapping[type[Intent], Reducer] = {
    LoadBoard: _load_board,
    SaveBoard: _save,
    DownloadBoard: _download,
    TakeControl: _take_control,
    ReleaseControl: _release_control,
    GiveToken: _give_token,
    UseBackendView: _use_backend_view,
    ClientJoined: _client_joined,
    ClientLeft: _client_left,
}
