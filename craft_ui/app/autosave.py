"""Autosave: every edit is written atomically to a state folder, so a crash or a closed tab
loses nothing, and the next ``craft-ui serve`` of the same board restores it.

The folder is ``$CRAFT_UI_STATE_DIR`` or ``~/.local/state/craft_ui``; one file per board
source (``autosave/<name>-<hash>.json``), holding the board as a board file would (the
photo's path made absolute) and the route as typed.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import hashlib
import json
import logging
import os
from pathlib import Path

from craft_ui.board import Board, board_from_dict, board_to_dict, write_atomic
from craft_ui.errors import CraftError

log = logging.getLogger(__name__)

AUTOSAVE_SCHEMA = "craft_ui.autosave/1"


def state_dir() -> Path:
    """Where the GUI keeps its autosaves and uploaded photos."""
    env = os.environ.get("CRAFT_UI_STATE_DIR")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "craft_ui"


@dataclasses.dataclass(frozen=True)
class Restored:
    """An autosave read back: the board, the route as typed and when it was written."""

    board: Board
    route_text: str
    saved_at: str
    path: Path


class AutosaveStore:
    """Autosave files under ``root`` (default :func:`state_dir`)."""

    def __init__(self, root: Path | None = None) -> None:
        self.root = Path(root) if root is not None else state_dir()

    def path_for(self, source: Path | None, board_name: str) -> Path:
        """The autosave file of a board source (uploads are keyed by board name)."""
        key = str(Path(source).resolve()) if source is not None else f"upload:{board_name}"
        digest = hashlib.sha1(key.encode("utf-8")).hexdigest()[:10]
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in board_name)[:40]
        return self.root / "autosave" / f"{safe}-{digest}.json"

    def save(self, board: Board, route_text: str, source: Path | None) -> Path:
        """Write the autosave of ``board`` (atomically); returns its path."""
        d = board_to_dict(board)
        img = board.image_path()
        if img is not None:
            d["image"] = str(img.resolve())
        doc = {
            "schema": AUTOSAVE_SCHEMA,
            "saved_at": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
            "source_path": str(Path(source).resolve()) if source is not None else None,
            "route_text": route_text,
            "board": d,
        }
        path = self.path_for(source, board.name)
        write_atomic(path, (json.dumps(doc, indent=1) + "\n").encode("utf-8"))
        return path

    def load(self, source: Path | None, board_name: str) -> Restored | None:
        """The autosave of this source, or None if there is none or it is unreadable (a
        damaged autosave is logged and ignored: the board file itself is intact)."""
        path = self.path_for(source, board_name)
        if not path.is_file():
            return None
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
            if doc.get("schema") != AUTOSAVE_SCHEMA:
                raise ValueError(f"schema {doc.get('schema')!r}")
            board = board_from_dict(
                doc["board"], source_dir=Path(source).resolve().parent if source else None
            )
            return Restored(
                board, str(doc.get("route_text", "")), str(doc.get("saved_at", "")), path
            )
        except (OSError, ValueError, KeyError, TypeError, CraftError) as err:
            log.warning("ignoring unreadable autosave %s: %s", path, err)
            return None

    def discard(self, source: Path | None, board_name: str) -> None:
        self.path_for(source, board_name).unlink(missing_ok=True)
