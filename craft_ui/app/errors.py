"""Errors the GUI raises for bad input (each a :class:`craft_ui.errors.CraftError`)."""

from __future__ import annotations

from craft_ui.errors import CraftError


class AppError(CraftError):
    """Bad input to the GUI or its commands; the message says what to fix."""


class PhotoError(AppError):
    """An overhead photo cannot be read or used."""


class CalibrationError(AppError):
    """The reference points cannot give a homography (too few, collinear, degenerate)."""
