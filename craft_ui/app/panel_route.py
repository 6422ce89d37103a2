"""The route panel: the route text, validated as it changes, and its difficulty (eq. 8)."""

from __future__ import annotations

import html
import threading
from collections import deque

from . import state as st
from .seams import PanelHost


def route_status_html(s: st.AppState) -> str:
    """The route check shown under the field: the text with the offending item marked and
    the error in the operator's words, or a green tick."""
    p = s.route_problem
    if p is None:
        return '<div style="color:#2b8a3e;font-size:0.85em">✔ route is valid</div>'
    text = s.route_text
    if p.span is not None:
        a, b = p.span
        b = max(b, a + 1)
        marked = (
            html.escape(text[:a])
            + f'<mark style="background:#ffc9c9">{html.escape(text[a:b]) or "&nbsp;"}</mark>'
            + html.escape(text[b:])
        )
        shown = f'<code style="white-space:pre">{marked}</code><br>'
    else:
        shown = ""
    return f'<div style="color:#c92a2a;font-size:0.85em">{shown}✘ {html.escape(p.message)}</div>'


def difficulty_md(s: st.AppState) -> str:
    """S, its two terms, θ_r per item and the tier."""
    d = s.difficulty
    if d is None or s.route is None:
        return "**S** = – (fix the route)"
    lines = [
        f"**S = {d.score:.3f}**, tier **{d.tier}**",
        "",
        f"fixtures: N_u = {d.n_unimanual}, N_b = {d.n_bimanual} → {d.fixture_term:.3f}",
        "",
        f"turning: Σθ_r = {d.turning_deg:.1f}° → {d.turning_term:.3f}",
    ]
    inner = [
        f"{item}: {theta:.0f}°"
        for item, theta in zip(s.route.items[1:-1], d.turning_per_item_deg[1:-1], strict=True)
    ]
    if inner:
        lines += ["", "θ_r: " + ", ".join(inner)]
    return "\n".join(lines)


ROUTE_LEGEND_HTML = (
    '<div style="font-size:0.8em;color:#555">'
    "<b>0</b> the connector F0 first, then fixture ids in order · "
    "<b>+k</b> the cable goes round F<i>k</i> clockwise (seen from above) · "
    "<b>−k</b> counter-clockwise (pegs and C-clips need a sign) · a bare <b>k</b>: the "
    "cable is pressed into the U-clip or Y-clip F<i>k</i></div>"
)


class RoutePanel:
    """The route field. While a person types, the loop applies the texts their browser
    sent one after another; mirroring each applied text back into the field would
    overwrite the keys typed since (the field would lose keystrokes). So a text the
    browser itself sent is never echoed: the field is set only when the route changes
    for another reason (a board opened, another browser, an undo)."""

    def __init__(self, app: PanelHost) -> None:
        gui = app.server.gui
        self.app = app
        with gui.add_folder("Route"):
            self.text = gui.add_text(
                "Route",
                app.state.route_text,
                hint="fixture ids from 0 (F0); + clockwise, - counter-clockwise, e.g. 0, -1, +2, 3",
            )
            self.legend = gui.add_html(ROUTE_LEGEND_HTML)
            self.status = gui.add_html("")
            self.score = gui.add_markdown("")
        self._lock = threading.Lock()
        self._sent: deque[str] = deque(maxlen=256)
        """Texts the browsers sent that the state has not yet caught up with, oldest first."""
        self._shown = app.state.route_text
        self._refused = False
        app.on_gui(self.text, self._typed)

    def _typed(self, client_id: int | None) -> st.SetRouteText:
        text = str(self.text.value)
        with self._lock:
            s = self.app.state
            refused = st.why_not_drive(
                s.controller, client_id, token_required=s.token_required, trusted=s.trusted
            )
            if refused is None:
                self._sent.append(text)
            else:
                self._refused = True  # the field must go back to the state's text
        return st.SetRouteText(text, client_id=client_id)

    def _must_set_field(self, text: str) -> bool:
        """Whether the field must be set to the state's ``text``: not while the state is
        catching up with what the browser typed, only when the route changed otherwise."""
        with self._lock:
            refused, self._refused = self._refused, False
            if refused:
                self._sent.clear()
                return True
            if text == self._shown:
                return False  # the state did not change: pending keys stay in the field
            if text in self._sent:
                while self._sent.popleft() != text:
                    pass
                return False
            self._sent.clear()
            return True

    def sync(self, s: st.AppState) -> None:
        if self._must_set_field(s.route_text):
            self.app.set_widget(self.text, s.route_text)
        self._shown = s.route_text
        self.status.content = route_status_html(s)
        self.score.content = difficulty_md(s)
