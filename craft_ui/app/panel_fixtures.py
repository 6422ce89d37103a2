"""The fixtures panel: what a click places, the selected fixture, undo/redo and the table."""

from __future__ import annotations

from typing import Any

import viser

from craft_ui.board import FixtureType

from . import state as st
from .reach import out_of_reach
from .seams import PanelHost

CLICK_ACTIONS: dict[str, st.ClickAction] = {
    "place a new fixture": "place",
    "move the selected fixture": "move",
}
_NONE = "(none)"
TYPE_BY_LABEL: dict[str, FixtureType] = {t.label: t for t in FixtureType}
"""The dropdowns list the types as the table names them ("C-clip", not ``c_clip``)."""
TYPE_LABELS: tuple[str, ...] = tuple(TYPE_BY_LABEL)


def fixture_table_md(s: st.AppState) -> str:
    """The fixture table as Markdown (id, type, hole, yaw)."""
    rows = ["| id | type | hole (i, j) | yaw (°) |", "|---:|---|---|---:|"]
    far = set(out_of_reach(s.board))
    for f in s.board.fixtures:
        yaw = "" if f.yaw_deg is None else f"{f.yaw_deg:.0f}"
        mark = (" ◀" if f.id == s.selected else "") + (" ⚠ out of reach" if f.id in far else "")
        rows.append(f"| F{f.id}{mark} | {f.type.label} | ({f.hole[0]}, {f.hole[1]}) | {yaw} |")
    return "\n".join(rows)


class FixturesPanel:
    """Builds its widgets in the current GUI container; :meth:`sync` mirrors the state."""

    def __init__(self, app: PanelHost) -> None:
        gui = app.server.gui
        self.app = app
        with gui.add_folder("Click on the board"):
            gui.add_markdown(
                "Click a free hole to place a fixture, a fixture to select it; drag a "
                "fixture to move it. Ctrl+Z / Ctrl+Shift+Z undo and redo."
            )
            self.click_action = gui.add_dropdown(
                "A click on a free hole", tuple(CLICK_ACTIONS), initial_value="place a new fixture"
            )
            self.new_type = gui.add_dropdown(
                "New fixture type", TYPE_LABELS, initial_value=FixtureType.PEG.label
            )
            self.new_yaw = gui.add_number(
                "New fixture yaw (°)",
                0.0,
                min=0.0,
                max=359.0,
                step=15.0,
                hint="slot axis of a U/Y-clip, opening of a C-clip, cable exit of a connector",
            )
        with gui.add_folder("Selected fixture"):
            self.selected: viser.GuiDropdownHandle[Any] = gui.add_dropdown(
                "Fixture", [str(_NONE)], initial_value=str(_NONE)
            )
            self.sel_type = gui.add_dropdown(
                "Type", TYPE_LABELS, initial_value=FixtureType.PEG.label, disabled=True
            )
            self.sel_yaw = gui.add_number(
                "Yaw (°)", 0.0, min=0.0, max=359.0, step=15.0, disabled=True
            )
            self.sel_hole = gui.add_markdown("Hole: –")
            self.delete = gui.add_button("Delete fixture", color="red", disabled=True)
        with gui.add_folder("Edit history"):
            self.undo = gui.add_button("Undo", icon=None)
            self.redo = gui.add_button("Redo")
        with gui.add_folder("Fixtures", expand_by_default=False):
            self.table = gui.add_markdown("")

        on = app.on_gui
        on(
            self.click_action,
            lambda e: st.SetClickAction(CLICK_ACTIONS[self.click_action.value], client_id=e),
        )
        on(
            self.new_type,
            lambda e: st.SetNewFixture(
                TYPE_BY_LABEL[self.new_type.value], float(self.new_yaw.value), client_id=e
            ),
        )
        on(
            self.new_yaw,
            lambda e: st.SetNewFixture(
                TYPE_BY_LABEL[self.new_type.value], float(self.new_yaw.value), client_id=e
            ),
        )
        on(self.selected, lambda e: st.SelectFixture(_parse_id(self.selected.value), client_id=e))
        on(self.sel_type, self._retype)
        on(self.sel_yaw, self._reyaw)
        on(self.delete, self._delete)
        on(self.undo, lambda e: st.Undo(client_id=e))
        on(self.redo, lambda e: st.Redo(client_id=e))
        # Keyboard: Ctrl/Cmd+Z undoes, Ctrl/Cmd+Shift+Z redoes (viser command hotkeys).
        undo_key = gui.add_command("Undo board edit", hotkey="Z", modifier="cmd/ctrl")
        redo_key = gui.add_command("Redo board edit", hotkey="Z", modifier="cmd/ctrl+shift")
        undo_key.on_trigger(lambda e: app.enqueue(st.Undo(client_id=e.client_id)))
        redo_key.on_trigger(lambda e: app.enqueue(st.Redo(client_id=e.client_id)))

    def _retype(self, cid: int | None) -> st.Intent | None:
        fid = self.app.state.selected
        return (
            None
            if fid is None
            else st.SetFixtureType(fid, TYPE_BY_LABEL[self.sel_type.value], client_id=cid)
        )

    def _reyaw(self, cid: int | None) -> st.Intent | None:
        fid = self.app.state.selected
        return (
            None if fid is None else st.SetFixtureYaw(fid, float(self.sel_yaw.value), client_id=cid)
        )

    def _delete(self, cid: int | None) -> st.Intent | None:
        fid = self.app.state.selected
        return None if fid is None else st.DeleteFixture(fid, client_id=cid)

    def sync(self, s: st.AppState) -> None:
        set_ = self.app.set_widget
        action = next(k for k, v in CLICK_ACTIONS.items() if v == s.click_action)
        set_(self.click_action, action)
        set_(self.new_type, s.new_type.label)
        set_(self.new_yaw, s.new_yaw_deg)
        options = (_NONE, *(f"F{f.id} {f.type.label}" for f in s.board.fixtures))
        if tuple(self.selected.options) != options:
            self.selected.options = options
        f = s.selected_fixture
        set_(self.selected, _NONE if f is None else f"F{f.id} {f.type.label}")
        self.sel_type.disabled = f is None or f.id == 0
        self.sel_yaw.disabled = f is None or not f.type.has_yaw
        self.delete.disabled = f is None or f.id == 0
        if f is not None:
            set_(self.sel_type, f.type.label)
            set_(self.sel_yaw, f.yaw_deg or 0.0)
            self.sel_hole.content = f"Hole: **({f.hole[0]}, {f.hole[1]})**"
        else:
            self.sel_hole.content = "Hole: – (click a fixture to select it)"
        self.undo.disabled = not s.undo
        self.redo.disabled = not s.redo
        self.table.content = fixture_table_md(s)


def _parse_id(value: str) -> int | None:
    if value == _NONE:
        return None
    return int(value.split(maxsplit=1)[0][1:])
