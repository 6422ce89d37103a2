"""A panel takes the narrow PanelHost, not the whole app: built on a bare host over a
viser server, it mirrors a snapshot and turns a widget change into an intent."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import viser

from craft_ui.app import state as st
from craft_ui.app.panel_route import RoutePanel
from craft_ui.app.seams import PanelHost
from craft_ui.board import Board


class BareHost:
    """Just what a panel may use; records the intents its widgets make."""

    def __init__(self, server: viser.ViserServer, state: st.AppState) -> None:
        self.server = server
        self.state = state
        self.wired: list[tuple[Any, Callable[[int | None], st.Intent | None]]] = []
        self.sent: list[st.Intent] = []

    def on_gui(self, handle: Any, make: Callable[[int | None], st.Intent | None]) -> None:
        self.wired.append((handle, make))

    def set_widget(self, handle: Any, value: Any) -> None:
        if handle.value != value:
            handle.value = value

    def enqueue(self, intent: st.Intent) -> None:
        self.sent.append(intent)

    def notify(
        self, client_id: int | None, title: str, body: str = "", color: st.NoticeColor = "blue"
    ) -> None:
        pass


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        yield s
    finally:
        s.stop()


def test_the_route_panel_runs_on_a_bare_host(
    server: viser.ViserServer, board: Board, services: st.Services
) -> None:
    s, _ = st.initial_state(board, services)
    host = BareHost(server, s)
    typed: PanelHost = host  # the panel's whole dependency
    panel = RoutePanel(typed)
    bad = with_route(s, "0, 99")
    panel.sync(bad)
    assert panel.text.value == "0, 99"
    assert "✘" in panel.status.content and "route is valid" not in panel.status.content
    panel.sync(s)
    assert "route is valid" in panel.status.content
    ((handle, make),) = host.wired
    assert handle is panel.text
    intent = make(7)
    assert isinstance(intent, st.SetRouteText) and intent.client_id == 7
    assert intent.text == s.route_text


def with_route(s: st.AppState, text: str) -> st.AppState:
    out = st.reduce(s, st.SetRouteText(text), st.Services(plan=_no_plan, load_photo=_no_photo))
    return out.state


def _no_plan(*_a: Any) -> Any:
    raise AssertionError("the route panel never plans")


def _no_photo(*_a: Any) -> Any:
    raise AssertionError("the route panel never reads a photo")


def test_the_route_field_keeps_keys_typed_while_the_state_catches_up(
    server: viser.ViserServer, board: Board, services: st.Services
) -> None:
    s, _ = st.initial_state(board, services)
    host = BareHost(server, s)
    panel = RoutePanel(host)
    ((_, make),) = host.wired
    typed = "0, -1, +2"
    sent: list[st.Intent] = []
    for k in range(1, len(typed) + 1):
        panel.text._impl.value = typed[:k]  # what viser does when the browser's key arrives
        intent = make(3)
        assert intent is not None
        sent.append(intent)
    # The loop applies the texts one by one, each followed by a sync, while the browser
    # has long typed the whole text: the field never goes back to an older one.
    state = s
    for intent in sent:
        state = st.reduce(state, intent, services).state
        panel.sync(state)
        assert panel.text.value == typed
    # A route changed otherwise (an undo, another board) is shown.
    other = with_route(state, "0, +1, 3")
    panel.sync(other)
    assert panel.text.value == "0, +1, 3"


def test_fixture_types_read_as_words_in_the_dropdowns(
    server: viser.ViserServer, board: Board, services: st.Services
) -> None:
    from craft_ui.app.panel_fixtures import FixturesPanel
    from craft_ui.board import FixtureType

    s, _ = st.initial_state(board, services)
    host = BareHost(server, s)
    panel = FixturesPanel(host)
    assert "C-clip" in panel.new_type.options and "c_clip" not in panel.new_type.options
    panel.new_type._impl.value = "C-clip"
    made = [make(1) for handle, make in host.wired if handle is panel.new_type]
    assert made and isinstance(made[0], st.SetNewFixture) and made[0].type is FixtureType.C_CLIP
    panel.sync(dataclasses.replace(s, new_type=FixtureType.U_CLIP))
    assert panel.new_type.value == "U-clip"


def test_a_watching_browser_is_told_it_is_read_only(board: Board, services: st.Services) -> None:
    from craft_ui.app.panel_control import client_bar_md

    s, _ = st.initial_state(board, services)
    held = dataclasses.replace(s, controller=1, clients=frozenset({1, 2}))
    assert "you hold control" in client_bar_md(held, 1)
    assert "read-only" in client_bar_md(held, 2) and "browser #1" in client_bar_md(held, 2)
    secured = dataclasses.replace(s, token_required=True)
    assert "access token" in client_bar_md(secured, 3)
