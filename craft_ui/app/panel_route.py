"""The route panel: the route text, validated as it changes, and its difficulty (eq. 8)."""

from __future__ import annotations

import html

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


class RoutePanel:
    def __init__(self, app: PanelHost) -> None:
        gui = app.server.gui
        self.app = app
        with gui.add_folder("Route"):
            self.text = gui.add_text(
                "Route",
                app.state.route_text,
                hint="fixture ids from 0 (F0); + clockwise, - counter-clockwise, e.g. 0, -1, +2, 3",
            )
            self.status = gui.add_html("")
            self.score = gui.add_markdown("")
        app.on_gui(self.text, lambda e: st.SetRouteText(self.text.value, client_id=e))

    def sync(self, s: st.AppState) -> None:
        self.app.set_widget(self.text, s.route_text)
        self.status.content = route_status_html(s)
        self.score.content = difficulty_md(s)
