"""What a panel may use of the running GUI: small Protocols instead of the whole app.

A panel builds its widgets on ``server.gui``, reads ``state`` (a frozen snapshot), wires
widgets with ``on_gui`` (a change by a user becomes an intent), mirrors the state with
``set_widget``, and sends intents or notifications. :class:`~craft_ui.app.app.OperatorApp`
satisfies each of these; a test may hand a panel anything else that does.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

from . import state as st

if TYPE_CHECKING:
    import viser


class PanelHost(Protocol):
    """The handle every panel of the operator GUI takes."""

    @property
    def server(self) -> viser.ViserServer: ...

    @property
    def state(self) -> st.AppState: ...

    def on_gui(self, handle: Any, make: Callable[[int | None], st.Intent | None]) -> None: ...

    def set_widget(self, handle: Any, value: Any) -> None: ...

    def enqueue(self, intent: st.Intent) -> None: ...

    def notify(
        self, client_id: int | None, title: str, body: str = "", color: st.NoticeColor = "blue"
    ) -> None: ...


class FilesHost(PanelHost, Protocol):
    """The files panel's handle: the panel host and the requests that read or write files
    (they run on the loop thread, not in the reducer, because they do I/O)."""

    def request_open_static(self, name: str, client_id: int | None) -> None: ...

    def request_revert(self, client_id: int | None) -> None: ...

    def request_open_upload(self, filename: str, content: bytes, client_id: int | None) -> None: ...

    def request_photo_upload(
        self, filename: str, content: bytes, client_id: int | None
    ) -> None: ...


class ExtensionHost(Protocol):
    """What an extension panel (the execution panel) takes: a tab of its own, the server
    to draw on, the state to read, intents to send, and notifications."""

    @property
    def server(self) -> viser.ViserServer: ...

    @property
    def state(self) -> st.AppState: ...

    def enqueue(self, intent: st.Intent) -> None: ...

    def extension_tab(self, label: str) -> contextlib.AbstractContextManager[None]: ...

    def notify(
        self, client_id: int | None, title: str, body: str = "", color: st.NoticeColor = "blue"
    ) -> None: ...


__all__ = ["ExtensionHost", "FilesHost", "PanelHost"]
