"""Domain types of a cable-routing board: fixtures, the hole grid, the placement in front of
the robot, the reach box, the cable, the overhead camera, the arrangement A and the
:class:`Board` that holds them.

Everything here is plain immutable data in SI units (metres, radians); degrees appear
only in the file and are named so (``yaw_deg``).

Frames (docs/contracts.md): the board frame has its origin at hole (1, 1), x along
increasing hole column i, y along increasing hole row j, z up, the board top at z = 0.
Hole (i, j) is at ((i-1)·pitch, (j-1)·pitch, 0).
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from craft_ui.board.route import _ROUTE_EXAMPLE, Route, parse_route
from craft_ui.errors import BoardError, RouteError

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
