"""The GUI in a real headless Chromium (Debian's /usr/bin/chromium through Playwright):
the page loads offline, a click on the photo places a fixture on the hole, a typed route
shows its score, Plan draws the waypoints and the timeline moves, a second browser
watches. Screenshots go to test-artifacts/."""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from craft_ui.app import testing as bt
from craft_ui.app.app import OperatorApp
from craft_ui.app.cli import build_app
from craft_ui.app.page_script import BANNER_ID
from craft_ui.board import Board
from tests.app.browser import ARTIFACTS, BROWSER_MARKS

pytestmark = BROWSER_MARKS


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with bt.browser() as b:
        yield b


@pytest.fixture
def app(photo_board: Board, tmp_path: Path) -> Iterator[OperatorApp]:
    assert photo_board.source_dir is not None
    a = build_app(
        str(photo_board.source_dir / "board.json"), port=0, autosave_root=tmp_path / "state"
    )
    yield a
    a.close()
    a.server.stop()


@pytest.fixture
def page(app: OperatorApp, browser: Any) -> Iterator[bt.OfflinePage]:
    p = bt.OfflinePage(browser, app.server.get_port())
    p.open()
    yield p
    p.close()  # before the server stops, or stopping waits on keep-alive sockets


def shot(page: Any, name: str) -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / name))


def only_client(app: OperatorApp, known: set[int] | None = None) -> Any:
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        clients = [
            c for cid, c in app.server.get_clients().items() if not known or cid not in known
        ]
        if clients:
            return clients[0]
        time.sleep(0.05)
    raise AssertionError("the browser never connected")


def click_hole(app: OperatorApp, page: Any, client: Any, hole: tuple[int, int]) -> None:
    b = app.state.board
    x, y = b.grid.xy_of_hole(hole)
    box = page.locator("canvas").first.bounding_box()
    u, v = bt.project_to_screen(
        client.camera,
        b.placement.robot_from_board((x, y, 0.0)),
        {"width": int(box["width"]), "height": int(box["height"])},
    )
    page.mouse.click(box["x"] + u, box["y"] + v)


def top_view(app: OperatorApp, client: Any, height_m: float = 0.8) -> None:
    b = app.state.board
    c = b.placement.robot_from_board((*(np.array(b.grid.size_m) / 2.0), 0.0))
    bt.set_top_view(client, c, height_m)
    time.sleep(0.5)


def test_page_offline_click_on_photo_places_fixture_on_hole(
    app: OperatorApp, page: bt.OfflinePage
) -> None:
    client = only_client(app)
    top_view(app, client)
    click_hole(app, page.page, client, (5, 7))
    bt.wait_node(page.page, "/board/fixtures/f4")
    f = app.state.board.fixtures.by_id(4)
    assert f.hole == (5, 7)
    # The table in the panel lists it.
    page.page.get_by_text("Fixtures", exact=True).click()
    page.page.get_by_text("(5, 7)").first.wait_for()
    shot(page.page, "gui_click_fixture.png")
    # Zoomed on F1: the photo's red marker of F1 lies under the drawn peg.
    xy = app.state.board.xy_of(1)
    bt.set_top_view(client, app.state.board.placement.robot_from_board((xy[0], xy[1], 0.0)), 0.15)
    time.sleep(0.8)
    shot(page.page, "gui_photo_alignment_F1.png")
    # Ctrl+Z takes the new fixture away again.
    page.page.mouse.move(200, 700)
    page.page.keyboard.press("Control+z")
    bt.wait_node(page.page, "/board/fixtures/f4", present=False)
    assert 4 not in app.state.board.fixtures
    assert page.external_requests == []


def test_route_typed_shows_score_plan_and_timeline(app: OperatorApp, page: bt.OfflinePage) -> None:
    p = page.page
    p.get_by_role("tab", name="Route & plan").click()
    field = bt.gui_input(p, "Route")
    field.fill("0, 1, +2")
    field.press("Enter")
    p.get_by_text("needs a sign", exact=False).first.wait_for(timeout=10_000)
    field.fill("0, -1, +2, 3")
    field.press("Enter")
    p.get_by_text("route is valid", exact=False).wait_for(timeout=10_000)
    p.get_by_text("tier 2", exact=False).first.wait_for()
    p.get_by_role("button", name="Plan").click()
    bt.wait_node(p, "/board/plan/right/path")
    bt.wait_node(p, "/board/plan_current")
    assert app.state.plan is not None
    p.get_by_role("button", name="Step forward ▶").click()
    p.get_by_text("Step 1 of 0–", exact=False).wait_for(timeout=10_000)
    assert app.state.step_index == 1
    client = only_client(app)
    time.sleep(0.5)
    camera_before = np.array(client.camera.position)
    slider = p.get_by_role("slider").first
    slider.focus()
    for _ in range(3):
        slider.press("ArrowRight")
    p.get_by_text("Step 4 of 0–", exact=False).wait_for(timeout=10_000)
    assert app.state.step_index == 4
    # The keys moved the timeline only, not the 3D camera.
    time.sleep(0.8)
    moved_m = float(np.linalg.norm(np.array(client.camera.position) - camera_before))
    assert moved_m < 1e-3, f"the camera moved {moved_m:.3f} m"
    # The slider, the 3D label and the panel give the one step number.
    assert slider.get_attribute("aria-valuenow") == "4"
    p.get_by_text("Step 4 of 0–", exact=False).wait_for()
    shot(p, "gui_plan_timeline.png")


def test_second_browser_watches_and_is_refused(
    app: OperatorApp, page: bt.OfflinePage, browser: Any
) -> None:
    first = only_client(app)
    top_view(app, first)
    click_hole(app, page.page, first, (6, 12))
    bt.wait_node(page.page, "/board/fixtures/f4")
    second_page = bt.OfflinePage(browser, app.server.get_port())
    try:
        second_page.open()
        # The late joiner sees the same board, with the fixture the first one placed.
        bt.wait_node(second_page.page, "/board/fixtures/f4")
        second = only_client(app, known={first.client_id})
        top_view(app, second)
        click_hole(app, second_page.page, second, (20, 30))
        second_page.page.get_by_text("You are watching").wait_for(timeout=10_000)
        assert app.state.board.fixtures.at_hole((20, 30)) is None
        # The watcher sees it is read-only and cannot release what it does not hold.
        second_page.page.get_by_text("watching (read-only)", exact=False).wait_for()
        release = second_page.page.get_by_role("button", name="Release control")
        assert release.is_disabled()
        page.page.get_by_text("you hold control", exact=False).wait_for()
        assert page.page.get_by_role("button", name="Release control").is_enabled()
        # The watcher's shared widgets show disabled; its camera buttons and the tabs do not.
        w = second_page.page
        w.wait_for_function("() => document.body.dataset.craftUiWatching === '1'")
        w.get_by_role("tab", name="Route & plan").click()
        assert bt.gui_input(w, "Route").is_disabled()
        assert w.get_by_role("button", name="Plan", exact=True).is_disabled()
        timeline = w.locator(".mantine-Slider-root").first
        assert timeline.get_attribute("data-craft-ui-read-only") == "1"
        assert timeline.evaluate("(e) => getComputedStyle(e).pointerEvents") == "none"
        shot(w, "gui_second_browser_read_only.png")
        w.get_by_role("tab", name="Control").click()
        assert w.get_by_role("button", name="Top view").is_enabled()
        assert w.get_by_role("button", name="Take control").is_enabled()
        # The holder's are not.
        h = page.page
        assert h.evaluate("() => document.body.dataset.craftUiWatching") == "0"
        h.get_by_role("tab", name="Route & plan").click()
        assert bt.gui_input(h, "Route").is_enabled()
        shot(second_page.page, "gui_second_browser_refused.png")
        # Taking control turns it round: the old holder now watches, read-only.
        w.get_by_role("button", name="Take control").click()
        h.wait_for_function("() => document.body.dataset.craftUiWatching === '1'")
        w.wait_for_function("() => document.body.dataset.craftUiWatching === '0'")
        w.get_by_role("tab", name="Route & plan").click()
        w.wait_for_function(
            "() => !document.querySelector('[data-craft-ui-read-only]')", timeout=5_000
        )
        assert bt.gui_input(w, "Route").is_enabled()
        assert bt.gui_input(h, "Route").is_disabled()
    finally:
        second_page.close()


def test_photo_upload_switches_to_calibration_and_click_marks_pixel(
    browser: Any, photo_board: Board, tmp_path: Path
) -> None:
    img = photo_board.image_path()
    assert img is not None
    app = build_app("demo_tier2", port=0, autosave_root=tmp_path / "state2")  # no photo yet
    page = bt.OfflinePage(browser, app.server.get_port())
    try:
        page.open()
        p = page.page
        # The upload button's hidden file input; viser's on_upload gets the bytes.
        p.locator("input[type='file'][accept='image/*']").set_input_files(str(img))
        bt.wait_node(p, "/board/raw_photo")
        assert app.state.mode == "calibrate" and app.state.board.camera is None
        p.get_by_text("Calibrating:", exact=False).wait_for(timeout=10_000)
        client = only_client(app)
        top_view(app, client)
        T = app.scene.T_board_from_raw_photo
        assert T is not None
        q = T @ (450.0, 350.0, 1.0)
        b = app.state.board
        box = p.locator("canvas").first.bounding_box()
        u, v = bt.project_to_screen(
            client.camera,
            b.placement.robot_from_board((q[0] / q[2], q[1] / q[2], 0.0)),
            {"width": int(box["width"]), "height": int(box["height"])},
        )
        p.mouse.click(box["x"] + u, box["y"] + v)
        bt.wait_node(p, "/board/calib/p0")
        uv = app.state.calib_pending_uv
        # A click lands within a couple of photo pixels of where it was aimed.
        assert uv is not None and abs(uv[0] - 450.0) < 3.0 and abs(uv[1] - 350.0) < 3.0
        shot(p, "gui_calibration_click.png")
    finally:
        page.close()
        app.close()
        app.server.stop()


def test_drag_a_fixture_to_another_hole(app: OperatorApp, page: bt.OfflinePage) -> None:
    client = only_client(app)
    top_view(app, client)
    b = app.state.board
    p = page.page
    box = p.locator("canvas").first.bounding_box()
    vp = {"width": int(box["width"]), "height": int(box["height"])}
    f1 = b.fixtures.by_id(1)
    g = b.fixture_geometry[f1.type]
    x0, y0 = b.grid.xy_of_hole(f1.hole)
    # Grab the peg's top, drop it three holes further along +x.
    u0, v0 = bt.project_to_screen(
        client.camera, b.placement.robot_from_board((x0, y0, g.height_m)), vp
    )
    target = (f1.hole[0] + 3, f1.hole[1])
    x1, y1 = b.grid.xy_of_hole(target)
    u1, v1 = bt.project_to_screen(
        client.camera, b.placement.robot_from_board((x1, y1, g.height_m)), vp
    )
    p.mouse.move(box["x"] + u0, box["y"] + v0)
    p.mouse.down()
    for k in range(1, 11):
        p.mouse.move(box["x"] + u0 + (u1 - u0) * k / 10, box["y"] + v0 + (v1 - v0) * k / 10)
        time.sleep(0.05)
    time.sleep(0.3)
    p.mouse.up()
    deadline = time.monotonic() + 10
    while app.state.board.fixtures.by_id(1).hole == f1.hole and time.monotonic() < deadline:
        time.sleep(0.05)
    # The drop lands on the hole under the pointer's ray.
    got = app.state.board.fixtures.by_id(1).hole
    assert got == target, (got, target)
    assert app.state.drag is None


def test_route_typed_at_30_ms_per_key_loses_nothing(app: OperatorApp, page: bt.OfflinePage) -> None:
    p = page.page
    p.get_by_role("tab", name="Route & plan").click()
    field = bt.gui_input(p, "Route")
    field.fill("")
    time.sleep(0.5)
    typed = "0, -1, +2, -1, 3"
    field.press_sequentially(typed, delay=30)
    time.sleep(1.5)  # every echo the server would send has arrived
    assert field.input_value() == typed
    app.wait_idle()
    assert app.state.route_text == typed


def test_lost_connection_shows_a_banner(browser: Any, photo_board: Board, tmp_path: Path) -> None:
    assert photo_board.source_dir is not None
    app = build_app(
        str(photo_board.source_dir / "board.json"), port=0, autosave_root=tmp_path / "s"
    )
    page = bt.OfflinePage(browser, app.server.get_port())
    try:
        page.open()
        p = page.page
        banner = p.locator(f"#{BANNER_ID}")
        banner.wait_for(state="attached", timeout=10_000)
        assert not banner.is_visible()
        app.close()
        app.server.stop()
        banner.wait_for(state="visible", timeout=15_000)
        assert "lost" in banner.inner_text()
        shot(p, "gui_connection_lost.png")
    finally:
        page.close()


def test_without_the_token_a_browser_watches_and_is_told_why(
    browser: Any, photo_board: Board, tmp_path: Path
) -> None:
    assert photo_board.source_dir is not None
    app = build_app(
        str(photo_board.source_dir / "board.json"),
        port=0,
        autosave_root=tmp_path / "s",
        access_token="s3cret-token",
    )
    stranger = bt.OfflinePage(browser, app.server.get_port())
    holder = bt.OfflinePage(browser, app.server.get_port())
    try:
        stranger.open()
        first = only_client(app)
        p = stranger.page
        p.get_by_role("tab", name="Control").click()
        p.get_by_role("button", name="Take control").click()
        p.get_by_text("access token", exact=False).first.wait_for(timeout=10_000)
        app.wait_idle()
        assert app.state.controller is None
        shot(p, "gui_token_refused.png")
        holder.open(query="?token=s3cret-token")
        second = only_client(app, known={first.client_id})
        deadline = time.monotonic() + 10
        while second.client_id not in app.state.trusted and time.monotonic() < deadline:
            time.sleep(0.05)
        assert app.state.trusted == frozenset({second.client_id})
        holder.page.get_by_role("tab", name="Control").click()
        holder.page.get_by_role("button", name="Take control").click()
        while app.state.controller is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert app.state.controller == second.client_id
    finally:
        stranger.close()
        holder.close()
        app.close()
        app.server.stop()


ARM_OPACITY_JS = """(name) => {
  const o = window.__viserMutable.nodeRefFromName[name];
  let op = null;
  o.traverse((c) => { if (c.material && op === null) op = c.material.opacity; });
  return op;
}"""


def test_top_view_button_fades_the_arms_links_and_reset_camera_brings_them_back(
    app: OperatorApp, page: bt.OfflinePage
) -> None:
    from craft_ui.app.page_script import FADED_ARM_OPACITY
    from craft_ui.app.panel_view import initial_camera, top_camera

    p = page.page
    assert app.scene._robot is not None, "the YuMi model is not drawn"  # pyright: ignore[reportPrivateUsage]
    meshes = [m.body for m in app.scene._robot.meshes]  # pyright: ignore[reportPrivateUsage]
    link = f"/robot/yumi_link_3_r/m{meshes.index('yumi_link_3_r')}"
    gripper = f"/robot/yumi_gripper_r/m{meshes.index('yumi_gripper_r')}"
    bt.wait_node(p, link)
    # Both arms' reach is drawn on the board.
    bt.wait_node(p, "/board/reach/left")
    bt.wait_node(p, "/board/reach/right")
    p.wait_for_function("() => document.body.dataset.craftUiArms === 'solid'", timeout=10_000)
    assert p.evaluate(ARM_OPACITY_JS, link) == 1.0
    client = only_client(app)
    p.get_by_role("tab", name="Control").click()
    p.get_by_role("button", name="Top view").click()
    p.wait_for_function("() => document.body.dataset.craftUiArms === 'faded'", timeout=10_000)
    # The button put this browser's camera straight above the board.
    position, look_at = top_camera(app.state.board)
    deadline = time.monotonic() + 10
    while np.linalg.norm(np.array(client.camera.position) - position) > 0.01:
        assert time.monotonic() < deadline, client.camera.position
        time.sleep(0.05)
    assert np.linalg.norm(np.array(client.camera.look_at) - look_at) < 0.01
    assert p.evaluate(ARM_OPACITY_JS, link) == pytest.approx(FADED_ARM_OPACITY)
    assert p.evaluate(ARM_OPACITY_JS, gripper) == 1.0
    shot(p, "gui_top_view_arms_faded.png")
    # Reset camera: back to the opening view (from the side), the arms solid again.
    p.get_by_role("button", name="Reset camera").click()
    p.wait_for_function("() => document.body.dataset.craftUiArms === 'solid'", timeout=10_000)
    position, _ = initial_camera(app.state.board)
    while np.linalg.norm(np.array(client.camera.position) - position) > 0.01:
        assert time.monotonic() < deadline + 10, client.camera.position
        time.sleep(0.05)
    assert p.evaluate(ARM_OPACITY_JS, link) == 1.0


def test_detect_grid_in_the_browser_shows_the_fit_and_apply_calibrates(
    browser: Any, photo_board: Board, tmp_path: Path
) -> None:
    img = photo_board.image_path()
    assert img is not None
    app = build_app("demo_tier2", port=0, autosave_root=tmp_path / "state3")
    page = bt.OfflinePage(browser, app.server.get_port())
    try:
        page.open()
        p = page.page
        p.locator("input[type='file'][accept='image/*']").set_input_files(str(img))
        bt.wait_node(p, "/board/raw_photo")
        # The folder opens on a click on its title.
        p.locator("div.mantine-Paper-root").filter(
            has_text=re.compile(r"^Photo calibration$")
        ).click()
        p.get_by_role("button", name="Detect grid").click()
        bt.wait_node(p, "/board/calib/fit_holes")
        p.get_by_text("Grid detected", exact=False).wait_for(timeout=10_000)
        client = only_client(app)
        xy = app.state.board.grid.xy_of_hole((3, 3))
        bt.set_top_view(
            client, app.state.board.placement.robot_from_board((xy[0], xy[1], 0.0)), 0.12
        )
        time.sleep(0.8)
        shot(p, "gui_detect_grid.png")
        p.get_by_role("button", name="Apply calibration").click()
        bt.wait_node(p, "/board/plate")
        app.wait_idle()
        cam = app.state.board.camera
        assert cam is not None and app.state.mode == "annotate"
        assert cam.reprojection_error_px is not None and cam.reprojection_error_px < 0.5
    finally:
        page.close()
        app.close()
        app.server.stop()
