"""Who holds control: the shared summary, and per browser its own bar (who it is, whether
it holds control or watches, and the Take / Release buttons, each enabled only where it
can act)."""

from __future__ import annotations

from typing import Any

from . import state as st
from .page_script import set_read_only
from .seams import PanelHost


def client_bar_md(s: st.AppState, client_id: int) -> str:
    """What one browser is told about itself: its name and whether it may edit."""
    me = st.client_name(client_id)
    why = st.why_not_drive(
        s.controller, client_id, token_required=s.token_required, trusted=s.trusted
    )
    if why is None and s.controller == client_id:
        return f"You are **{me}** · <span style='color:#2b8a3e'>**you hold control**</span>"
    if why is None:
        return f"You are **{me}** · nobody holds control: your first edit takes it"
    return f"You are **{me}** · <span style='color:#e8590c'>**watching (read-only)**</span>: {why}"


class ClientBar:
    """One browser's own bar (per-client widgets: another browser never sees them)."""

    def __init__(self, client: Any, app: PanelHost) -> None:
        cid = client.client_id
        self.client_id = cid
        self.client = client
        self.info = client.gui.add_markdown("", order=-1000)
        self.take = client.gui.add_button("Take control", order=-998)
        self.release = client.gui.add_button("Release control", order=-997, disabled=True)
        self.take.on_click(lambda _e: app.enqueue(st.TakeControl(client_id=cid)))
        self.release.on_click(lambda _e: app.enqueue(st.ReleaseControl(client_id=cid)))
        self._shown: tuple[object, ...] | None = None

    def sync(self, s: st.AppState) -> None:
        key = (s.controller, s.token_required, s.trusted)
        if key == self._shown:
            return
        self._shown = key
        self.info.content = client_bar_md(s, self.client_id)
        holds = s.controller == self.client_id
        self.take.disabled = holds
        self.release.disabled = not holds
        why = st.why_not_drive(
            s.controller, self.client_id, token_required=s.token_required, trusted=s.trusted
        )
        set_read_only(self.client, why is not None)


class ControlPanel:
    def __init__(self, app: PanelHost) -> None:
        gui = app.server.gui
        self.app = app
        with gui.add_folder("Control"):
            self.info = gui.add_markdown("")

    def sync(self, s: st.AppState) -> None:
        who = (
            "nobody (the first browser to edit takes it)"
            if s.controller is None
            else st.client_name(s.controller)
        )
        self.info.content = (
            f"Control: **{who}** · {len(s.clients)} browser(s) connected. "
            "Only the holder can edit; the others watch (Take control is at the top)."
        )
