"""Domain types of a cable-routing board, and the board file ``craft_ui.board/1``.

A :class:`Board` holds the hole grid, the fixtures (the arrangement A of the paper), where
the board sits in front of the robot, the cable, the overhead camera and named routes.
Everything here is plain immutable data in SI units (metres, radians); degrees appear
only in the file and are named so (``yaw_deg``).

Frames (DESIGN.md): the board frame has its origin at hole (1, 1), x along increasing hole
column i, y along increasing hole row j, z up, the board top at z = 0. Hole (i, j) is at
((i-1)·pitch, (j-1)·pitch, 0).

The file format is parsed by pydantic models at the edge (:func:`board_from_dict`) and
converted straight into these dataclasses; every error names the field and, where the
value is one of a set, lists the valid options.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import json
import math
import os
import re
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
import pydantic

from craft_ui.errors import BoardError, RouteError

BOARD_SCHEMA = "craft_ui.board/1"
"""The ``schema`` value of a board file."""

Z0_M = 0.0
"""Height of the board's top surface in the board frame (the paper's z0)."""


# --------------------------------------------------------------------------------------
# Fixtures


class FixtureType(enum.StrEnum):
    """The five fixture types of the modified NIST board (the paper's Fig. 2)."""

    PEG = "peg"
    C_CLIP = "c_clip"
    U_CLIP = "u_clip"
    Y_CLIP = "y_clip"
    CONNECTOR = "connector"

    @property
    def signed(self) -> bool:
        """Pegs and C-clips are wrapped, so a route names the side (+ clockwise, - CCW)."""
        return self in (FixtureType.PEG, FixtureType.C_CLIP)

    @property
    def bimanual(self) -> bool:
        """U- and Y-clips need both grippers (insertion); the rest are unimanual (eq. 8)."""
        return self in (FixtureType.U_CLIP, FixtureType.Y_CLIP)

    @property
    def endpoint_only(self) -> bool:
        """A connector or Y-clip may appear only as the first or the last route item."""
        return self in (FixtureType.CONNECTOR, FixtureType.Y_CLIP)

    @property
    def has_yaw(self) -> bool:
        """Everything but a round peg has an orientation on the board."""
        return self is not FixtureType.PEG

    @property
    def label(self) -> str:
        """The name an operator reads: "peg", "C-clip", "U-clip", "Y-clip", "connector"."""
        return _FIXTURE_LABELS[self]


_FIXTURE_LABELS = {
    FixtureType.PEG: "peg",
    FixtureType.C_CLIP: "C-clip",
    FixtureType.U_CLIP: "U-clip",
    FixtureType.Y_CLIP: "Y-clip",
    FixtureType.CONNECTOR: "connector",
}

FIXTURE_TYPE_NAMES: tuple[str, ...] = tuple(t.value for t in FixtureType)


@dataclasses.dataclass(frozen=True)
class FixtureGeometry:
    """Size of one fixture type, in metres.

    The exact NIST Task Board 4 dimensions are not public; the defaults
    (:data:`DEFAULT_FIXTURE_GEOMETRY`) are our choice, sized like the paper's Fig. 2 parts,
    and every board file may override them per type.

    Attributes:
        height_m: top of the fixture above the board (the paper's h).
        radius_m: peg radius r; for a C-clip the outer radius of its ring; for U/Y-clips and
            the connector, half the footprint across the slot or exit axis.
        slot_width_m: width of the slot the cable is pressed into (U/Y-clips), of the C-clip's
            opening, or of the connector's cable exit.
        length_m: length of the slot along the fixture's yaw (U/Y-clips, connector).
    """

    height_m: float
    radius_m: float
    slot_width_m: float
    length_m: float


DEFAULT_FIXTURE_GEOMETRY: Mapping[FixtureType, FixtureGeometry] = {
    FixtureType.PEG: FixtureGeometry(
        height_m=0.035, radius_m=0.010, slot_width_m=0.0, length_m=0.0
    ),
    FixtureType.C_CLIP: FixtureGeometry(
        height_m=0.030, radius_m=0.012, slot_width_m=0.007, length_m=0.0
    ),
    FixtureType.U_CLIP: FixtureGeometry(
        height_m=0.022, radius_m=0.010, slot_width_m=0.0065, length_m=0.024
    ),
    FixtureType.Y_CLIP: FixtureGeometry(
        height_m=0.022, radius_m=0.012, slot_width_m=0.0065, length_m=0.024
    ),
    FixtureType.CONNECTOR: FixtureGeometry(
        height_m=0.025, radius_m=0.012, slot_width_m=0.006, length_m=0.030
    ),
}


@dataclasses.dataclass(frozen=True)
class Fixture:
    """One fixture mounted in a hole.

    Attributes:
        id: the integer the route refers to; 0 is the connector F0.
        type: one of :class:`FixtureType`.
        hole: (i, j), 1-indexed hole column and row.
        yaw_deg: slot axis of a U/Y-clip, opening of a C-clip, cable exit of a connector
            (degrees, counter-clockwise from board +x). None for a peg.
    """

    id: int
    type: FixtureType
    hole: tuple[int, int]
    yaw_deg: float | None = None

    @property
    def yaw_rad(self) -> float:
        """The fixture's yaw in radians (0 for a peg)."""
        return math.radians(self.yaw_deg or 0.0)

    def with_(self, **changes: Any) -> Fixture:
        """A copy with some fields changed (``fixture.with_(hole=(3, 4))``)."""
        return dataclasses.replace(self, **changes)


# --------------------------------------------------------------------------------------
# Board parts


@dataclasses.dataclass(frozen=True)
class Grid:
    """The hole grid: ``nx`` columns (i) by ``ny`` rows (j), ``pitch_m`` apart."""

    nx: int = 30
    ny: int = 40
    pitch_m: float = 0.0125

    @property
    def size_m(self) -> tuple[float, float]:
        """Extent of the hole pattern (first to last hole) along x and y, metres."""
        return ((self.nx - 1) * self.pitch_m, (self.ny - 1) * self.pitch_m)

    def contains(self, hole: tuple[int, int]) -> bool:
        """Whether (i, j) is a hole of this grid (1-indexed)."""
        i, j = hole
        return 1 <= i <= self.nx and 1 <= j <= self.ny

    def xy_of_hole(self, hole: tuple[int, int]) -> npt.NDArray[np.float64]:
        """Board-frame (x, y) of hole (i, j) in metres."""
        i, j = hole
        return np.array([(i - 1) * self.pitch_m, (j - 1) * self.pitch_m])

    def nearest_hole(self, xy_board: npt.ArrayLike) -> tuple[int, int] | None:
        """The hole closest to a board-frame point, or None if the point is more than half a
        pitch outside the hole pattern (a click off the board)."""
        x, y = np.asarray(xy_board, dtype=float)[:2]
        fi = x / self.pitch_m + 1.0
        fj = y / self.pitch_m + 1.0
        if not (0.5 <= fi <= self.nx + 0.5 and 0.5 <= fj <= self.ny + 0.5):
            return None
        i = int(min(max(round(fi), 1), self.nx))
        j = int(min(max(round(fj), 1), self.ny))
        return (i, j)

    def holes_xy(self) -> npt.NDArray[np.float64]:
        """All hole centres, shape (nx·ny, 2), row-major in j then i."""
        ii, jj = np.meshgrid(np.arange(self.nx), np.arange(self.ny))
        return np.stack([ii.ravel() * self.pitch_m, jj.ravel() * self.pitch_m], axis=1).astype(
            np.float64
        )


@dataclasses.dataclass(frozen=True)
class Placement:
    """The board frame in the robot (YuMi base) frame: translation and yaw about z.

    The default puts a 30 × 40 board of 12.5 mm pitch in front of the robot, centred on its
    mid-plane (x ≈ 0.10–0.46 m, y ≈ ±0.24 m). The tool-down IK of the YuMi model reaches the
    board surface with any yaw up to x ≈ 0.42 m for |y| ≤ 0.2 m (right arm y ≤ 0.2 m, left
    arm mirrored), so fixtures in columns up to ~24 leave room for overshoot waypoints.
    """

    xyz_m: tuple[float, float, float] = (0.10, -0.24, 0.0)
    yaw_deg: float = 0.0

    @property
    def T_robot_board(self) -> npt.NDArray[np.float64]:
        """4×4 homogeneous transform taking board-frame points to the robot frame."""
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:3, 3] = self.xyz_m
        return T

    def robot_from_board(self, xyz_board: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Map board-frame points (…, 3) to the robot frame."""
        p = np.asarray(xyz_board, dtype=float)
        T = self.T_robot_board
        return p @ T[:3, :3].T + T[:3, 3]

    def board_from_robot(self, xyz_robot: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Map robot-frame points (…, 3) to the board frame."""
        p = np.asarray(xyz_robot, dtype=float)
        T = self.T_robot_board
        return (p - T[:3, 3]) @ T[:3, :3]


@dataclasses.dataclass(frozen=True)
class Workspace:
    """Where the grippers may go, as a box in the robot frame (metres).

    The defaults are the region where the YuMi model's tool-down IK reaches the mounting
    surface at every yaw for at least one arm (a sweep of ``yumi_kinematics.solve_ik`` at
    z = 0 and 0.06 m: x 0.10–0.42 m over |y| ≤ 0.4 m, thinning out to x ≈ 0.46 m near
    y = 0), so a waypoint inside the box is one an arm can actually take.
    z is measured in the robot frame; the board top is at the placement's z.
    """

    x_m: tuple[float, float] = (0.06, 0.46)
    y_m: tuple[float, float] = (-0.46, 0.46)
    z_m: tuple[float, float] = (0.0, 0.30)

    def contains_robot(self, xyz_robot: npt.ArrayLike, tol_m: float = 1e-9) -> bool:
        """Whether a robot-frame point lies inside the box."""
        x, y, z = np.asarray(xyz_robot, dtype=float)[:3]
        return (
            self.x_m[0] - tol_m <= x <= self.x_m[1] + tol_m
            and self.y_m[0] - tol_m <= y <= self.y_m[1] + tol_m
            and self.z_m[0] - tol_m <= z <= self.z_m[1] + tol_m
        )


@dataclasses.dataclass(frozen=True)
class CableSpec:
    """The cable: total length and radius, metres."""

    length_m: float = 1.5
    radius_m: float = 0.0025


Matrix3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


@dataclasses.dataclass(frozen=True)
class Camera:
    """The overhead camera's view of the planar board.

    Attributes:
        H_pixel_from_board: 3×3 homography mapping board-frame metres (x, y, 1) to pixels
            (u, v, 1), up to scale.
        image_size_px: (width, height) of the images this calibration is for, if known.
        K: 3×3 intrinsics, when known.
        T_cam_board: 4×4 pose of the board frame in the camera frame, when known.
        reprojection_error_px: RMS error of the fit that produced H, when it was fitted.
    """

    H_pixel_from_board: Matrix3
    image_size_px: tuple[int, int] | None = None
    K: Matrix3 | None = None
    T_cam_board: tuple[tuple[float, ...], ...] | None = None
    reprojection_error_px: float | None = None

    @property
    def H(self) -> npt.NDArray[np.float64]:
        """The homography as a NumPy array."""
        return np.asarray(self.H_pixel_from_board, dtype=np.float64)

    def pixel_from_board(self, xy_board: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Project board-frame points (…, 2) in metres to pixels (…, 2)."""
        return _apply_homography(self.H, xy_board)

    def board_from_pixel(self, uv: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Back-project pixels (…, 2) to board-frame points (…, 2) on the plane z = 0."""
        return _apply_homography(np.linalg.inv(self.H).astype(np.float64), uv)


def _apply_homography(H: npt.NDArray[np.float64], pts: npt.ArrayLike) -> npt.NDArray[np.float64]:
    p = np.asarray(pts, dtype=float)
    flat = p.reshape(-1, 2)
    hom = np.concatenate([flat, np.ones((len(flat), 1))], axis=1) @ H.T
    out = hom[:, :2] / hom[:, 2:3]
    return out.reshape(p.shape)


# --------------------------------------------------------------------------------------
# Arrangement


@dataclasses.dataclass(frozen=True)
class Arrangement:
    """The fixtures on a board (the paper's A), kept sorted by id.

    Invariants (checked on construction): ids are unique and non-negative, no two fixtures
    share a hole, fixture 0 exists and is a connector (F0, where the cable is fixed).
    Holes are checked against a grid by :class:`Board`.
    """

    fixtures: tuple[Fixture, ...]

    def __post_init__(self) -> None:
        ordered = tuple(sorted(self.fixtures, key=lambda f: f.id))
        object.__setattr__(self, "fixtures", ordered)
        seen_ids: set[int] = set()
        seen_holes: dict[tuple[int, int], int] = {}
        for k, f in enumerate(ordered):
            if f.id < 0:
                raise BoardError(f"fixtures[{k}].id: {f.id} is negative; ids are 0, 1, 2, …")
            if f.id in seen_ids:
                raise BoardError(f"fixtures: id {f.id} is used twice; give each fixture its own id")
            seen_ids.add(f.id)
            if f.hole in seen_holes:
                raise BoardError(
                    f"fixtures: fixtures {seen_holes[f.hole]} and {f.id} share hole "
                    f"{list(f.hole)}; one fixture per hole"
                )
            seen_holes[f.hole] = f.id
            if f.type is FixtureType.PEG and f.yaw_deg is not None:
                raise BoardError(f"fixtures[id={f.id}].yaw_deg: a peg is round and takes no yaw")
        if 0 not in seen_ids:
            raise BoardError(
                "fixtures: there is no fixture 0; fixture 0 is the connector F0 where the cable is fixed"
            )
        f0 = self.by_id(0)
        if f0.type is not FixtureType.CONNECTOR:
            raise BoardError(
                f"fixtures[id=0].type: fixture 0 is a {f0.type.value}, but it must be a connector (F0)"
            )

    def __iter__(self) -> Iterator[Fixture]:
        return iter(self.fixtures)

    def __len__(self) -> int:
        return len(self.fixtures)

    @functools.cached_property
    def _by_id(self) -> dict[int, Fixture]:
        # An index, so that by_id and `in` are O(1): the planner and eq. 8 look up every
        # route item, and a linear scan made a 1000-fixture route quadratic.
        return {f.id: f for f in self.fixtures}

    def __contains__(self, fixture_id: object) -> bool:
        try:
            return fixture_id in self._by_id
        except TypeError:  # unhashable: no fixture has it as an id
            return False

    def by_id(self, fixture_id: int) -> Fixture:
        """The fixture with this id; KeyError if there is none."""
        try:
            return self._by_id[fixture_id]
        except KeyError:
            raise KeyError(fixture_id) from None

    @property
    def ids(self) -> tuple[int, ...]:
        """All fixture ids, ascending."""
        return tuple(f.id for f in self.fixtures)

    def at_hole(self, hole: tuple[int, int]) -> Fixture | None:
        """The fixture in a hole, if any."""
        for f in self.fixtures:
            if f.hole == hole:
                return f
        return None

    def next_id(self) -> int:
        """The smallest unused id (for a new fixture)."""
        used = set(self.ids)
        k = 0
        while k in used:
            k += 1
        return k

    def replace(self, fixture: Fixture) -> Arrangement:
        """A copy with the fixture of the same id replaced (or added)."""
        return Arrangement((*(f for f in self.fixtures if f.id != fixture.id), fixture))

    def without(self, fixture_id: int) -> Arrangement:
        """A copy without one fixture."""
        return Arrangement(tuple(f for f in self.fixtures if f.id != fixture_id))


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
            offending item. The rules (DESIGN.md): starts at 0; every id exists; no two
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


# --------------------------------------------------------------------------------------
# Board


@dataclasses.dataclass(frozen=True)
class Board:
    """A board: grid, fixtures, placement, cable, camera, image and named routes.

    ``routes`` maps a name to route text; every text parses against ``fixtures`` (checked on
    construction). ``source_dir`` is where the board file was read from (used to resolve
    ``image``); it is not part of the board's value.
    """

    name: str
    grid: Grid
    fixtures: Arrangement
    placement: Placement = Placement()
    cable: CableSpec = CableSpec()
    image: str | None = None
    camera: Camera | None = None
    routes: Mapping[str, str] = dataclasses.field(default_factory=dict)
    fixture_geometry: Mapping[FixtureType, FixtureGeometry] = dataclasses.field(
        default_factory=lambda: dict(DEFAULT_FIXTURE_GEOMETRY)
    )
    workspace: Workspace = Workspace()
    source_dir: Path | None = dataclasses.field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        for f in self.fixtures:
            if not self.grid.contains(f.hole):
                raise BoardError(
                    f"fixtures[id={f.id}].hole: {list(f.hole)} is off the {self.grid.nx}×{self.grid.ny} "
                    f"grid; holes run from [1, 1] to [{self.grid.nx}, {self.grid.ny}]"
                )
        for name, text in self.routes.items():
            try:
                parse_route(text, self.fixtures)
            except RouteError as err:
                raise BoardError(f"routes.{name}: {err}") from None
        geometry = dict(DEFAULT_FIXTURE_GEOMETRY)
        geometry.update(self.fixture_geometry)
        object.__setattr__(self, "fixture_geometry", geometry)
        object.__setattr__(self, "routes", dict(self.routes))

    # -- geometry -------------------------------------------------------------------

    def xy_of(self, fixture_id: int) -> npt.NDArray[np.float64]:
        """Board-frame (x, y) of a fixture's hole, metres."""
        return self.grid.xy_of_hole(self.fixtures.by_id(fixture_id).hole)

    def geometry_of(self, fixture_id: int) -> FixtureGeometry:
        """Size parameters of a fixture (from its type)."""
        return self.fixture_geometry[self.fixtures.by_id(fixture_id).type]

    def in_reach(self, xyz_board: npt.ArrayLike) -> bool:
        """Whether a board-frame point is inside the robot's workspace box."""
        return self.workspace.contains_robot(self.placement.robot_from_board(xyz_board))

    # -- routes ---------------------------------------------------------------------

    def route(self, text_or_name: str | None = None) -> Route:
        """Parse a route: a name from ``routes``, a route text, or None for "default".

        Raises:
            RouteError: the text breaks a grammar rule, or no route of that name exists.
        """
        if text_or_name is None:
            if "default" not in self.routes:
                raise RouteError(
                    f"board '{self.name}' has no default route; give one with --route, e.g. {_ROUTE_EXAMPLE}"
                )
            return parse_route(self.routes["default"], self.fixtures)
        if text_or_name in self.routes:
            return parse_route(self.routes[text_or_name], self.fixtures)
        return parse_route(text_or_name, self.fixtures)

    def image_path(self) -> Path | None:
        """Absolute path of the overhead image, resolved against the board file's folder."""
        if self.image is None:
            return None
        p = Path(self.image)
        if not p.is_absolute() and self.source_dir is not None:
            p = self.source_dir / p
        return p

    def with_(self, **changes: Any) -> Board:
        """A copy with some fields changed; the copy is validated again."""
        return dataclasses.replace(self, **changes)


# --------------------------------------------------------------------------------------
# Board file: pydantic models at the edge


_StrictFloat = Annotated[float, pydantic.Field(allow_inf_nan=False)]


class _Model(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, strict=False)


class _GridModel(_Model):
    nx: int = pydantic.Field(ge=2, le=500, description="number of hole columns (i)")
    ny: int = pydantic.Field(ge=2, le=500, description="number of hole rows (j)")
    pitch_m: _StrictFloat = pydantic.Field(gt=0.0, le=0.2, description="hole spacing, metres")


class _PlacementModel(_Model):
    xyz_m: tuple[_StrictFloat, _StrictFloat, _StrictFloat] = pydantic.Field(
        description="board-frame origin in the robot frame, metres"
    )
    yaw_deg: _StrictFloat = pydantic.Field(description="board x axis from robot x, degrees CCW")


class _CableModel(_Model):
    length_m: _StrictFloat = pydantic.Field(gt=0.05, le=20.0)
    radius_m: _StrictFloat = pydantic.Field(gt=0.0, le=0.05)


_Row3 = tuple[_StrictFloat, _StrictFloat, _StrictFloat]
_Row4 = tuple[_StrictFloat, _StrictFloat, _StrictFloat, _StrictFloat]


class _CameraModel(_Model):
    H_pixel_from_board: tuple[_Row3, _Row3, _Row3] = pydantic.Field(
        description="3x3 homography, board metres (x, y, 1) to pixels (u, v, 1)"
    )
    image_size_px: tuple[int, int] | None = None
    K: tuple[_Row3, _Row3, _Row3] | None = None
    T_cam_board: tuple[_Row4, _Row4, _Row4, _Row4] | None = None
    reprojection_error_px: _StrictFloat | None = None


class _FixtureModel(_Model):
    id: int = pydantic.Field(ge=0)
    type: Literal["peg", "c_clip", "u_clip", "y_clip", "connector"]
    hole: tuple[int, int] = pydantic.Field(description="(i, j), 1-indexed")
    yaw_deg: _StrictFloat | None = None


class _GeometryModel(_Model):
    height_m: _StrictFloat | None = pydantic.Field(default=None, gt=0.0, le=0.3)
    radius_m: _StrictFloat | None = pydantic.Field(default=None, gt=0.0, le=0.1)
    slot_width_m: _StrictFloat | None = pydantic.Field(default=None, ge=0.0, le=0.1)
    length_m: _StrictFloat | None = pydantic.Field(default=None, ge=0.0, le=0.3)


class _WorkspaceModel(_Model):
    x_m: tuple[_StrictFloat, _StrictFloat]
    y_m: tuple[_StrictFloat, _StrictFloat]
    z_m: tuple[_StrictFloat, _StrictFloat]


class _BoardModel(_Model):
    schema_: Literal["craft_ui.board/1"] = pydantic.Field(alias="schema")
    name: str = pydantic.Field(min_length=1, max_length=200)
    grid: _GridModel
    placement: _PlacementModel | None = None
    cable: _CableModel | None = None
    image: str | None = None
    camera: _CameraModel | None = None
    fixtures: list[_FixtureModel]
    routes: dict[str, str] = pydantic.Field(default_factory=dict)
    fixture_geometry: (
        dict[Literal["peg", "c_clip", "u_clip", "y_clip", "connector"], _GeometryModel] | None
    ) = None
    workspace: _WorkspaceModel | None = None

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


def _loc_text(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            if part == "schema_":
                part = "schema"
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def _field_names(model: type[pydantic.BaseModel]) -> list[str]:
    return [(f.alias or name) for name, f in model.model_fields.items()]


def _model_at(loc: tuple[int | str, ...]) -> type[pydantic.BaseModel] | None:
    """The pydantic model that the location's last part is a field of (for error hints)."""
    model: Any = _BoardModel
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        fields = getattr(model, "model_fields", {})
        if part not in fields:
            return None
        ann = fields[part].annotation
        model = next(
            (
                a
                for a in _flatten_annotation(ann)
                if isinstance(a, type) and issubclass(a, pydantic.BaseModel)
            ),
            None,
        )
        if model is None:
            return None
    return model


def _flatten_annotation(ann: Any) -> Iterable[Any]:
    args = getattr(ann, "__args__", None)
    if not args:
        yield ann
        return
    for a in args:
        yield from _flatten_annotation(a)


def _format_validation_error(err: pydantic.ValidationError) -> str:
    e = err.errors(include_url=False)[0]
    loc = tuple(e["loc"])
    where = _loc_text(loc)
    kind = e["type"]
    value = e.get("input")
    if kind == "extra_forbidden":
        model = _model_at(loc)
        options = f"; valid fields: {', '.join(_field_names(model))}" if model else ""
        return f"{where}: unknown field{options}"
    if kind == "missing":
        return f"{where}: required field is missing"
    if kind == "literal_error":
        expected = e.get("ctx", {}).get("expected", "")
        return f"{where}: {json.dumps(value)} is not valid; valid options: {expected}"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        return f"{where}: {value!r} is out of range ({e['msg'].lower()})"
    if kind == "finite_number":
        return f"{where}: must be a finite number, not {value!r}"
    return f"{where}: {e['msg']} (got {json.dumps(value, default=str)[:60]})"


def board_from_dict(data: Any, *, source_dir: Path | None = None) -> Board:
    """Validate a parsed board file and convert it to a :class:`Board`.

    Raises:
        BoardError: one line naming the offending field and, where it applies, the valid
            options or range.
    """
    if not isinstance(data, dict):
        raise BoardError(f"board file must hold a JSON object, not {type(data).__name__}")
    schema = data.get("schema")
    if schema != BOARD_SCHEMA:
        raise BoardError(
            f"schema: {json.dumps(schema)} is not supported; valid options: '{BOARD_SCHEMA}'"
            if schema is not None
            else f"schema: required field is missing; set it to '{BOARD_SCHEMA}'"
        )
    try:
        m = _BoardModel.model_validate(data)
    except pydantic.ValidationError as err:
        raise BoardError(_format_validation_error(err)) from None
    fixtures = tuple(
        Fixture(
            id=f.id,
            type=FixtureType(f.type),
            hole=(f.hole[0], f.hole[1]),
            yaw_deg=(f.yaw_deg if f.yaw_deg is not None else (0.0 if f.type != "peg" else None)),
        )
        for f in m.fixtures
    )
    geometry = dict(DEFAULT_FIXTURE_GEOMETRY)
    for type_name, g in (m.fixture_geometry or {}).items():
        t = FixtureType(type_name)
        geometry[t] = dataclasses.replace(
            geometry[t], **{k: v for k, v in g.model_dump().items() if v is not None}
        )
    return Board(
        name=m.name,
        grid=Grid(m.grid.nx, m.grid.ny, m.grid.pitch_m),
        fixtures=Arrangement(fixtures),
        placement=(
            Placement(m.placement.xyz_m, m.placement.yaw_deg) if m.placement else Placement()
        ),
        cable=CableSpec(m.cable.length_m, m.cable.radius_m) if m.cable else CableSpec(),
        image=m.image,
        camera=(
            Camera(
                H_pixel_from_board=m.camera.H_pixel_from_board,
                image_size_px=m.camera.image_size_px,
                K=m.camera.K,
                T_cam_board=m.camera.T_cam_board,
                reprojection_error_px=m.camera.reprojection_error_px,
            )
            if m.camera
            else None
        ),
        routes=dict(m.routes),
        fixture_geometry=geometry,
        workspace=(
            Workspace(m.workspace.x_m, m.workspace.y_m, m.workspace.z_m)
            if m.workspace
            else Workspace()
        ),
        source_dir=source_dir,
    )


def board_to_dict(board: Board) -> dict[str, Any]:
    """The board file content for a board (``board_from_dict(board_to_dict(b)) == b``).

    Defaults are written out explicitly, so a file saved by the app is self-describing;
    the fixture geometry is written only where it differs from the defaults.
    """
    out: dict[str, Any] = {
        "schema": BOARD_SCHEMA,
        "name": board.name,
        "grid": {"nx": board.grid.nx, "ny": board.grid.ny, "pitch_m": board.grid.pitch_m},
        "placement": {
            "xyz_m": [float(v) for v in board.placement.xyz_m],
            "yaw_deg": float(board.placement.yaw_deg),
        },
        "cable": {"length_m": board.cable.length_m, "radius_m": board.cable.radius_m},
    }
    if board.image is not None:
        out["image"] = board.image
    if board.camera is not None:
        cam: dict[str, Any] = {
            "H_pixel_from_board": [list(r) for r in board.camera.H_pixel_from_board]
        }
        if board.camera.image_size_px is not None:
            cam["image_size_px"] = list(board.camera.image_size_px)
        if board.camera.K is not None:
            cam["K"] = [list(r) for r in board.camera.K]
        if board.camera.T_cam_board is not None:
            cam["T_cam_board"] = [list(r) for r in board.camera.T_cam_board]
        if board.camera.reprojection_error_px is not None:
            cam["reprojection_error_px"] = board.camera.reprojection_error_px
        out["camera"] = cam
    fixtures = []
    for f in board.fixtures:
        d: dict[str, Any] = {"id": f.id, "type": f.type.value, "hole": list(f.hole)}
        if f.yaw_deg is not None:
            d["yaw_deg"] = float(f.yaw_deg)
        fixtures.append(d)
    out["fixtures"] = fixtures
    out["routes"] = dict(board.routes)
    changed = {
        t.value: {
            k: v
            for k, v in dataclasses.asdict(g).items()
            if v != getattr(DEFAULT_FIXTURE_GEOMETRY[t], k)
        }
        for t, g in board.fixture_geometry.items()
        if g != DEFAULT_FIXTURE_GEOMETRY[t]
    }
    if changed:
        out["fixture_geometry"] = changed
    if board.workspace != Workspace():
        out["workspace"] = {
            "x_m": list(board.workspace.x_m),
            "y_m": list(board.workspace.y_m),
            "z_m": list(board.workspace.z_m),
        }
    return out


def board_to_json(board: Board) -> str:
    """The board file text: one top-level field per line, one fixture per line, a trailing
    newline (diff-friendly and still readable)."""
    d = board_to_dict(board)
    lines = []
    for key, value in d.items():
        if key == "fixtures":
            body = ",\n".join("    " + json.dumps(f) for f in value)
            lines.append(f'  "fixtures": [\n{body}\n  ]')
        else:
            lines.append(f"  {json.dumps(key)}: {json.dumps(value)}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


def board_json_schema() -> dict[str, Any]:
    """JSON Schema of the board file ``craft_ui.board/1``."""
    schema = _BoardModel.model_json_schema(by_alias=True)
    schema["$id"] = "https://craft-ui.invalid/schemas/craft_ui.board-1.json"
    schema["title"] = "craft_ui board file (craft_ui.board/1)"
    return schema


def static_boards_dir() -> Path:
    """The folder of ready-made boards: the repo's ``static_boards/`` in a checkout, or the
    copy shipped inside the installed package."""
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / "static_boards", here / "static_boards"):
        if candidate.is_dir():
            return candidate
    return here.parent / "static_boards"


DEFAULT_BOARD_NAME = "demo_tier2"
"""The board ``craft-ui serve`` and the other commands open when no BOARD is given."""


def static_board_names() -> list[str]:
    """Names of the boards in ``static_boards/``."""
    root = static_boards_dir()
    return sorted(p.parent.name for p in root.glob("*/board.json"))


def resolve_board_path(board: str | os.PathLike[str] | None) -> Path:
    """Turn a BOARD argument (path to board.json, a folder, a static board name, or None for
    the default board) into a board.json path.

    Raises:
        BoardError: no such file or board name (the message lists the names).
    """
    if board is None:
        board = DEFAULT_BOARD_NAME
    p = Path(board)
    if p.is_dir() and (p / "board.json").is_file():
        return p / "board.json"
    if p.is_file():
        return p
    named = static_boards_dir() / str(board) / "board.json"
    if named.is_file():
        return named
    if p.suffix == ".json" or os.sep in str(board):
        raise BoardError(f"board file {str(board)!r} does not exist; give a path to a board.json")
    names = ", ".join(static_board_names()) or "(none)"
    raise BoardError(f"unknown board {str(board)!r}; give a board.json path or one of: {names}")


def load_board(board: str | os.PathLike[str] | None = None) -> Board:
    """Read and validate a board file (path, folder, static board name, or None = default).

    Raises:
        BoardError: unreadable file, invalid JSON (with line and column), or invalid content.
    """
    path = resolve_board_path(board)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise BoardError(f"cannot read board file {str(path)!r}: {err}") from None
    return board_from_text(text, source_dir=path.parent.resolve(), origin=str(path))


def board_from_text(
    text: str, *, source_dir: Path | None = None, origin: str = "board file"
) -> Board:
    """Parse board file text (see :func:`load_board`)."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise BoardError(
            f"{origin} is not valid JSON: {err.msg} at line {err.lineno}, column {err.colno}"
        ) from None
    try:
        return board_from_dict(data, source_dir=source_dir)
    except BoardError as err:
        raise BoardError(f"{origin}: {err}") from None


def write_atomic(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``path``, flush it to disk, then rename it
    over ``path``: a crash mid-write never leaves a truncated file."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def save_board(board: Board, path: str | os.PathLike[str]) -> Path:
    """Write a board file atomically (:func:`write_atomic`)."""
    return write_atomic(path, board_to_json(board).encode("utf-8"))
