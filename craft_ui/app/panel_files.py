"""The files panel: open a ready-made board, upload a board or a photo, save, download,
revert to the file."""

from __future__ import annotations

from pathlib import Path

from craft_ui.board import static_board_names, static_boards_dir

from . import state as st
from .seams import FilesHost

_PHOTO_TYPES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp"}


def default_save_path(s: st.AppState) -> Path:
    """Where Save writes unless told otherwise: back to the board's own file, except for
    the ready-made boards (shipped with the package), which are copied to the state folder."""
    from .autosave import state_dir

    src = s.source_path
    shipped = static_boards_dir().resolve()
    if src is not None and not src.resolve().is_relative_to(shipped):
        return src
    return state_dir() / "boards" / s.board.name / "board.json"


class FilesPanel:
    def __init__(self, app: FilesHost) -> None:
        gui = app.server.gui
        self.app = app
        self._save_path_for: tuple[Path | None, str] | None = None
        names = static_board_names() or ["(none)"]
        with gui.add_folder("Board file"):
            self.status = gui.add_markdown("")
            self.board = gui.add_dropdown("Ready-made board", names, initial_value=names[0])
            self.open = gui.add_button("Open board")
            self.upload_board = gui.add_upload_button(
                "Upload board.json", mime_type="application/json"
            )
            self.upload_photo = gui.add_upload_button("Upload overhead photo", mime_type="image/*")
            self.save_path = gui.add_text(
                "Save to", "", hint="path of the board.json to write on the server"
            )
            self.save = gui.add_button("Save")
            self.download = gui.add_button("Download board.json")
            self.revert = gui.add_button("Revert to file", hint="discard the autosaved edits")

        app.on_gui(self.open, lambda e: app.request_open_static(self.board.value, e))
        app.on_gui(
            self.save, lambda e: st.SaveBoard(Path(self.save_path.value).expanduser(), client_id=e)
        )
        app.on_gui(self.download, lambda e: st.DownloadBoard(client_id=e))
        app.on_gui(self.revert, app.request_revert)

        @self.upload_board.on_upload
        def _(event) -> None:
            f = event.target.value
            app.request_open_upload(f.name, f.content, event.client_id)

        @self.upload_photo.on_upload
        def _(event) -> None:
            f = event.target.value
            suffix = Path(f.name).suffix.lower()
            if suffix not in _PHOTO_TYPES:
                app.notify(
                    event.client_id, "Not a photo", f"{f.name}: upload a PNG or JPEG image", "red"
                )
                return
            app.request_photo_upload(f.name, f.content, event.client_id)

    def sync(self, s: st.AppState) -> None:
        src = str(s.source_path) if s.source_path else "uploaded"
        photo = (
            "no photo" if s.photo is None else f"photo {s.photo.size_px[0]}×{s.photo.size_px[1]}"
        )
        if s.photo is not None and s.board.camera is None:
            photo += " (not calibrated)"
        lines = [
            f"**{s.board.name}** · {len(s.board.fixtures)} fixtures · {photo}",
            f"from `{src}` · edits autosaved",
        ]
        if s.restored_at:
            lines.append(
                f"⟲ unsaved edits restored (autosave of {s.restored_at}); **Revert to file** discards them"
            )
        if s.mode == "calibrate":
            lines.append(
                "**Calibrating:** click holes in the photo (see *Photo calibration* below)"
            )
        self.status.content = "\n\n".join(lines)
        src_dir = None if s.source_path is None else s.source_path.resolve().parent
        if src_dir is not None and src_dir.parent == static_boards_dir().resolve():
            if src_dir.name in self.board.options:
                self.app.set_widget(self.board, src_dir.name)
        # A newly opened board gets its own default; a path the operator typed stays
        # for as long as the same board is open.
        opened = (s.source_path, s.board.name)
        if opened != self._save_path_for:
            self._save_path_for = opened
            self.app.set_widget(self.save_path, str(default_save_path(s)))
        self.revert.disabled = s.source_path is None
