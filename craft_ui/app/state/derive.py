"""How the derived parts of the state follow a change of board or route: undo history,
the parsed route and its difficulty, the dropped plan, the traced cable; and the board as
it is written to a file. Shared by the domain reducers."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from craft_ui.board import Arrangement, Board, Camera, Route, parse_route
from craft_ui.errors import BoardError, CraftError, RouteError
from craft_ui.planner import difficulty

from ..reach import out_of_reach
from .effects import Effect, Notice, Outcome
from .model import UNDO_DEPTH, AppState, RouteProblem, Services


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
        H_pixel_from_board=mat3(tuple(tuple(float(v) for v in row) for row in H)),
        image_size_px=(w1, h1),
        reprojection_error_px=(
            None if camera.reprojection_error_px is None else camera.reprojection_error_px * sx
        ),
    )
    return scaled, f"the calibration for {w0}×{h0} px was scaled to this {w1}×{h1} px photo"


def mat3(
    rows: tuple[tuple[float, ...], ...],
) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]:
    r0, r1, r2 = (tuple(float(v) for v in r) for r in rows)
    return ((r0[0], r0[1], r0[2]), (r1[0], r1[1], r1[2]), (r2[0], r2[1], r2[2]))


def check_on_grid(board: Board, hole: tuple[int, int]) -> None:
    """Raises BoardError, saying the grid's range, when ``hole`` is off the board."""
    if not board.grid.contains(hole):
        raise BoardError(
            f"hole {list(hole)} is off the {board.grid.nx}×{board.grid.ny} grid; "
            f"holes run from [1, 1] to [{board.grid.nx}, {board.grid.ny}]"
        )


def _valid_routes(routes: Mapping[str, str], arr: Arrangement) -> dict[str, str]:
    out: dict[str, str] = {}
    for name, text in routes.items():
        try:
            parse_route(text, arr)
        except RouteError:
            continue
        out[name] = text
    return out


def edit_fixtures(s: AppState, arr: Arrangement, services: Services | None) -> Outcome:
    """Replace the fixtures (an undoable edit). Named routes that no longer parse are left
    out of the board (undo brings them back) and reported."""
    routes = _valid_routes(s.board.routes, arr)
    dropped = sorted(set(s.board.routes) - set(routes))
    board = s.board.with_(fixtures=arr, routes=routes)
    t = after_board_change(push_undo(s), board, services)
    effects: list[Effect] = []
    if dropped:
        effects.append(
            Notice(
                s.controller,
                "Route set aside",
                f"route(s) {', '.join(dropped)} no longer fit the fixtures; undo brings them back",
                "orange",
            )
        )
    newly = sorted(set(out_of_reach(board)) - set(out_of_reach(s.board)))
    if newly:
        names = ", ".join(f"F{k} at hole {board.fixtures.by_id(k).hole}" for k in newly)
        effects.append(
            Notice(
                s.controller,
                "Out of the arms' reach",
                f"{names}: neither arm reaches it (the outlines on the board show each arm's "
                "reach); a route through it cannot be planned",
                "orange",
            )
        )
    return Outcome(t, tuple(effects))


def push_undo(s: AppState) -> AppState:
    return dataclasses.replace(s, undo=(*s.undo, s.board)[-UNDO_DEPTH:], redo=())


def after_board_change(s: AppState, board: Board, services: Services | None) -> AppState:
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
    t = with_route_text(t, t.route_text)
    if not keep_trace:
        t = dataclasses.replace(t, trace=None)
        if services is not None:
            t = with_trace(t, services)
    return t


def with_route_text(s: AppState, text: str) -> AppState:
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


def route_head(route: Route | None) -> tuple[int, ...] | None:
    return None if route is None else route.fixture_ids[:3]


def with_trace(s: AppState, services: Services) -> AppState:
    head = route_head(s.route)
    if services.trace is None or s.photo is None or s.board.camera is None:
        return dataclasses.replace(s, trace=None, trace_problem=None, trace_for=head)
    try:
        trace = services.trace(s.board, s.photo, s.route)
        return dataclasses.replace(s, trace=trace, trace_problem=None, trace_for=head)
    except CraftError as err:
        return dataclasses.replace(s, trace=None, trace_problem=str(err), trace_for=head)


def board_for_file(s: AppState) -> Board:
    """The board as it should be written: the typed route becomes ``routes["default"]``
    when it parses."""
    routes = dict(s.board.routes)
    if s.route is not None:
        routes["default"] = str(s.route)
    return s.board.with_(routes=routes)
