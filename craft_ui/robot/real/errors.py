"""Errors of the real backend."""

from __future__ import annotations

from craft_ui.errors import CraftError
from craft_ui.robot.backend import BackendError


class ControllerError(BackendError, CraftError):
    """The YuMi controller is unreachable, refuses, or is in a state that forbids motion.

    The message is one line that says what to do (check the address, turn motors on,
    release the emergency stop…).
    """


class StoppedWhileConnecting(BackendError, CraftError):
    """STOP came while the backend was connecting: nothing is streamed, the robot stays stopped."""
