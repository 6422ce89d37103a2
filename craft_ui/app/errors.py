"""Errors the GUI raises for bad input (each a :class:`craft_ui.errors.CraftError`)."""

from __future__ import annotations

from craft_ui.annotate.errors import CalibrationError
from craft_ui.errors import CraftError

__all__ = ["AppError", "CalibrationError", "PhotoError"]
"""``CalibrationError`` is the perception layer's, whose fit the GUI's calibration uses."""


class AppError(CraftError):
    """Bad input to the GUI or its commands; the message says what to fix."""


class PhotoError(AppError):
    """An overhead photo cannot be read or used."""
