"""Errors of the perception layer; each is a :class:`~craft_ui.errors.CraftError` whose
one-line message says what to fix."""

from __future__ import annotations

from craft_ui.errors import CraftError


class PerceptionError(CraftError):
    """Base of every error raised by ``craft_ui.annotate``."""


class CalibrationError(PerceptionError):
    """Too few, duplicate or degenerate reference points, or a camera that does not see the
    board (no usable ``H_pixel_from_board``)."""


class ImageError(PerceptionError):
    """An overhead image that cannot be read, or whose size does not match the calibration."""


class RenderError(PerceptionError):
    """Render options out of range, or a board the synthetic renderer cannot draw."""


class TraceError(PerceptionError):
    """No cable was found where the trace must start (next to the connector F0)."""


class GraspError(PerceptionError):
    """No cable pixel near the requested point, so no follower grasp can be chosen there."""


class ClickError(PerceptionError):
    """A click on the image that does not land on the board's hole pattern."""
