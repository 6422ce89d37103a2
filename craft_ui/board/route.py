"""The route grammar: a routing configuration C (:class:`Route`) and :func:`parse_route`,
which checks a route text against an arrangement of fixtures."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterator
from typing import TYPE_CHECKING, Literal

from craft_ui.errors import RouteError

if TYPE_CHECKING:
    from craft_ui.board.types import Arrangement


# --------------------------------------------------------------------------------------
# Route


@dataclasses.dataclass(frozen=True)
class RouteItem:
    """One visit of the route C: a fixture id and the wrap sign.

    Attributes:
        fixture_id: the fixture visited.
        sign: +1 clockwise, -1 counter-clockwise (pegs and C-clips), 0 for fixtures that
            take no sign (U/Y-clips and connectors).
    """

    fixture_id: int
    sign: Literal[-1, 0, 1] = 0

    def __str__(self) -> str:
        prefix = {1: "+", -1: "-", 0: ""}[self.sign]
        return f"{prefix}{self.fixture_id}"


@dataclasses.dataclass(frozen=True)
class Route:
    """A routing configuration C: the ordered, signed fixture visits starting at F0.

    Build one with :func:`parse_route`, which enforces the grammar's rules against an
    arrangement. ``str(route)`` is the canonical text (``"0, -1, +2, 8"``) and re-parses
    to an equal route.
    """

    items: tuple[RouteItem, ...]

    def __str__(self) -> str:
        return ", ".join(str(it) for it in self.items)

    def __len__(self) -> int:
        return len(self.items)

    def __iter__(self) -> Iterator[RouteItem]:
        return iter(self.items)

    @property
    def fixture_ids(self) -> tuple[int, ...]:
        """The fixture ids in visiting order, F0 first."""
        return tuple(it.fixture_id for it in self.items)


_ITEM_RE = re.compile(r"^([+-]?)\s*(\d+)$")
_OPEN_CLOSE = {"<": ">", "[": "]", "(": ")"}
_ROUTE_EXAMPLE = "0, -1, +2, 3"


def _split_route(text: str) -> list[tuple[str, int, int]]:
    """Split a route text into (item, start, end) with offsets into ``text``."""
    start, end = 0, len(text)
    while start < end and text[start].isspace():
        start += 1
    while end > start and text[end - 1].isspace():
        end -= 1
    if start < end and text[start] in _OPEN_CLOSE:
        closing = _OPEN_CLOSE[text[start]]
        if text[end - 1] != closing:
            raise RouteError(
                f"route opens with '{text[start]}' but does not end with '{closing}'; "
                f"close it or drop the brackets (e.g. {_ROUTE_EXAMPLE})",
                span=(start, start + 1),
            )
        start, end = start + 1, end - 1
    elif start < end and text[end - 1] in _OPEN_CLOSE.values():
        raise RouteError(
            f"route ends with '{text[end - 1]}' but has no opening bracket; "
            f"write e.g. <{_ROUTE_EXAMPLE}> or {_ROUTE_EXAMPLE}",
            span=(end - 1, end),
        )
    body = text[start:end]
    if not body.strip():
        return []
    pieces: list[tuple[str, int, int]] = []
    if "," in body or ";" in body:
        pos = start
        for raw in re.split(r"[,;]", body):
            lead = len(raw) - len(raw.lstrip())
            item = raw.strip()
            pieces.append((item, pos + lead, pos + lead + len(item)))
            pos += len(raw) + 1
    else:
        for m in re.finditer(r"\S+", body):
            pieces.append((m.group(0), start + m.start(), start + m.end()))
    return pieces


def parse_route(text: str, arrangement: Arrangement) -> Route:
    """Parse a route text such as ``"0, -1, +2, 8, -7, 10"`` against an arrangement.

    Accepted spellings: items separated by commas (or semicolons, or only spaces), optional
    surrounding ``<…>``, ``[…]`` or ``(…)``, any spaces, ``−`` (U+2212) for ``-``.

    Raises:
        RouteError: for the first broken rule, with ``item`` and ``span`` pointing at the
            offending item. The rules (docs/contracts.md): starts at 0; every id exists; no two
            consecutive items with the same id; pegs and C-clips need a sign, U-clips,
            Y-clips and connectors take none; a connector or Y-clip only first or last.
    """
    if not isinstance(text, str):
        raise RouteError(f"route must be text like '{_ROUTE_EXAMPLE}', not {type(text).__name__}")
    text = text.replace("\u2212", "-").replace("\uff0b", "+")
    pieces = _split_route(text)
    if not pieces:
        raise RouteError(f"route is empty; start with 0 (the connector F0), e.g. {_ROUTE_EXAMPLE}")
    items: list[RouteItem] = []
    last = len(pieces) - 1
    for k, (raw, s, e) in enumerate(pieces):
        where = f"item {k + 1}"
        shown = raw if raw.isprintable() else raw.encode("unicode_escape").decode("ascii")
        if not raw:
            raise RouteError(
                f"{where} is empty (two separators in a row?); remove the extra comma",
                item=k,
                span=(s, e),
            )
        m = _ITEM_RE.match(raw)
        if m is None:
            raise RouteError(
                f"{where} '{shown}' is not a fixture id; write a number with an optional sign, like +2 or -7",
                item=k,
                span=(s, e),
            )
        sign_txt, digits = m.groups()
        fid = int(digits)
        sign: Literal[-1, 0, 1] = 1 if sign_txt == "+" else (-1 if sign_txt == "-" else 0)
        if k == 0 and fid != 0:
            raise RouteError(
                f"{where} '{shown}': a route starts at 0, the connector F0; write 0, {shown}, …",
                item=k,
                span=(s, e),
            )
        if fid not in arrangement:
            raise RouteError(
                f"{where} '{shown}': there is no fixture {fid} on this board "
                f"(fixtures: {', '.join(map(str, arrangement.ids))})",
                item=k,
                span=(s, e),
            )
        fixture = arrangement.by_id(fid)
        label = fixture.type.label
        if items and items[-1].fixture_id == fid:
            raise RouteError(
                f"{where} '{shown}': fixture {fid} again right after itself; "
                f"two consecutive visits to one fixture are not allowed",
                item=k,
                span=(s, e),
            )
        if fixture.type.signed and sign == 0:
            raise RouteError(
                f"{where} '{shown}': fixture {fid} is a {label} and needs a sign: "
                f"+{fid} (clockwise) or -{fid} (counter-clockwise)",
                item=k,
                span=(s, e),
            )
        if not fixture.type.signed and sign != 0:
            raise RouteError(
                f"{where} '{shown}': fixture {fid} is a {label}; {label}s take no sign, write {fid}",
                item=k,
                span=(s, e),
            )
        if fixture.type.endpoint_only and 0 < k < last:
            raise RouteError(
                f"{where} '{shown}': fixture {fid} is a {label}; a connector or Y-clip may only be "
                f"the first or the last item",
                item=k,
                span=(s, e),
            )
        items.append(RouteItem(fid, sign))
    return Route(tuple(items))
