"""The fixtures reducer: clicks on the board, selection, placing, moving, dragging,
retyping, turning and deleting fixtures, and undo / redo of board edits."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

from craft_ui.board import Fixture, FixtureType
from craft_ui.errors import BoardError

from . import calibration
from .derive import after_board_change, check_on_grid, edit_fixtures
from .effects import Outcome, Reducer, refuse
from .intents import (
    Click,
    DeleteFixture,
    DragFixture,
    Intent,
    MoveFixture,
    Redo,
    SelectFixture,
    SetClickAction,
    SetFixtureType,
    SetFixtureYaw,
    SetNewFixture,
    Undo,
)
from .model import UNDO_DEPTH, AppState, Services


def _norm_yaw(yaw_deg: float) -> float:
    if not math.isfinite(yaw_deg):
        raise BoardError(f"yaw {yaw_deg!r} is not a number; enter degrees, e.g. 90")
    return float(yaw_deg % 360.0)


def _fixture(s: AppState, fid: int) -> Fixture:
    if fid not in s.board.fixtures:
        raise BoardError(
            f"there is no fixture {fid} (fixtures: {', '.join(map(str, s.board.fixtures.ids))})"
        )
    return s.board.fixtures.by_id(fid)


def _click(s: AppState, it: Click, _services: Services) -> Outcome:
    cid = it.client_id
    if s.mode == "calibrate":
        return calibration.mark_pixel(s, it)
    if it.hit_fixture is not None and it.hit_fixture in s.board.fixtures:
        return Outcome(dataclasses.replace(s, selected=it.hit_fixture))
    hole = None if it.xy_board_m is None else s.board.grid.nearest_hole(it.xy_board_m)
    if hole is None:
        return refuse(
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
    out = edit_fixtures(s, s.board.fixtures.replace(f), None)
    return Outcome(dataclasses.replace(out.state, selected=fid), out.effects)


def _move(s: AppState, fid: int, hole: tuple[int, int], services: Services | None) -> Outcome:
    f = _fixture(s, fid)
    check_on_grid(s.board, hole)
    if f.hole == hole:
        return Outcome(s)
    other = s.board.fixtures.at_hole(hole)
    if other is not None:
        raise BoardError(f"hole {list(hole)} holds fixture {other.id}; pick a free hole")
    return edit_fixtures(s, s.board.fixtures.replace(f.with_(hole=hole)), services)


def _select(s: AppState, it: SelectFixture, _services: Services) -> Outcome:
    fid = it.fixture_id
    if fid is not None and fid not in s.board.fixtures:
        return refuse(s, it.client_id, "No such fixture", f"there is no fixture {fid}")
    return Outcome(dataclasses.replace(s, selected=fid))


def _set_new_fixture(s: AppState, it: SetNewFixture, _services: Services) -> Outcome:
    return Outcome(dataclasses.replace(s, new_type=it.type, new_yaw_deg=_norm_yaw(it.yaw_deg)))


def _set_click_action(s: AppState, it: SetClickAction, _services: Services) -> Outcome:
    return Outcome(dataclasses.replace(s, click_action=it.action))


def _set_type(s: AppState, it: SetFixtureType, services: Services) -> Outcome:
    fid, t = it.fixture_id, it.type
    f = _fixture(s, fid)
    if f.type is t:
        return Outcome(s)
    if fid == 0:
        raise BoardError(
            "fixture 0 is the connector F0 where the cable is fixed; it stays a connector"
        )
    yaw = None if t is FixtureType.PEG else (f.yaw_deg if f.yaw_deg is not None else s.new_yaw_deg)
    return edit_fixtures(s, s.board.fixtures.replace(f.with_(type=t, yaw_deg=yaw)), services)


def _set_yaw(s: AppState, it: SetFixtureYaw, services: Services) -> Outcome:
    fid = it.fixture_id
    f = _fixture(s, fid)
    if not f.type.has_yaw:
        raise BoardError(f"fixture {fid} is a peg; a peg is round and takes no yaw")
    yaw = _norm_yaw(it.yaw_deg)
    if f.yaw_deg == yaw:
        return Outcome(s)
    return edit_fixtures(s, s.board.fixtures.replace(f.with_(yaw_deg=yaw)), services)


def _move_to(s: AppState, it: MoveFixture, services: Services) -> Outcome:
    return _move(s, it.fixture_id, it.hole, services)


def _drag(s: AppState, it: DragFixture, services: Services) -> Outcome:
    fid, xy, cid = it.fixture_id, it.xy_board_m, it.client_id
    _fixture(s, fid)
    hole = None if xy is None else s.board.grid.nearest_hole(xy)
    if not it.done:
        return Outcome(dataclasses.replace(s, drag=(fid, hole), selected=fid))
    t = dataclasses.replace(s, drag=None, selected=fid)
    if hole is None:
        return refuse(t, cid, "Dropped off the board", "nothing moved; drop the fixture on a hole")
    other = s.board.fixtures.at_hole(hole)
    if other is not None and other.id != fid:
        return refuse(
            t,
            cid,
            "Hole taken",
            f"hole {list(hole)} holds fixture {other.id}; pick a free hole",
        )
    return _move(t, fid, hole, services)


def _delete(s: AppState, it: DeleteFixture, services: Services) -> Outcome:
    fid = it.fixture_id
    _fixture(s, fid)
    if fid == 0:
        raise BoardError("fixture 0 is the connector F0 where the cable is fixed; move it instead")
    out = edit_fixtures(s, s.board.fixtures.without(fid), services)
    return Outcome(dataclasses.replace(out.state, selected=None), out.effects)


def _undo(s: AppState, it: Undo, services: Services) -> Outcome:
    if not s.undo:
        return refuse(s, it.client_id, "Nothing to undo", "")
    prev = s.undo[-1]
    t = dataclasses.replace(s, undo=s.undo[:-1], redo=(*s.redo, s.board))
    return Outcome(after_board_change(t, prev, services))


def _redo(s: AppState, it: Redo, services: Services) -> Outcome:
    if not s.redo:
        return refuse(s, it.client_id, "Nothing to redo", "")
    nxt = s.redo[-1]
    t = dataclasses.replace(s, redo=s.redo[:-1], undo=(*s.undo, s.board)[-UNDO_DEPTH:])
    return Outcome(after_board_change(t, nxt, services))


REDUCERS: Mapping[type[Intent], Reducer] = {
    Click: _click,
    SelectFixture: _select,
    SetNewFixture: _set_new_fixture,
    SetClickAction: _set_click_action,
    SetFixtureType: _set_type,
    SetFixtureYaw: _set_yaw,
    MoveFixture: _move_to,
    DragFixture: _drag,
    DeleteFixture: _delete,
    Undo: _undo,
    Redo: _redo,
}
