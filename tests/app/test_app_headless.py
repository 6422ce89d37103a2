"""The GUI on a real viser server, driven without a browser: rays, widgets, scene nodes,
autosave and restore, uploads, save, the preview command."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest
import viser

from craft_ui.app import state as st
from craft_ui.app.app import OperatorApp
from craft_ui.app.autosave import AutosaveStore
from craft_ui.app.cli import PreviewOptions, ServeOptions, build_app, run_preview, run_serve
from craft_ui.app.errors import AppError
from craft_ui.board import Board, FixtureType, board_to_json, load_board


@pytest.fixture
def app(board: Board, services: st.Services, tmp_path: Path) -> Iterator[OperatorApp]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    s, eff = st.initial_state(board, services, source_path=None)
    a = OperatorApp(
        server, s, services, autosave=AutosaveStore(tmp_path / "state"), initial_effects=eff
    )
    yield a
    a.close()
    server.stop()


def ray_to_hole(board: Board, hole: tuple[int, int], *, offset=(0.25, 0.05, 0.6)):
    x, y = board.grid.xy_of_hole(hole)
    target = board.placement.robot_from_board((x, y, 0.0))
    origin = target + np.asarray(offset)
    return origin, (target - origin) / np.linalg.norm(target - origin)


def node(app: OperatorApp, name: str) -> object | None:
    return app.server.scene.get_handle_by_name(name)


def test_click_ray_places_fixture_and_draws_it(app: OperatorApp) -> None:
    b = app.state.board
    app.fixtures.new_type.value = "U-clip"
    app.fixtures.new_yaw.value = 90.0
    app.enqueue(app.click_intent(*ray_to_hole(b, (6, 9))))
    app.wait_idle()
    f = app.state.board.fixtures.at_hole((6, 9))
    assert f is not None and f.type is FixtureType.U_CLIP and f.yaw_deg == 90.0
    assert node(app, f"/board/fixtures/f{f.id}/body") is not None
    assert "| F4 ◀ | U-clip | (6, 9) | 90 |" in app.fixtures.table.content


def test_click_off_board_notifies_and_changes_nothing(app: OperatorApp) -> None:
    before = app.state.board
    origin = np.array([0.3, 0.0, 0.5])
    app.enqueue(app.click_intent(origin, (-1.0, 0.0, 0.0)))  # towards the horizon
    app.enqueue(
        app.click_intent(origin, np.array([0.9, 0.9, -0.1]) / np.linalg.norm([0.9, 0.9, -0.1]))
    )
    app.wait_idle()
    assert app.state.board == before
    assert [n.title for n in list(app.notices)[-2:]] == ["Click off the board"] * 2


def test_selected_fixture_widgets_retype_move_and_delete(app: OperatorApp) -> None:
    b = app.state.board
    app.enqueue(app.click_intent(*ray_to_hole(b, b.fixtures.by_id(2).hole)))
    app.wait_idle()
    assert app.state.selected == 2 and app.fixtures.selected.value == "F2 C-clip"
    app.fixtures.sel_yaw.value = 30.0
    app.wait_idle()
    assert app.state.board.fixtures.by_id(2).yaw_deg == 30.0
    app.fixtures.click_action.value = "move the selected fixture"
    app.enqueue(app.click_intent(*ray_to_hole(b, (13, 29))))
    app.wait_idle()
    assert app.state.board.fixtures.by_id(2).hole == (13, 29)
    app.fixtures.delete.value = True  # a click
    app.wait_idle()
    assert 2 not in app.state.board.fixtures and node(app, "/board/fixtures/f2") is None
    app.fixtures.undo.value = True
    app.wait_idle()
    assert (
        app.state.board.fixtures.by_id(2).hole == (13, 29)
        and node(app, "/board/fixtures/f2") is not None
    )


def test_route_text_updates_check_score_and_route_drawing(app: OperatorApp) -> None:
    app.route.text.value = "0, 1, +2"
    app.wait_idle()
    assert "needs a sign" in app.route.status.content and "<mark" in app.route.status.content
    assert node(app, "/board/route/flat") is None
    app.route.text.value = "0, +1, -2, 3"
    app.wait_idle()
    assert "✔" in app.route.status.content and "tier" in app.route.score.content
    assert node(app, "/board/route/flat") is not None and node(app, "/board/route/3d") is not None


def test_plan_button_timeline_and_step_description(app: OperatorApp) -> None:
    app.plan.plan.value = True
    app.wait_idle()
    plan = app.state.plan
    assert plan is not None
    assert (
        node(app, "/board/plan/right/path") is not None
        and node(app, "/board/plan/left/frames") is not None
    )
    assert app.plan.slider.max == len(plan.steps) - 1 and not app.plan.slider.disabled
    app.plan.slider.value = 3
    app.wait_idle()
    assert app.state.step_index == 3 and "Step 3 of 0–" in app.plan.current.content
    app.plan.next.value = True
    app.wait_idle()
    assert app.state.step_index == 4 and app.plan.slider.value == 4
    current = app.server.scene.get_handle_by_name("/board/plan_current")
    assert current is not None and np.allclose(current.position, plan.steps[4].pose.xyz)


def test_playback_advances_on_its_own(app: OperatorApp) -> None:
    import time

    app.plan.plan.value = True
    app.plan.rate.value = 10.0
    app.wait_idle()
    app.plan.playing.value = True
    time.sleep(0.6)
    app.wait_idle()
    assert app.state.step_index >= 3


def test_watcher_edits_are_refused(app: OperatorApp) -> None:
    app.enqueue(st.ClientJoined(client_id=11))
    app.enqueue(st.ClientJoined(client_id=12))
    app.enqueue(st.SetRouteText("0, +1", client_id=11))
    app.enqueue(st.SetRouteText("0, -1", client_id=12))
    app.enqueue(app.click_intent(*ray_to_hole(app.state.board, (3, 3)), client_id=12))
    app.wait_idle()
    assert app.state.controller == 11 and app.state.route_text == "0, +1"
    assert app.state.board.fixtures.at_hole((3, 3)) is None
    assert [n.client_id for n in app.notices if n.title == "You are watching"] == [12, 12]
    # The shared widget shows the holder's text again, not the refused one.
    assert app.route.text.value == "0, +1"
    assert "browser #11" in app.control.info.content


def test_every_edit_is_autosaved_and_restored(tmp_path: Path) -> None:
    src = tmp_path / "b" / "board.json"
    src.parent.mkdir()
    src.write_text(board_to_json(load_board("demo_tier2")))
    root = tmp_path / "state"
    app = build_app(str(src), port=0, autosave_root=root)
    try:
        app.enqueue(st.SetNewFixture(FixtureType.PEG))
        app.enqueue(app.click_intent(*ray_to_hole(app.state.board, (8, 8))))
        app.enqueue(st.SetRouteText("0, -1, +4"))
        app.wait_idle()
        saved = app.last_autosave
        assert saved is not None and saved.is_file()
        doc = json.loads(saved.read_text())
        assert doc["route_text"] == "0, -1, +4" and [8, 8] in [
            f["hole"] for f in doc["board"]["fixtures"]
        ]
    finally:
        app.close()
        app.server.stop()
    # A new session (after a crash or a closed tab) comes back with the edits.
    app2 = build_app(str(src), port=0, autosave_root=root)
    try:
        app2.wait_idle()
        assert app2.state.board.fixtures.at_hole((8, 8)) is not None
        assert app2.state.route_text == "0, -1, +4"
        # Told to the first browser that connects (none has yet) ...
        assert any(n.title == "Restored unsaved edits" for n in app2.pending_notices)
        # Said in the panel too, for a browser that connects later.
        assert app2.state.restored_at and "restored" in app2.files.status.content
        app2.request_revert(None)
        app2.wait_idle()
        assert app2.state.board.fixtures.at_hole((8, 8)) is None
        assert app2.state.restored_at is None
    finally:
        app2.close()
        app2.server.stop()
    assert load_board(src).fixtures.at_hole((8, 8)) is None  # the file itself is untouched


def test_upload_board_and_photo_then_calibrate_mode(app: OperatorApp, photo_board: Board) -> None:
    assert photo_board.image_path() is not None
    bad = b'{"schema": "craft_ui.board/1", "name": "x"}'
    app.request_open_upload("x.json", bad, None)
    app.wait_idle()
    assert app.notices[-1].title == "Board not opened" and "grid" in app.notices[-1].body
    text = board_to_json(load_board("tier1_pegs")).encode()
    app.request_open_upload("board.json", text, None)
    app.wait_idle()
    assert app.state.board.name == "tier1_pegs" and app.state.source_path is None
    app.request_photo_upload("top.png", photo_board.image_path().read_bytes(), None)  # type: ignore[union-attr]
    app.wait_idle()
    assert app.state.photo is not None and app.state.mode == "calibrate"
    assert node(app, "/board/raw_photo") is not None and node(app, "/board/plate") is None
    # A click on the raw photo records the pixel under it.
    b = app.state.board
    T = app.scene.T_board_from_raw_photo
    assert T is not None
    xy = T @ (450.0, 350.0, 1.0)
    target = b.placement.robot_from_board((xy[0] / xy[2], xy[1] / xy[2], 0.0))
    app.enqueue(app.click_intent(target + np.array([0.0, 0.0, 0.5]), (0, 0, -1.0)))
    app.wait_idle()
    assert app.state.calib_pending_uv is not None
    assert np.allclose(app.state.calib_pending_uv, (450.0, 350.0), atol=1e-6)


def test_save_writes_board_and_copies_photo(
    app: OperatorApp, photo_board: Board, tmp_path: Path
) -> None:
    app.enqueue(st.LoadBoard(photo_board, None))
    app.enqueue(st.SetRouteText("0, +1, -2, 3"))
    out = tmp_path / "saved" / "board.json"
    app.enqueue(st.SaveBoard(out))
    app.wait_idle()
    assert app.notices[-1].title == "Saved"
    back = load_board(out)
    assert back.routes["default"] == "0, +1, -2, 3" and back.image == "overhead.png"
    assert (out.parent / "overhead.png").is_file() and back.camera == photo_board.camera
    assert node(app, "/board/plate") is not None


def test_save_to_unwritable_path_says_so(app: OperatorApp, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    app.enqueue(st.SaveBoard(blocker / "board.json"))
    app.wait_idle()
    assert app.notices[-1].title == "Not saved"


def test_preview_command_writes_png(photo_board: Board, tmp_path: Path) -> None:
    pytest.importorskip("craft_ui.planner.build")
    out = tmp_path / "preview.png"
    assert photo_board.source_dir is not None
    options = PreviewOptions(output=str(out), board=str(photo_board.source_dir / "board.json"))
    assert run_preview(options) == 0
    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] > 700
    # The route (yellow) is drawn over the photo near F1's hole.
    options = dataclasses.replace(options, output=str(tmp_path / "nope" / "p.png"))
    with pytest.raises(AppError, match="does not exist"):
        run_preview(options)


def test_serve_rejects_bad_port() -> None:
    with pytest.raises(AppError, match="--port 70000"):
        run_serve(ServeOptions(port=70000))


def test_traced_cable_and_grasps_drawn_from_rendered_photo(tmp_path: Path) -> None:
    """End to end with the perception layer: a rendered overhead photo is traced from F0
    and the trace and the initial grasp points appear in the scene."""
    annotate = pytest.importorskip("craft_ui.annotate")
    if not hasattr(annotate, "render_overhead"):
        pytest.skip("the overhead renderer is not installed")
    from craft_ui.board import save_board

    board = load_board("demo_tier2")
    cam = annotate.default_camera(board, 960, 540)
    r = annotate.render_overhead(
        board, annotate.RenderOptions(seed=1, width_px=960, height_px=540), camera=cam
    )
    cv2.imwrite(str(tmp_path / "overhead.png"), cv2.cvtColor(r.image_rgb, cv2.COLOR_RGB2BGR))
    path = save_board(board.with_(image="overhead.png", camera=cam), tmp_path / "board.json")
    app = build_app(str(path), port=0, autosave_root=tmp_path / "state")
    try:
        app.wait_idle()
        tr = app.state.trace
        assert tr is not None and tr.status == "complete", app.state.trace_problem
        assert tr.grasp_follow is not None and tr.grasp_lead is not None
        assert node(app, "/board/trace/cable") is not None
        assert node(app, "/board/trace/grasp_follow") is not None
        # The trace starts at F0's cable exit.
        f0 = board.xy_of(0)
        assert np.hypot(*(np.asarray(tr.points_xy_m[0]) - f0)) < 0.03
        assert "Cable traced from the photo: complete" in app.plan.current.content
    finally:
        app.close()
        app.server.stop()


def test_save_defaults_keep_shipped_boards_untouched(
    app: OperatorApp, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from craft_ui.app.panel_files import default_save_path
    from craft_ui.board import resolve_board_path

    monkeypatch.setenv("CRAFT_UI_STATE_DIR", str(tmp_path / "st"))
    shipped = dataclasses.replace(app.state, source_path=resolve_board_path("demo_tier2"))
    assert default_save_path(shipped) == tmp_path / "st" / "boards" / "gui_test" / "board.json"
    own = dataclasses.replace(app.state, source_path=tmp_path / "mine" / "board.json")
    assert default_save_path(own) == tmp_path / "mine" / "board.json"


def test_large_raw_photo_is_sent_smaller_but_clicks_map_to_full_pixels(
    app: OperatorApp, tmp_path: Path
) -> None:
    big = np.zeros((2400, 3600, 3), np.uint8)
    big[:, :, 1] = np.linspace(0, 255, 3600, dtype=np.uint8)[None, :]
    path = tmp_path / "big.png"
    cv2.imwrite(str(path), big)
    app.enqueue(st.SetPhoto(path))
    app.wait_idle()
    assert app.state.mode == "calibrate"
    handle = app.server.scene.get_handle_by_name("/board/raw_photo")
    assert handle is not None and max(handle.image.shape[:2]) == 2048  # type: ignore[attr-defined]
    T = app.scene.T_board_from_raw_photo
    assert T is not None
    q = T @ (3000.0, 2000.0, 1.0)
    target = app.state.board.placement.robot_from_board((q[0] / q[2], q[1] / q[2], 0.0))
    app.enqueue(app.click_intent(target + np.array([0.0, 0.0, 0.4]), (0.0, 0.0, -1.0)))
    app.wait_idle()
    assert app.state.calib_pending_uv is not None
    assert np.allclose(app.state.calib_pending_uv, (3000.0, 2000.0), atol=1e-6)


def test_robot_follows_the_timeline_with_reach_checked(tmp_path: Path) -> None:
    pytest.importorskip("craft_ui.robot.yumi_kinematics")
    import time

    from craft_ui.robot import yumi_kinematics as yk

    app = build_app("demo_tier2", port=0, autosave_root=tmp_path / "state")
    try:
        if app.scene._robot is None:
            pytest.skip("the simulator's YuMi model is not available")
        app.enqueue(st.RequestPlan())
        app.wait_idle()
        deadline = time.monotonic() + 60
        while app.state.arm_pose is None and time.monotonic() < deadline:
            time.sleep(0.1)
            app.wait_idle()
        tr = app.state.arm_trajectory
        plan = app.state.plan
        assert tr is not None and plan is not None and len(tr.poses) == len(plan.steps)
        board = app.state.board
        k = next(i for i, p in enumerate(tr.poses) if p.reached and plan.steps[i].arm == "right")
        app.enqueue(st.SetStep(k))
        app.wait_idle()
        step = plan.steps[k]
        tcp = yk.fk("right", tr.poses[k].q_right_rad)[:3, 3]
        assert np.linalg.norm(tcp - board.placement.robot_from_board(step.pose.xyz)) < 0.003
        # The drawn gripper body moved with the joints (it is not at home any more).
        grip = app.server.scene.get_handle_by_name("/robot/yumi_gripper_r")
        assert grip is not None
        home = app.scene._robot.pose(None)["yumi_gripper_r"].position
        assert np.linalg.norm(np.asarray(grip.position) - home) > 0.05
        assert "arms: target reached" in app.plan.current.content
    finally:
        app.close()
        app.server.stop()


def test_files_panel_follows_the_opened_board(app: OperatorApp) -> None:
    app.request_open_static("tier1_pegs", None)
    app.wait_idle()
    assert app.state.board.name == "tier1_pegs" and app.files.board.value == "tier1_pegs"
    assert "tier1_pegs" in app.files.save_path.value
    app.files.save_path.value = "/tmp/somewhere/board.json"
    app.enqueue(st.SetRouteText(app.state.route_text + " "))
    app.wait_idle()
    assert app.files.save_path.value == "/tmp/somewhere/board.json"
    app.request_open_static("demo_tier2", None)
    app.wait_idle()
    assert "demo_tier2" in app.files.save_path.value


def test_serve_beyond_loopback_needs_a_token() -> None:
    from craft_ui.app.cli import access_token

    assert access_token("127.0.0.1", None) is None
    with pytest.raises(AppError, match="--token"):
        access_token("0.0.0.0", None)
    auto = access_token("0.0.0.0", "auto")
    assert auto is not None and len(auto) >= 16 and auto != access_token("0.0.0.0", "auto")
    assert access_token("192.168.1.20", "a-long-secret") == "a-long-secret"
    with pytest.raises(AppError, match="8 or more"):
        access_token("0.0.0.0", "short")


def test_serve_on_an_open_host_without_token_exits_2_with_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from craft_ui.cli import main

    assert main(["serve", "--host", "0.0.0.0", "--port", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--token" in err


def test_one_step_number_on_the_slider_the_label_and_the_panel(app: OperatorApp) -> None:
    """The plan's own index (the one the execution log and the plan JSON give) is the
    number the slider, the 3D label and the panel show; phases read as words."""
    app.enqueue(st.RequestPlan())
    app.wait_idle()
    plan = app.state.plan
    assert plan is not None
    app.enqueue(st.SetStep(2))
    app.wait_idle()
    step = plan.steps[2]
    assert step.index == 2 and plan.to_json()["steps"][2]["index"] == 2
    assert app.plan.slider.value == 2
    label = app.server.scene.get_handle_by_name("/board/plan_current/label")
    assert isinstance(label, viser.LabelHandle) and label.text.startswith("2: ")
    assert f"Step 2 of 0–{len(plan.steps) - 1}" in app.plan.current.content
    assert step.phase not in app.plan.current.content.split("·")[1]  # words, not "G1"
    # Only the current step carries a label.
    for arm in ("left", "right"):
        assert node(app, f"/board/plan/{arm}/labels") is None


def test_detect_grid_button_draws_the_fit_over_the_raw_photo(
    app: OperatorApp, photo_board: Board
) -> None:
    from tests.app.conftest import H_TEST

    app.request_photo_upload("top.png", photo_board.image_path().read_bytes(), None)  # type: ignore[union-attr]
    app.wait_idle()
    assert app.state.mode == "calibrate" and node(app, "/board/calib/fit_holes") is None
    assert not app.calibration.detect.disabled
    app.enqueue(st.DetectGrid())
    app.wait_idle()
    assert app.state.calib_fit is not None and app.state.calib_fit.source == "grid"
    assert "Grid detected" in app.calibration.info.content
    assert not app.calibration.apply.disabled
    # The dots sit where the photo's holes are: the fit's hole (1, 1) maps through the
    # raw photo's geometry onto the true pixel of that hole.
    handle = node(app, "/board/calib/fit_holes")
    assert handle is not None
    T = app.scene.T_board_from_raw_photo
    assert T is not None
    uv = H_TEST @ (0.0, 0.0, 1.0)
    xy = T @ (uv[0] / uv[2], uv[1] / uv[2], 1.0)
    pts = np.asarray(handle.points)  # type: ignore[attr-defined]
    assert np.linalg.norm(pts[0, :2] - xy[:2] / xy[2]) < 0.001


def test_each_arms_reach_is_outlined_where_the_planner_reaches(app: OperatorApp) -> None:
    from craft_ui.app.reach import SAMPLE_M
    from craft_ui.board import Z0_M
    from craft_ui.planner._steps import Reach

    b = app.state.board
    reach = Reach(b)
    for arm in ("left", "right"):
        handle = node(app, f"/board/reach/{arm}")
        assert handle is not None, arm
        segs = np.asarray(handle.points)[:, :, :2]  # type: ignore[attr-defined]
        poly = segs[:, 0, :].astype(np.float32).reshape(-1, 1, 2)
        inside = outside = 0
        for x, y in b.grid.holes_xy()[::7]:
            d = cv2.pointPolygonTest(poly, (float(x), float(y)), True)
            if abs(d) < 2 * SAMPLE_M:
                continue  # on the outline itself: sampled, not exact
            assert (d > 0) == reach.arm_contains(arm, float(x), float(y), Z0_M), (arm, x, y)
            inside += d > 0
            outside += d < 0
        assert inside > 0 and outside > 0, (arm, inside, outside)
