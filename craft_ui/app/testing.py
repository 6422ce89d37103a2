"""Driving the GUI from a real browser (Playwright + Debian's Chromium), shared by the
browser tests and the responsiveness benchmark. Playwright is imported lazily: the GUI
itself does not need it.
"""

from __future__ import annotations

import contextlib
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
VIEWPORT = {"width": 1280, "height": 800}


def chromium_path() -> str | None:
    """Debian's Chromium, if installed."""
    if Path(CHROMIUM).is_file():
        return CHROMIUM
    return shutil.which("chromium")


@contextlib.contextmanager
def browser() -> Iterator[Any]:
    """A headless Chromium (Playwright ``Browser``)."""
    from playwright.sync_api import sync_playwright

    exe = chromium_path()
    if exe is None:
        raise RuntimeError("no Chromium at /usr/bin/chromium (apt-get install chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


class OfflinePage:
    """A page on the GUI that refuses every request leaving 127.0.0.1, and records them."""

    def __init__(self, browser_: Any, port: int) -> None:
        self.context = browser_.new_context(viewport=VIEWPORT)
        self.page = self.context.new_page()
        self.external_requests: list[str] = []
        self.port = port

        def route(r: Any) -> None:
            url = r.request.url
            if url.startswith(("http://127.0.0.1", "ws://127.0.0.1", "data:", "blob:")):
                r.continue_()
            else:
                self.external_requests.append(url)
                r.abort()

        self.page.route("**/*", route)

    def open(self, timeout_ms: int = 60_000, query: str = "") -> float:
        """Load the page (``query``: e.g. ``?token=…``); returns seconds until the board
        plate is in the 3D scene."""
        t0 = time.perf_counter()
        self.page.goto(f"http://127.0.0.1:{self.port}/{query}")
        self.page.wait_for_function(
            "() => !document.body.innerText.includes('Connecting...')", timeout=timeout_ms
        )
        wait_node(self.page, "/board/plate", timeout_ms=timeout_ms)
        return time.perf_counter() - t0

    def close(self) -> None:
        self.context.close()


def wait_node(page: Any, name: str, *, timeout_ms: int = 20_000, present: bool = True) -> None:
    """Wait until a scene node exists (or is gone) in the browser's three.js graph."""
    js = "(n) => !!window.__viserMutable?.nodeRefFromName?.[n]"
    if not present:
        js = "(n) => !window.__viserMutable?.nodeRefFromName?.[n]"
    page.wait_for_function(js, arg=name, timeout=timeout_ms, polling=5)


def gui_input(page: Any, label: str) -> Any:
    """The input element of a labelled viser GUI control."""
    return (
        page.get_by_text(label, exact=True)
        .locator("xpath=ancestor::div[contains(@class, 'Flex-root')][1]")
        .locator("input")
        .first
    )


def project_to_screen(
    camera: Any, xyz_world: npt.ArrayLike, viewport: dict[str, int] = VIEWPORT
) -> tuple[float, float]:
    """Canvas pixel of a world point for a viser client camera (OpenCV convention: +z
    forward, +y down; ``fov`` vertical)."""
    from viser import transforms as tf

    R = tf.SO3(np.asarray(camera.wxyz)).as_matrix()
    p = R.T @ (np.asarray(xyz_world, dtype=float) - np.asarray(camera.position))
    w, h = viewport["width"], viewport["height"]
    f = (h / 2.0) / np.tan(camera.fov / 2.0)
    return (float(w / 2.0 + f * p[0] / p[2]), float(h / 2.0 + f * p[1] / p[2]))


def set_top_view(client: Any, centre_world: npt.ArrayLike, height_m: float = 0.75) -> None:
    """Point a client's camera straight down at a point (for clicks at known pixels)."""
    c = np.asarray(centre_world, dtype=float)
    client.camera.up_direction = (1.0, 0.0, 0.0)
    client.camera.position = tuple(c + np.array([0.0, 0.0, height_m]))
    client.camera.look_at = tuple(c)


def canvas_box(page: Any) -> tuple[float, float]:
    """Offset (x, y) of the 3D canvas in the page (the GUI panel may sit beside it)."""
    box = page.locator("canvas").first.bounding_box()
    return (box["x"], box["y"]) if box else (0.0, 0.0)
