"""The control panel: which browser holds control; take and release it."""

from __future__ import annotations

from . import state as st
from .seams import PanelHost


class ControlPanel:
    def __init__(self, app: PanelHost) -> None:
        gui = app.server.gui
        self.app = app
        with gui.add_folder("Control"):
            self.info = gui.add_markdown("")
            self.take = gui.add_button("Take control")
            self.release = gui.add_button("Release control")
        app.on_gui(self.take, lambda e: st.TakeControl(client_id=e))
        app.on_gui(self.release, lambda e: st.ReleaseControl(client_id=e))

    def sync(self, s: st.AppState) -> None:
        who = (
            "nobody (the first browser to edit takes it)"
            if s.controller is None
            else f"browser #{s.controller}"
        )
        self.info.content = (
            f"Control: **{who}** · {len(s.clients)} browser(s) connected. "
            "Only the holder can edit; the others watch."
        )
