"""The requests the execution session's loop applies, one at a time, in the order they came."""

from __future__ import annotations

import dataclasses
from typing import Literal

from craft_ui.board import Board
from craft_ui.planner.plan import Plan


@dataclasses.dataclass(frozen=True)
class Connect:
    kind: str
    board: Board
    address: str


@dataclasses.dataclass(frozen=True)
class Disconnect:
    pass


@dataclasses.dataclass(frozen=True)
class Go:
    mode: Literal["run", "step", "resume", "pause"]
    plan: Plan | None
    board: Board | None


Intent = Connect | Disconnect | Go
