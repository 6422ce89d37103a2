"""Effects: what the loop must do after a step (notify, write a file, send a download),
and the :class:`Outcome` every reducer returns."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

from craft_ui.board import Board

from .model import AppState, NoticeColor, Services


@dataclasses.dataclass(frozen=True)
class Notice:
    """A notification for one client (None: every client)."""

    client_id: int | None
    title: str
    body: str = ""
    color: NoticeColor = "blue"


@dataclasses.dataclass(frozen=True)
class WriteBoard:
    """Save the board file (and copy its photo beside it) at ``path``."""

    client_id: int | None
    board: Board
    path: Path


@dataclasses.dataclass(frozen=True)
class SendDownload:
    client_id: int | None
    filename: str
    content: bytes


Effect = Notice | WriteBoard | SendDownload


@dataclasses.dataclass(frozen=True)
class Outcome:
    state: AppState
    effects: tuple[Effect, ...] = ()


def refuse(state: AppState, cid: int | None, title: str, body: str) -> Outcome:
    """A refused request: the state as it was, and a red notice saying why."""
    return Outcome(state, (Notice(cid, title, body, "red"),))


Reducer = Callable[[AppState, Any, Services], Outcome]
"""One domain's rule for one intent type: (state, intent, services) → outcome. The intent
is typed ``Any`` here because each reducer takes its own intent class; the dispatch table
pairs them."""
