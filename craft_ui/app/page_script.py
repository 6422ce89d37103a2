"""What the GUI adds to viser's page in the browser: a few behaviours viser's client does
not have, sent once as a script that every browser (late joiners too) runs.

* STOP is sent the moment its button is pressed (pointer down), straight on the socket:
  viser sends a button on release, through a sender shared by the panel's widgets that
  holds a message up to 50 ms and keeps only the newest (another widget's message right
  after could replace STOP). The click that follows is then swallowed, so STOP is sent once.
* Escape is STOP in a text or number field too: viser's hotkeys (Mantine's) ignore keys
  typed into an input, so there the key is passed on to the page as well.
* Arrow keys on a slider (the timeline) move the slider only: viser's camera controls
  listen on the document and would also orbit the 3D view.
* A loud banner across the page while the connection to the server is lost (viser shows
  only a small icon), gone again once it is back.
* Looking down at the board (a top view: within :data:`TOP_VIEW_DEG` of straight down),
  this browser draws the arms' links faint and the grippers solid, so the posed preview
  arm no longer hides the board and the grippers still show where they grasp. Each
  browser has its own camera, so this is the browser's business, not the shared scene's.
* A browser that watches (another holds control, or it has not given the access token)
  sees the shared panels' widgets disabled: they are one set for every browser, so the
  server tells each browser whether it watches (:func:`set_read_only`) and the page
  disables them there. STOP, the camera buttons, the tabs and the browser's own bar
  (Take / Release control, the token field) stay as the server has them.
* ``?token=…`` in the page's address fills the per-browser "Access token" field, so a
  link printed by ``craft-ui serve --token`` lets its holder take control.
"""

from __future__ import annotations

import json
from typing import Any

import viser
from viser import _messages

BANNER_ID = "craft-ui-connection-lost"
"""The element id of the lost-connection banner (tests look for it)."""

TOKEN_LABEL = "Access token"
"""The label of the per-browser field the token goes into."""

TOP_VIEW_DEG = 30.0
"""A camera within this angle of looking straight down at the board is a top view."""

ALWAYS_USABLE = ("Reset camera", "Top view", "Take control", "Release control", TOKEN_LABEL)
"""Widgets a watcher keeps: its own camera, its own bar (the server enables Take / Release
for it), the token field. Any button whose label starts with STOP stays usable too (STOP
works from every browser)."""

FADED_ARM_OPACITY = 0.15
"""How opaque the arms' links are drawn in a top view (the grippers stay solid)."""

PAGE_SCRIPT = r"""
(() => {
  if (window.__craftUiPage) return;  // run once per page, even after a reconnect
  window.__craftUiPage = true;
  const ARROWS = new Set(["ArrowLeft", "ArrowRight", "ArrowUp", "ArrowDown"]);
  // React handles the key on #root first; stopping it there keeps it from the
  // document, where the camera controls listen.
  const root = document.getElementById("root") || document.body;
  root.addEventListener("keydown", (ev) => {
    const t = ev.target;
    if (ARROWS.has(ev.code) && t && t.closest && t.closest('[role="slider"]')) {
      ev.stopPropagation();
    }
  });
  const stopButton = (t) => {
    const b = t && t.closest && t.closest("button.mantine-Button-root");
    return b && !b.disabled && b.textContent.trim().startsWith("STOP") ? b : null;
  };
  let stopSentFor = null;
  document.addEventListener("pointerdown", (ev) => {
    const b = ev.button === 0 ? stopButton(ev.target) : null;
    const m = window.__viserMutable;
    if (!b || !m || !m.sendMessage || !b.id) return;
    m.sendMessage({ type: "GuiUpdateMessage", uuid: b.id, updates: { value: true } });
    stopSentFor = b;
  }, true);
  // Capture on the document runs before React's listeners on #root.
  document.addEventListener("click", (ev) => {
    const b = stopButton(ev.target);
    if (b && b === stopSentFor) ev.stopPropagation();
    stopSentFor = null;
  }, true);
  const TYPING = new Set(["INPUT", "TEXTAREA", "SELECT"]);
  document.addEventListener("keydown", (ev) => {
    const t = ev.target;
    if (ev.key !== "Escape" || ev.craftUiPassedOn || !t || !TYPING.has(t.tagName)) return;
    const again = new KeyboardEvent("keydown", { key: "Escape", code: "Escape", bubbles: true });
    again.craftUiPassedOn = true;
    document.body.dispatchEvent(again);
  }, true);
  const banner = document.createElement("div");
  banner.id = "@BANNER@";
  banner.textContent =
    "Connection to the craft-ui server lost: nothing you do here reaches the robot. " +
    "Reconnecting…";
  banner.style.cssText =
    "position:fixed;top:0;left:0;right:0;z-index:100000;padding:14px;" +
    "background:#c92a2a;color:#fff;font:bold 18px sans-serif;text-align:center;" +
    "display:none;pointer-events:none";
  document.body.appendChild(banner);
  const lost = () => {
    const m = window.__viserMutable;
    return !m || String(m.sendMessage).includes("not connected");
  };
  setInterval(() => { banner.style.display = lost() ? "block" : "none"; }, 250);
  // The arms' links (not the grippers) faint while this browser looks down at the board.
  const TOP_COS = Math.cos((@TOP_DEG@ * Math.PI) / 180);
  const saved = new Map();  // material -> what it was before it was faded
  const armLinks = (m) =>
    Object.entries(m.nodeRefFromName || {})
      .filter(([n, o]) => o && /^\/robot\/[^/]+\/m\d+$/.test(n) && !n.includes("gripper"))
      .map(([, o]) => o);
  const lookingDown = (m) => {
    const board = m.nodeRefFromName && m.nodeRefFromName["/board"];
    if (!m.camera || !board) return false;
    const c = m.camera.matrixWorld.elements, b = board.matrixWorld.elements;
    // The camera looks along its -z, the board's normal is its +z: both z columns.
    const dot = c[8] * b[8] + c[9] * b[9] + c[10] * b[10];
    const n = Math.hypot(c[8], c[9], c[10]) * Math.hypot(b[8], b[9], b[10]);
    return n > 0 && dot / n > TOP_COS;
  };
  const fadeArms = () => {
    const m = window.__viserMutable;
    if (!m) return;
    const top = lookingDown(m);
    let changed = false;
    for (const o of armLinks(m)) {
      o.traverse((c) => {
        const mats = c.material ? (Array.isArray(c.material) ? c.material : [c.material]) : [];
        for (const mat of mats) {
          if (top && !saved.has(mat)) {
            saved.set(mat, [mat.transparent, mat.opacity, mat.depthWrite]);
            mat.transparent = true;
            mat.opacity = @OPACITY@;
            mat.depthWrite = false;
          } else if (!top && saved.has(mat)) {
            [mat.transparent, mat.opacity, mat.depthWrite] = saved.get(mat);
            saved.delete(mat);
          } else continue;
          mat.needsUpdate = true;
          changed = true;
        }
      });
    }
    document.body.dataset.craftUiArms = top ? "faded" : "solid";
    if (changed && m.requestRender) m.requestRender();
  };
  setInterval(fadeArms, 250);
  // Read-only while watching. The attribute ``disabled`` is set on the element itself;
  // Mantine's ``data-disabled`` mirrors what the server wants, so leaving read-only gives
  // every widget back the server's state. viser's own controls (panel header, command
  // palette) are not GUI widgets and are left alone.
  const USABLE = new Set(@USABLE@);
  // Sliders and a number field's arrows have no ``disabled`` of their own to set: they
  // are greyed and take no pointer instead.
  const GREYED = ".mantine-Slider-root, .mantine-NumberInput-controls";
  const CONTROLS =
    ".mantine-Button-root, .mantine-Input-input, .mantine-Checkbox-input, " + GREYED;
  const labelOf = (el) => {
    const box = el.closest('[class*="Flex-root"]');
    const label = box && box.querySelector("label");
    return label ? label.textContent.trim() : "";
  };
  const usable = (el) => {
    if (el.closest('[role="dialog"]')) return true;
    if (el.classList.contains("mantine-Button-root")) {
      const text = el.textContent.trim();
      return USABLE.has(text) || text.startsWith("STOP");
    }
    return el.classList.contains("mantine-Input-input") && USABLE.has(labelOf(el));
  };
  const applyReadOnly = () => {
    const ro = !!window.__craftUiReadOnly;
    for (const el of document.querySelectorAll(CONTROLS)) {
      if (usable(el)) continue;
      const slider = el.matches(GREYED);
      if (ro) {
        if (!el.dataset.craftUiReadOnly) el.dataset.craftUiReadOnly = "1";
        if (slider) {
          el.style.pointerEvents = "none";
          el.style.opacity = "0.45";
        } else if (!el.disabled) el.disabled = true;
      } else if (el.dataset.craftUiReadOnly) {
        delete el.dataset.craftUiReadOnly;
        if (slider) {
          el.style.pointerEvents = "";
          el.style.opacity = "";
        } else el.disabled = el.hasAttribute("data-disabled");
      }
    }
    if (document.body.dataset.craftUiWatching !== (ro ? "1" : "0")) {
      document.body.dataset.craftUiWatching = ro ? "1" : "0";
    }
  };
  window.__craftUiApplyReadOnly = applyReadOnly;
  // At once when widgets appear or React re-enables one (a tab opened, a panel redrawn).
  let queued = false;
  new MutationObserver(() => {
    if (queued) return;
    queued = true;
    queueMicrotask(() => { queued = false; applyReadOnly(); });
  }).observe(document.body, {
    subtree: true, childList: true, attributes: true, attributeFilter: ["disabled"],
  });
  // The slider's thumb still takes keys; a watcher's are dropped before Mantine's.
  root.addEventListener("keydown", (ev) => {
    const t = ev.target;
    if (window.__craftUiReadOnly && t && t.closest && t.closest("[data-craft-ui-read-only]")) {
      ev.stopPropagation();
      ev.preventDefault();
    }
  }, true);
  const token = new URLSearchParams(window.location.search).get("token");
  if (token) {
    const fill = () => {
      const labels = Array.from(document.querySelectorAll("label"));
      const label = labels.find((l) => l.textContent.trim() === "@TOKEN_LABEL@");
      const box = label && label.closest("[class*=\"Flex-root\"]");
      const input = box && box.querySelector("input");
      if (!input) { setTimeout(fill, 200); return; }
      const set = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
      set.call(input, token);
      input.dispatchEvent(new Event("input", { bubbles: true }));
    };
    fill();
  }
})();
""".replace("@BANNER@", BANNER_ID).replace("@TOKEN_LABEL@", TOKEN_LABEL)
PAGE_SCRIPT = (
    PAGE_SCRIPT.replace("@TOP_DEG@", str(TOP_VIEW_DEG))
    .replace("@OPACITY@", str(FADED_ARM_OPACITY))
    .replace("@USABLE@", json.dumps(list(ALWAYS_USABLE)))
)


def install_page_script(server: viser.ViserServer) -> None:
    """Send :data:`PAGE_SCRIPT` to every browser, now and on every later connect (viser
    replays it with the scene)."""
    # viser runs such scripts (it sends plotly.js this way) but has no public call for it.
    server.gui._websock_interface.queue_message(  # pyright: ignore[reportPrivateUsage]
        _messages.RunJavascriptMessage(source=PAGE_SCRIPT)
    )


def set_read_only(client: Any, read_only: bool) -> None:
    """Tell one browser whether it watches (its shared widgets then show disabled)."""
    flag = "true" if read_only else "false"
    source = (
        f"window.__craftUiReadOnly = {flag};"
        " if (window.__craftUiApplyReadOnly) window.__craftUiApplyReadOnly();"
    )
    # One browser's connection, not the server's (which would tell every browser).
    client._websock_connection.queue_message(  # pyright: ignore[reportPrivateUsage]
        _messages.RunJavascriptMessage(source=source)
    )
