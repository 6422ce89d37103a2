"""Who may drive the GUI: the one rule for every panel (board edits and the robot alike).

One browser holds control at a time; the others watch. A request from Python (no client
id) is always allowed, and while nobody holds control anyone may act. Served with an
access token (beyond the loopback interface), a browser must first give the token: until
then it watches, whoever holds control.
"""

from __future__ import annotations

from .intents import (
    ClientJoined,
    ClientLeft,
    GiveToken,
    Intent,
    ReleaseControl,
    SetArmTrajectory,
    TakeControl,
    Tick,
)

NO_CONTROL_NEEDED: tuple[type[Intent], ...] = (
    TakeControl,
    ReleaseControl,
    ClientJoined,
    ClientLeft,
    Tick,
    SetArmTrajectory,
    GiveToken,
)
"""Intents any client may send, holder or not (control itself, connections, the loop's own)."""


def needs_control(intent: Intent) -> bool:
    """Whether ``intent`` is an edit only the holder of control may make."""
    return not isinstance(intent, NO_CONTROL_NEEDED) and intent.client_id is not None


def may_drive(controller: int | None, client_id: int | None) -> bool:
    """Whether ``client_id`` may act while ``controller`` holds control."""
    return client_id is None or controller is None or client_id == controller


def client_name(client_id: int | None) -> str:
    """The one name a browser goes by in the GUI (None: a request from Python)."""
    return "the server" if client_id is None else f"browser #{client_id}"


TOKEN_MISSING = (
    "this server asks for its access token before a browser may edit or drive: open the "
    "address printed by 'craft-ui serve' (it ends in ?token=…) or type the token in the "
    "Access token field"
)


def watching_message(controller: int) -> str:
    """What a watching browser is told when it tries to edit."""
    return f"{client_name(controller)} holds control; press 'Take control' to edit."


def why_not_drive(
    controller: int | None,
    client_id: int | None,
    *,
    token_required: bool = False,
    trusted: frozenset[int] = frozenset(),
) -> str | None:
    """Why ``client_id`` may not act now, or None if it may (the rule every panel and
    the robot follow)."""
    if client_id is None:
        return None
    if token_required and client_id not in trusted:
        return TOKEN_MISSING
    if not may_drive(controller, client_id):
        assert controller is not None
        return watching_message(controller)
    return None
