"""The project's error types.

Every error that bad input can cause derives from :class:`CraftError`, carries a one-line
message that says what to fix, and is what the CLI turns into exit status 2.
"""

from __future__ import annotations


class CraftError(Exception):
    """Base of every error caused by bad input. ``str(err)`` is one line that says what to fix."""


class BoardError(CraftError):
    """A board file or board edit is malformed; the message names the field."""


class RouteError(CraftError):
    """A route text breaks a rule of the route grammar.

    Attributes:
        item: 0-based index of the offending item, or None for the route as a whole.
        span: (start, end) character offsets of the offending item in the text, or None.
    """

    def __init__(
        self, message: str, *, item: int | None = None, span: tuple[int, int] | None = None
    ) -> None:
        super().__init__(message)
        self.item = item
        self.span = span


class ParamError(CraftError):
    """A planner or simulation parameter is outside its documented range."""


class PlanError(CraftError):
    """The planner cannot produce a plan for this board and route (and says why)."""
