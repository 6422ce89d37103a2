"""GUI responsiveness: ``python -m craft_ui.bench.gui_speed``.

Serves the operator GUI for a board with about ten fixtures (default ``tier4_long``) and
drives it from Debian's headless Chromium (Playwright), timing what an operator waits for:

* page ready: ``goto`` until the board plate is in the browser's 3D scene (target < 3 s);
* click to fixture drawn: a canvas click on a free hole until the new fixture's node
  exists in the browser (target < 150 ms);
* route edit to preview: a keystroke that makes the route valid until the route is drawn
  in the browser (target < 100 ms);
* plan to preview: a press of Plan until the waypoints are drawn (target < 300 ms);
* STOP click / Escape to STOP registered: while the timeline plays at 10 steps per second
  (the preview arm and the current step redrawn ten times a second), a click on the STOP
  button, or the Escape key, until the server has called STOP (target < 250 ms); and the
  click again while a long request (2 s) also holds the GUI loop up, which STOP must not
  wait for.

Each figure is the median of several runs; the same steps are also timed in-process
(intent queued → state applied and scene sent), which excludes the browser. Software
WebGL (no GPU) makes the browser figures pessimistic; a bare viser page timed the same
way gives the floor that no GUI logic can beat on the machine at hand.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

TARGETS_S = {
    "page ready": 3.0,
    "click to fixture drawn": 0.150,
    "route edit to preview": 0.100,
    "plan to preview": 0.300,
    "STOP click to STOP": 0.250,
    "Escape to STOP": 0.250,
    "STOP click, loop held": 0.250,
}


def _median_ms(xs: list[float]) -> str:
    return f"{statistics.median(xs) * 1000:8.1f} ms  (min {min(xs) * 1000:.1f}, max {max(xs) * 1000:.1f}, n={len(xs)})"


def _free_holes(board: Any, n: int) -> list[tuple[int, int]]:
    """Holes at least two pitches from every fixture, spread over the board."""
    taken = [f.hole for f in board.fixtures]
    out: list[tuple[int, int]] = []
    for j in range(4, board.grid.ny - 2, 5):
        for i in range(4, board.grid.nx - 2, 6):
            if all(abs(i - a) > 2 or abs(j - b) > 2 for a, b in taken + out):
                out.append((i, j))
    return out[:n]


def _in_process(app: Any, runs: int) -> dict[str, list[float]]:
    from craft_ui.app import state as st

    out: dict[str, list[float]] = {
        "click to fixture drawn": [],
        "route edit to preview": [],
        "plan to preview": [],
    }
    base_route = app.state.route_text
    board = app.state.board
    for hole in _free_holes(board, runs):
        x, y = board.grid.xy_of_hole(hole)
        target = board.placement.robot_from_board((x, y, 0.0))
        t0 = time.perf_counter()
        app.enqueue(app.click_intent(target + np.array([0.0, 0.0, 0.6]), (0.0, 0.0, -1.0)))
        app.wait_idle()
        out["click to fixture drawn"].append(time.perf_counter() - t0)
    for _ in range(runs):
        app.enqueue(st.SetRouteText(base_route + ","))
        app.wait_idle()
        t0 = time.perf_counter()
        app.enqueue(st.SetRouteText(base_route))
        app.wait_idle()
        out["route edit to preview"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        app.enqueue(st.RequestPlan())
        app.wait_idle()
        out["plan to preview"].append(time.perf_counter() - t0)
    app.enqueue(st.Undo())
    return out


def _new_client(app: Any, before: set[int], timeout_s: float = 10.0) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for cid, c in app.server.get_clients().items():
            if cid not in before:
                return c
        time.sleep(0.02)
    raise RuntimeError("the browser did not connect")


def _browser(app: Any, panel: Any, runs: int, page_loads: int) -> dict[str, list[float]]:
    from craft_ui.app import testing as bt

    out: dict[str, list[float]] = {k: [] for k in TARGETS_S}
    port = app.server.get_port()
    with bt.browser() as browser:
        for _ in range(page_loads):
            pg = bt.OfflinePage(browser, port)
            out["page ready"].append(pg.open())
            pg.close()
        before = set(app.server.get_clients())
        pg = bt.OfflinePage(browser, port)
        pg.open()
        page = pg.page
        client = _new_client(app, before)
        board = app.state.board
        centre = board.placement.robot_from_board((*(np.array(board.grid.size_m) / 2.0), 0.0))
        bt.set_top_view(client, centre, 0.8)
        time.sleep(1.0)
        box = page.locator("canvas").first.bounding_box()
        vp = {"width": int(box["width"]), "height": int(box["height"])}
        for hole in _free_holes(board, runs):
            fid = app.state.board.fixtures.next_id()
            x, y = board.grid.xy_of_hole(hole)
            u, v = bt.project_to_screen(
                client.camera, board.placement.robot_from_board((x, y, 0.0)), vp
            )
            t0 = time.perf_counter()
            page.mouse.click(box["x"] + u, box["y"] + v)
            bt.wait_node(page, f"/board/fixtures/f{fid}")
            out["click to fixture drawn"].append(time.perf_counter() - t0)
            time.sleep(0.2)
        page.get_by_role("tab", name="Route & plan").click()
        field = bt.gui_input(page, "Route")
        route = app.state.route_text
        for _ in range(runs):
            # A trailing comma makes the route invalid (nothing drawn); deleting it is the
            # keystroke timed.
            field.fill(route + ",")
            bt.wait_node(page, "/board/route/flat", present=False)
            t0 = time.perf_counter()
            field.press("Backspace")
            bt.wait_node(page, "/board/route/flat")
            out["route edit to preview"].append(time.perf_counter() - t0)
            plan_button = page.get_by_role("button", name="Plan", exact=True)
            plan_button.wait_for()
            time.sleep(0.2)
            t0 = time.perf_counter()
            plan_button.click()
            bt.wait_node(page, "/board/plan/right/path")
            out["plan to preview"].append(time.perf_counter() - t0)
            time.sleep(0.2)
        _stop_under_load(app, panel, page, out, runs)
        pg.close()
    return out


def _stop_under_load(
    app: Any, panel: Any, page: Any, out: dict[str, list[float]], runs: int
) -> None:
    """STOP latency while the scene is busy: the plan's timeline plays at 10 steps/s."""
    from craft_ui.app import state as st

    stamps: list[float] = []
    panel.session.subscribe_log(
        lambda line: stamps.append(time.perf_counter()) if line.text.startswith("STOP") else None
    )
    app.plan.rate.value = 10.0
    page.get_by_role("tab", name="Execution").click()
    stop_button = page.get_by_role("button", name="STOP (Esc)")
    stop_button.wait_for()
    # A plain mouse click where the button is (Playwright's own click would first wait
    # for the page's animation frames to check the button is still, timing those too).
    box = stop_button.bounding_box()
    assert box is not None
    x, y = box["x"] + box["width"] / 2.0, box["y"] + box["height"] / 2.0
    for name in ("STOP click to STOP", "Escape to STOP", "STOP click, loop held"):
        for _ in range(runs):
            app.enqueue(st.SetPlaying(True))
            time.sleep(1.0)  # the timeline is playing: the scene changes every 100 ms
            if name.endswith("loop held"):
                held = threading.Event()

                def hold(held: threading.Event = held) -> None:
                    held.set()
                    time.sleep(2.0)  # a slow request (a plan, a trace) on the loop

                app.call_in_loop(hold)
                held.wait(10.0)
            n = len(stamps)
            t0 = time.perf_counter()
            if name.startswith("Escape"):
                page.keyboard.press("Escape")
            else:
                page.mouse.click(x, y)
            deadline = time.monotonic() + 15.0
            while len(stamps) == n and time.monotonic() < deadline:
                time.sleep(0.002)
            if len(stamps) > n:
                out[name].append(stamps[n] - t0)
            app.enqueue(st.SetPlaying(False))
            app.wait_idle()
            time.sleep(0.3)


def _viser_floor(runs: int) -> dict[str, list[float]]:
    """The same click timed on a bare viser page that adds one sphere per click: what the
    browser, the machine and viser cost before the GUI does anything."""
    import viser

    from craft_ui.app import testing as bt

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    server.scene.configure_environment_map(None)
    server.scene.configure_default_lights(True, cast_shadow=False)
    server.scene.add_box("/board/plate", dimensions=(0.4, 0.5, 0.001), color=(200, 200, 200))
    count = [0]

    def on_click(_event: Any) -> None:
        count[0] += 1
        server.scene.add_icosphere(
            f"/probe{count[0]}", radius=0.01, position=(0.0, 0.0, 0.01 * count[0])
        )

    server.scene.on_click()(on_click)
    out: list[float] = []
    try:
        with bt.browser() as browser:
            pg = bt.OfflinePage(browser, server.get_port())
            pg.open()
            time.sleep(1.0)
            for k in range(runs):
                t0 = time.perf_counter()
                pg.page.mouse.click(400, 400)
                bt.wait_node(pg.page, f"/probe{k + 1}")
                out.append(time.perf_counter() - t0)
                time.sleep(0.2)
            pg.close()
    finally:
        server.stop()
    return {"click to fixture drawn": out}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m craft_ui.bench.gui_speed", description=(__doc__ or "").split("\n\n")[0]
    )
    parser.add_argument(
        "board", nargs="?", default="tier4_long", help="board (default: tier4_long, 11 fixtures)"
    )
    parser.add_argument("--runs", type=int, default=5, help="repeats of each interaction")
    parser.add_argument("--page-loads", type=int, default=3)
    parser.add_argument("--no-browser", action="store_true", help="only the in-process figures")
    args = parser.parse_args(argv)

    from craft_ui.app import testing as bt
    from craft_ui.app.cli import build_app
    from craft_ui.app.execution import ExecutionPanel, install_execution
    from craft_ui.errors import CraftError

    state = Path(tempfile.mkdtemp(prefix="craft_ui_gui_speed_"))
    panels: list[ExecutionPanel] = []

    def ext(a: Any) -> None:
        # The execution panel without a backend: STOP is registered all the same.
        panels.append(install_execution(a, backend_kind="none", factories={}))

    try:
        app = build_app(args.board, port=0, autosave_root=state, extensions=(ext,))
    except CraftError as err:
        sys.stderr.write(f"gui_speed: error: {err}\n")
        return 2
    try:
        n_fix = len(app.state.board.fixtures)
        print(f"board {app.state.board.name}: {n_fix} fixtures, route {app.state.route_text}")
        rows: list[tuple[str, Callable[[], dict[str, list[float]]]]] = [
            (
                "in-process (intent -> state applied and scene sent)",
                lambda: _in_process(app, args.runs),
            ),
        ]
        if not args.no_browser:
            if bt.chromium_path() is None:
                print("browser: skipped (no /usr/bin/chromium)")
            else:
                rows.append(
                    (
                        "headless Chromium, software WebGL (input -> drawn in the page)",
                        lambda: _browser(app, panels[0], args.runs, args.page_loads),
                    )
                )
                rows.append(
                    (
                        "reference: bare viser page, click -> one sphere drawn (no GUI logic)",
                        lambda: _viser_floor(args.runs),
                    )
                )
        print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
        for title, fn in rows:
            figures = fn()
            print(title)
            for name, xs in figures.items():
                if not xs:
                    continue
                target = TARGETS_S[name]
                verdict = "ok" if statistics.median(xs) < target else "OVER TARGET"
                label = "click to node drawn" if title.startswith("reference") else name
                print(
                    f"  {label:24s} {_median_ms(xs)}   target < {target * 1000:.0f} ms: {verdict}"
                )
    finally:
        for p in panels:
            p.close()
        app.close()
        app.server.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
