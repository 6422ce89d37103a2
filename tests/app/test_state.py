"""The GUI's rules, driven through intents on the pure reducer (no viser)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from craft_ui.app import state as st
from craft_ui.app.state import AppState, Notice, Services, initial_state, reduce
from craft_ui.board import Board, FixtureType, Route


def run(s: AppState, services: Services, *intents: st.Intent) -> tuple[AppState, list[st.Effect]]:
    effects: list[st.Effect] = []
    for it in intents:
        out = reduce(s, it, services)
        s = out.state
        effects.extend(out.effects)
    return s, effects


def notes(effects: list[st.Effect]) -> list[Notice]:
    return [e for e in effects if isinstance(e, Notice)]


def hole_xy(board: Board, i: int, j: int) -> tuple[float, float]:
    x, y = board.grid.xy_of_hole((i, j))
    return (float(x), float(y))


def test_click_places_fixture_snapped_to_nearest_hole(board: Board, services: Services) -> None:
    s, _ = initial_state(board, services)
    x, y = hole_xy(board, 5, 7)
    s, eff = run(
        s, services, st.SetNewFixture(FixtureType.U_CLIP, 30.0), st.Click((x + 0.004, y - 0.005))
    )
    f = s.board.fixtures.by_id(4)
    assert (f.type, f.hole, f.yaw_deg) == (FixtureType.U_CLIP, (5, 7), 30.0)
    assert s.selected == 4 and not eff


def test_click_off_board_changes_nothing_and_says_so(board: Board, services: Services) -> None:
    s0, _ = initial_state(board, services)
    s, eff = run(s0, services, st.Click((-0.5, 0.1), client_id=3))
    assert s.board == s0.board
    assert len(eff) == 1 and isinstance(eff[0], Notice) and eff[0].client_id == 3
    assert "off the board" in notes(eff)[0].title


def test_ids_reuse_smallest_free_and_peg_has_no_yaw(board: Board, services: Services) -> None:
    s, _ = initial_state(board, services)
    s, _ = run(s, services, st.SetNewFixture(FixtureType.PEG, 45.0), st.Click(hole_xy(board, 3, 3)))
    assert s.board.fixtures.by_id(4).yaw_deg is None
    s, _ = run(s, services, st.DeleteFixture(2), st.Click(hole_xy(board, 4, 4)))
    assert s.board.fixtures.by_id(2).hole == (4, 4)


def test_click_on_fixture_selects_and_move_mode_moves(board: Board, services: Services) -> None:
    s, _ = initial_state(board, services)
    s, _ = run(s, services, st.Click(hole_xy(board, 20, 15)))
    assert s.selected == 1 and len(s.board.fixtures) == 4
    s, _ = run(s, services, st.SetClickAction("move"), st.Click(hole_xy(board, 21, 16)))
    assert s.board.fixtures.by_id(1).hole == (21, 16)


def test_f0_cannot_be_deleted_or_retyped(board: Board, services: Services) -> None:
    s0, _ = initial_state(board, services)
    s, eff = run(s0, services, st.DeleteFixture(0), st.SetFixtureType(0, FixtureType.PEG))
    assert s.board == s0.board
    assert [e.body for e in eff if isinstance(e, Notice)] and all(
        "F0" in e.body for e in eff if isinstance(e, Notice)
    )


def test_undo_redo_restore_boards_and_routes(board: Board, services: Services) -> None:
    s0, _ = initial_state(board, services)
    s1, eff = run(s0, services, st.DeleteFixture(3))
    # The default route used fixture 3: set aside, reported, and the typed route flags it.
    assert "default" not in s1.board.routes and any(
        "set aside" in e.title for e in eff if isinstance(e, Notice)
    )
    assert s1.route_problem is not None and s1.route_problem.item == 3
    s2, _ = run(s1, services, st.Undo())
    assert s2.board == s0.board and s2.route is not None
    s3, _ = run(s2, services, st.Redo())
    assert s3.board == s1.board


def test_retype_and_yaw(board: Board, services: Services) -> None:
    s, _ = initial_state(board, services)
    s, _ = run(s, services, st.SetFixtureType(1, FixtureType.C_CLIP), st.SetFixtureYaw(1, 450.0))
    f = s.board.fixtures.by_id(1)
    assert f.type is FixtureType.C_CLIP and f.yaw_deg == 90.0
    s, _ = run(s, services, st.SetFixtureType(1, FixtureType.PEG))
    assert s.board.fixtures.by_id(1).yaw_deg is None
    s2, eff = run(s, services, st.SetFixtureYaw(1, 10.0))
    assert s2.board == s.board and eff


def test_route_errors_point_at_item_and_difficulty_updates(
    board: Board, services: Services
) -> None:
    s, _ = initial_state(board, services)
    assert s.difficulty is not None and s.difficulty.tier == 2
    s, _ = run(s, services, st.SetRouteText("0, 1, +2"))
    assert s.route is None and s.route_problem is not None
    assert s.route_problem.item == 1 and s.route_problem.span == (3, 4)
    assert "needs a sign" in s.route_problem.message
    s, _ = run(s, services, st.SetRouteText("0, -1, +2"))
    assert s.route is not None and s.difficulty is not None


def test_plan_timeline_and_stale_plan_dropped(board: Board, services: Services) -> None:
    s, _ = initial_state(board, services)
    s, eff = run(s, services, st.RequestPlan())
    assert s.plan is not None and any(
        isinstance(e, Notice) and e.title == "Plan ready" for e in eff
    )
    n = len(s.plan.steps)
    s, _ = run(s, services, st.SetStep(99))
    assert s.step_index == n - 1
    s, _ = run(s, services, st.StepBy(-2), st.SetPlaying(True))
    assert s.playing
    for _ in range(n):
        s, _ = run(s, services, st.Tick())
    assert s.step_index == n - 1 and not s.playing
    s, _ = run(s, services, st.Click(hole_xy(board, 2, 30)))
    assert s.plan is None


def test_plan_refused_while_route_is_bad(board: Board, services: Services) -> None:
    s, _ = initial_state(board, services)
    s, eff = run(s, services, st.SetRouteText("0, 7"), st.RequestPlan())
    assert s.plan is None and any("no fixture 7" in e.body for e in eff if isinstance(e, Notice))


def test_control_one_client_at_a_time(board: Board, services: Services) -> None:
    s, _ = initial_state(board, services)
    s, _ = run(s, services, st.ClientJoined(client_id=1), st.ClientJoined(client_id=2))
    s, _ = run(s, services, st.SetRouteText("0, -1", client_id=1))
    assert s.controller == 1
    s2, eff = run(s, services, st.SetRouteText("0, +1", client_id=2))
    assert s2.route_text == "0, -1" and notes(eff)[0].client_id == 2
    assert "watching" in notes(eff)[0].title
    s3, eff = run(s2, services, st.TakeControl(client_id=2), st.SetRouteText("0, +1", client_id=2))
    assert s3.controller == 2 and s3.route_text == "0, +1"
    assert {e.client_id for e in eff if isinstance(e, Notice)} == {1, 2}
    s4, _ = run(s3, services, st.ClientLeft(client_id=2))
    assert s4.controller is None and s4.clients == frozenset({1})


def test_calibration_fits_homography_and_applies(photo_board: Board, services: Services) -> None:
    from tests.app.conftest import H_TEST, _project

    s, _ = initial_state(photo_board.with_(camera=None), services)
    assert s.mode == "calibrate" and s.needs_calibration
    holes = [(1, 1), (30, 1), (30, 40), (1, 40), (15, 20)]
    for hole in holes[:3]:
        u, v = _project(H_TEST, photo_board.grid.xy_of_hole(hole)[None])[0]
        s, _ = run(s, services, st.Click(None, (float(u), float(v))), st.AddCalibPoint(hole))
    s_bad, eff = run(s, services, st.ApplyCalibration())
    assert s_bad.board.camera is None and "at least 4" in notes(eff)[0].body
    for hole in holes[3:]:
        u, v = _project(H_TEST, photo_board.grid.xy_of_hole(hole)[None])[0]
        s, _ = run(s, services, st.Click(None, (float(u) + 0.3, float(v))), st.AddCalibPoint(hole))
    fit = s.calib_fit
    assert fit is not None and 0.0 < fit.rms_px < 0.5
    s, eff = run(s, services, st.ApplyCalibration())
    assert s.board.camera is not None and s.mode == "annotate"
    assert s.board.camera.reprojection_error_px == pytest.approx(fit.rms_px)
    assert np.allclose(s.board.camera.H / s.board.camera.H[2, 2], H_TEST, rtol=1e-3, atol=0.5)


def test_calibration_click_outside_photo_refused(photo_board: Board, services: Services) -> None:
    s, _ = initial_state(photo_board.with_(camera=None), services)
    s2, eff = run(s, services, st.Click(None, (-5.0, 10.0)))
    assert s2.calib_pending_uv is None and eff


def test_save_writes_typed_route_as_default(board: Board, services: Services) -> None:
    s, _ = initial_state(board, services)
    s, eff = run(s, services, st.SetRouteText("0, +1, -2"), st.DownloadBoard())
    dl = eff[-1]
    assert isinstance(dl, st.SendDownload) and b'"default": "0, +1, -2"' in dl.content


def test_missing_photo_is_reported_not_fatal(board: Board, services: Services) -> None:
    b = dataclasses.replace(board, image="nowhere.png")
    s, eff = initial_state(b, services)
    assert s.photo is None and any("does not exist" in e.body for e in eff if isinstance(e, Notice))


def test_photo_at_other_resolution_rescales_or_drops_calibration(
    photo_board: Board, services: Services
) -> None:
    from craft_ui.app.state import camera_for_photo

    cam = photo_board.camera
    assert cam is not None and cam.image_size_px == (900, 700)
    same, note = camera_for_photo(cam, (900, 700))
    assert same is cam and note is None
    half, note = camera_for_photo(cam, (450, 350))
    assert half is not None and note and "scaled" in note
    xy = photo_board.grid.xy_of_hole((7, 9))
    assert np.allclose(half.pixel_from_board(xy), cam.pixel_from_board(xy) / 2.0)
    other, note = camera_for_photo(cam, (640, 640))
    assert other is None and note and "calibrate this photo" in note


def test_drag_shows_target_and_drops_on_nearest_free_hole(board: Board, services: Services) -> None:
    s0, _ = initial_state(board, services)
    x, y = hole_xy(board, 10, 10)
    s, eff = run(s0, services, st.DragFixture(1, (x + 0.003, y)))
    assert s.drag == (1, (10, 10)) and s.board == s0.board and not eff
    s, _ = run(s, services, st.DragFixture(1, (x + 0.003, y), done=True))
    assert s.drag is None and s.board.fixtures.by_id(1).hole == (10, 10) and len(s.undo) == 1
    # Onto another fixture's hole, or off the board: refused, nothing moves.
    taken = hole_xy(board, *board.fixtures.by_id(2).hole)
    s2, eff = run(s, services, st.DragFixture(1, taken, done=True))
    assert s2.board == s.board and "Hole taken" in notes(eff)[0].title
    s3, eff = run(s, services, st.DragFixture(1, None, done=True))
    assert s3.board == s.board and s3.drag is None and "off the board" in notes(eff)[0].title


def test_retrace_only_when_the_first_fixtures_of_the_route_change(photo_board: Board) -> None:
    from craft_ui.app.services import load_photo

    calls: list[str] = []

    def tracer(board: Board, photo: st.Photo, route: Route | None) -> st.CableTrace:
        calls.append(str(route))
        return st.CableTrace("complete", ((0.0, 0.0), (0.1, 0.0)))

    from tests.app.conftest import line_plan

    services = Services(plan=line_plan, load_photo=load_photo, trace=tracer)
    s, _ = initial_state(photo_board, services)
    assert len(calls) == 1
    s, _ = run(s, services, st.SetRouteText("0, -1, +2, 3,"), st.SetRouteText("0, -1, +2, 3"))
    s, _ = run(s, services, st.SetRouteText("0, -1, +2"))
    assert len(calls) == 1  # F0, F1, F2 unchanged: the trace still holds
    s, _ = run(s, services, st.SetRouteText("0, +2, -1"))
    assert len(calls) == 2 and s.trace is not None


def _intent_types() -> set[type[st.Intent]]:
    found: set[type[st.Intent]] = set()
    todo = [st.Intent]
    while todo:
        for sub in todo.pop().__subclasses__():
            if sub not in found and sub.__module__.startswith("craft_ui."):
                found.add(sub)
                todo.append(sub)
    return found


def test_every_intent_type_has_exactly_one_reducer() -> None:
    import inspect

    from craft_ui.app.state import intents

    declared = {
        obj
        for _, obj in inspect.getmembers(intents, inspect.isclass)
        if issubclass(obj, st.Intent) and obj is not st.Intent
    }
    assert len(declared) >= 30 and declared <= _intent_types()
    missing = sorted(t.__name__ for t in declared | _intent_types() if t not in st.DISPATCH)
    assert missing == [], f"intents without a reducer: {missing}"
    assert set(st.DISPATCH) <= declared


def test_an_intent_without_a_reducer_is_a_programming_error(
    board: Board, services: Services
) -> None:
    import dataclasses as dc

    @dc.dataclass(frozen=True)
    class Unknown(st.Intent):
        pass

    s, _ = initial_state(board, services)
    with pytest.raises(TypeError, match="unknown intent Unknown"):
        reduce(s, Unknown(), services)


def test_one_control_rule_for_every_panel() -> None:
    assert st.may_drive(None, 3)  # nobody holds control: anyone may act
    assert st.may_drive(3, 3)
    assert not st.may_drive(3, 4)
    assert st.may_drive(3, None)  # Python-side requests are always allowed


def test_with_an_access_token_a_browser_watches_until_it_gives_the_token(
    board: Board, services: Services
) -> None:
    secured = dataclasses.replace(services, access_token="s3cret-token")
    s, _ = initial_state(board, secured)
    assert s.token_required
    s, _ = run(s, secured, st.ClientJoined(client_id=1))
    before = s.route_text
    # Without the token: neither an edit nor Take control, and the refusal says why.
    s, eff = run(s, secured, st.SetRouteText("0, -1", client_id=1), st.TakeControl(client_id=1))
    assert s.route_text == before and s.controller is None
    assert len(notes(eff)) == 2 and all("access token" in n.body for n in notes(eff))
    s, eff = run(s, secured, st.GiveToken("wrong-token", client_id=1))
    assert 1 not in s.trusted and notes(eff)[0].color == "red"
    s, eff = run(s, secured, st.GiveToken("s3cret-token", client_id=1), st.TakeControl(client_id=1))
    assert s.controller == 1 and 1 in s.trusted
    assert st.why_not_drive(s.controller, 1, token_required=True, trusted=s.trusted) is None
    # Python-side requests (no client) are always allowed; a reload must give it again.
    s, _ = run(s, secured, st.SetRouteText("0, -1"), st.ClientLeft(client_id=1))
    assert s.route_text == "0, -1" and s.trusted == frozenset()


def test_one_name_for_a_client(board: Board, services: Services) -> None:
    s, _ = initial_state(board, services)
    s, _ = run(s, services, st.SetRouteText("0, -1", client_id=1))
    _, eff = run(s, services, st.SetRouteText("0, +1", client_id=2), st.TakeControl(client_id=2))
    for n in notes(eff):
        assert "Client" not in n.body and "client " not in n.body, n.body
    assert "browser #1" in notes(eff)[0].body


def test_a_fixture_placed_out_of_reach_is_flagged_at_once(board: Board, services: Services) -> None:
    from craft_ui.app.panel_fixtures import fixture_table_md
    from craft_ui.app.reach import out_of_reach
    from craft_ui.planner._steps import Reach

    s, _ = initial_state(board, services)
    assert out_of_reach(s.board) == ()
    reach = Reach(board)
    far = next(
        h
        for h in ((i, j) for i in range(1, 31) for j in range(1, 41))
        if not any(reach.arm_contains(a, *hole_xy(board, *h), 0.0) for a in ("left", "right"))
        and s.board.fixtures.at_hole(h) is None
    )
    s, eff = run(s, services, st.SetNewFixture(FixtureType.PEG), st.Click(hole_xy(board, *far)))
    fid = s.board.fixtures.at_hole(far).id  # type: ignore[union-attr]
    assert out_of_reach(s.board) == (fid,)
    assert any(n.title == "Out of the arms' reach" and f"F{fid}" in n.body for n in notes(eff))
    assert "out of reach" in fixture_table_md(s)


def test_detect_grid_offers_the_photo_grid_fit_and_apply_takes_it(
    photo_board: Board, services: Services
) -> None:
    from tests.app.conftest import H_TEST

    s, _ = initial_state(photo_board.with_(camera=None), services)
    s, eff = run(s, services, st.DetectGrid())
    fit = s.calib_fit
    assert fit is not None and fit.source == "grid", notes(eff)
    assert fit.n_points > 0.7 * s.board.grid.nx * s.board.grid.ny
    assert s.board.camera is None  # offered, not yet applied
    # A stray click while the grid fit is on offer loses nothing.
    s, _ = run(s, services, st.Click(None, (450.0, 350.0)), st.AddCalibPoint((3, 3)))
    assert s.calib_fit is fit and len(s.calib_points) == 1
    s, _ = run(s, services, st.RemoveCalibPoint())
    assert s.calib_fit is fit and s.calib_points == ()
    s, eff = run(s, services, st.ApplyCalibration())
    assert s.board.camera is not None and s.mode == "annotate"
    H = s.board.camera.H / s.board.camera.H[2, 2]
    xy = s.board.grid.holes_xy()
    uv_fit = np.c_[xy, np.ones(len(xy))] @ H.T
    uv_true = np.c_[xy, np.ones(len(xy))] @ H_TEST.T
    err_px = np.linalg.norm(uv_fit[:, :2] / uv_fit[:, 2:] - uv_true[:, :2] / uv_true[:, 2:], axis=1)
    assert err_px.max() < 1.0, err_px.max()


def test_detect_grid_that_fails_says_why_and_keeps_the_clicks(
    photo_board: Board, services: Services, tmp_path
) -> None:
    import cv2

    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((700, 900, 3), 128, np.uint8))
    s, _ = initial_state(photo_board.with_(camera=None), services)
    s, _ = run(s, services, st.SetPhoto(blank))
    s, _ = run(s, services, st.Click(None, (100.0, 100.0)), st.AddCalibPoint((1, 1)))
    s2, eff = run(s, services, st.Click(None, (200.0, 100.0)), st.DetectGrid())
    assert s2.calib_points == s.calib_points and s2.calib_pending_uv == (200.0, 100.0)
    assert s2.calib_fit is None
    (n,) = notes(eff)
    assert n.title == "Grid not found" and n.color == "red" and "\n" not in n.body


def test_a_watchers_drag_is_refused_with_one_notice_at_the_drop(
    board: Board, services: Services
) -> None:
    s, _ = initial_state(board, services)
    s, _ = run(s, services, st.TakeControl(client_id=1))
    moves = [st.DragFixture(1, hole_xy(board, 5 + k, 5), client_id=2) for k in range(5)]
    drop = st.DragFixture(1, hole_xy(board, 9, 5), done=True, client_id=2)
    s2, eff = run(s, services, *moves, drop)
    assert s2.board == s.board and s2.drag is None
    assert [n.title for n in notes(eff)] == ["You are watching"]


def test_the_timeline_shows_a_rehearsals_prediction_at_its_step_for_that_plan_only(
    board: Board, services: Services
) -> None:
    from craft_ui.app.panel_plan import step_md

    s, _ = initial_state(board, services)
    s, _ = run(s, services, st.RequestPlan())
    plan = s.plan
    assert plan is not None
    fails = st.Prediction(plan, 2, "the follower closed on nothing (empty grasp)", "…")
    s, _ = run(s, services, st.SetPrediction(fails))
    assert s.prediction is fails
    assert len(plan.steps) > 3
    s, _ = run(s, services, st.SetStep(2))
    assert "predicts the failure at this step" in step_md(s) and "closed on nothing" in step_md(s)
    s, _ = run(s, services, st.SetStep(1))
    assert "predicted to fail later, at step 2" in step_md(s)
    s, _ = run(s, services, st.SetStep(3))
    assert "not reached" in step_md(s)
    # A prediction for a plan the timeline no longer shows is neither kept nor shown.
    s, _ = run(s, services, st.RequestPlan())
    assert s.plan is not plan and "rehearsal" not in step_md(s)
    s, _ = run(s, services, st.SetPrediction(fails))
    assert "rehearsal" not in step_md(s)
    assert s.plan is not None
    ok = st.Prediction(s.plan, None, None, "Rehearsal: all 3 items routed.")
    s, _ = run(s, services, st.SetPrediction(ok))
    assert "Rehearsal: all 3 items routed." in step_md(s)
