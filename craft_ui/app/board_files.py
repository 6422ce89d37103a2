"""Opening and saving the GUI's board files: a board read from its file or from the
autosave of its unsaved edits, and a board written with its photo beside it."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

from craft_ui.board import Board, load_board, resolve_board_path, save_board

from . import state as st
from .autosave import AutosaveStore


@dataclasses.dataclass(frozen=True)
class Opened:
    """A board read for the GUI: from its file, or from the autosave of its unsaved edits."""

    board: Board
    path: Path
    route_text: str | None = None
    restored_at: str | None = None
    notices: tuple[st.Notice, ...] = ()


def open_board_with_autosave(
    path: Path, autosave: AutosaveStore | None, *, restore: bool = True
) -> Opened:
    """Read a board file, or its autosave when one exists (the edits of a crashed or
    closed session)."""
    board = load_board(path)
    path = resolve_board_path(path).resolve()
    if autosave is None or not restore:
        return Opened(board, path)
    restored = autosave.load(path, board.name)
    if restored is None:
        return Opened(board, path)
    rb = restored.board
    if rb.image_path() is not None and rb.image_path() == board.image_path():
        rb = rb.with_(image=board.image)  # the autosave holds the same photo by absolute path
    if rb == board and restored.route_text == board.routes.get("default", restored.route_text):
        return Opened(board, path)
    note = st.Notice(
        None,
        "Restored unsaved edits",
        f"from {restored.saved_at}; 'Revert to file' discards them",
        "yellow",
    )
    return Opened(rb, path, restored.route_text, restored.saved_at, (note,))


def write_board_with_photo(board: Board, path: Path) -> Path:
    """Save a board file; its photo is copied beside it (as ``overhead<ext>``) unless it is
    already there, so the saved folder is complete on its own."""
    target = Path(path)
    if target.suffix != ".json":
        target = target / "board.json"
    img = board.image_path()
    if img is not None and img.is_file():
        dest_dir = target.parent.resolve()
        if img.resolve().parent != dest_dir:
            dest_dir.mkdir(parents=True, exist_ok=True)
            dest = dest_dir / f"overhead{img.suffix.lower()}"
            shutil.copyfile(img, dest)
            board = board.with_(image=dest.name)
        else:
            board = board.with_(image=img.name)
    return save_board(board, target)
