"""Who may drive the GUI: the one rule for every panel (board edits and the robot alike).

One browser holds control at a time; the others watch. A request from Python (no client
id) is always allowed, and while nobody holds control anyone may act.
"""

from __future__ import annotations

from .intents import (
    ClientJoined,
    ClientLeft,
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
)
"""Intents any client may send, holder or not (control itself, connections, the loop's own)."""


def needs_control(intent: Intent) -> bool:
    """Whether ``intent`` is an edit only the holder of control may make."""
    return not isinstance(intent, NO_CONTROL_NEEDED) and intent.client_id is not None


def may_drive(controller: int | None, client_id: int | None) -> bool:
    """Whether ``client_id`` may act while ``controller`` holds control."""
    return client_id is None or controller is None or client_id == controller


def watching_message(controller: int) -> str:
    """What a watching browser is told when it tries to edit."""
    return f"Client {controller} holds control; press 'Take control' to edit."
