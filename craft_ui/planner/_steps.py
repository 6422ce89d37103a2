"""What the CRAFT and baseline planners share: the route's stops, the reach check, the
initial grasps on the traced cable, the choice of the lead arm, and a step writer that
tracks both arms and refuses every waypoint below the board or out of reach.

Plain floats instead of small NumPy arrays: the planner handles a few 2-D points per step,
where ``math`` is ten times faster than array arithmetic (``craft_ui.bench.plan_speed``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from craft_ui import geometry
from craft_ui.board import Z0_M, Board, Fixture, FixtureGeometry, Route, Workspace
from craft_ui.errors import PlanError
from craft_ui.geometry import Grasp, grasp_on_polyline, polyline_length, wrap_pi
from craft_ui.planner.arm_reach import arm_reaches
from craft_ui.planner.difficulty import Difficulty
from craft_ui.planner.hold import with_hold_turns
from craft_ui.planner.params import PlannerParams
from craft_ui.planner.plan import Action, Arm, LookLine, Plan, Pose, Primitive, Step

XY = tuple[float, float]


# --------------------------------------------------------------------------------------
# Small planar helpers


def dist(a: XY, b: XY) -> float:
    return math.hypot(b[0] - a[0], b[1] - a[1])


def unit_from(a: XY, b: XY, fallback: XY = (1.0, 0.0)) -> XY:
    """unit(b − a), or ``fallback`` when a = b."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = math.hypot(dx, dy)
    return (dx / n, dy / n) if n > 0.0 else fallback


def along(p: XY, direction: XY, length: float) -> XY:
    return (p[0] + length * direction[0], p[1] + length * direction[1])


def heading(v: XY) -> float:
    return math.atan2(v[1], v[0])


def heading_from(a: XY, b: XY, fallback: float = 0.0) -> float:
    """Direction of b − a (the cable from a to b), or ``fallback`` when a = b."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    return math.atan2(dy, dx) if (dx or dy) else fallback


# --------------------------------------------------------------------------------------
# The route, resolved against the board once


@dataclasses.dataclass(frozen=True)
class Stop:
    """One route item with what the planner needs of its fixture.

    Attributes:
        k: route index (0 = F0).
        fixture: the fixture.
        xy: board-frame position of its hole, metres.
        sign: +1 clockwise, -1 counter-clockwise, 0 unsigned.
        geometry: h, r, slot size of its type.
        turn_deg: θ_r of eq. 8 at this item (0 for the first and the last).
    """

    k: int
    fixture: Fixture
    xy: XY
    sign: int
    geometry: FixtureGeometry
    turn_deg: float

    @property
    def where(self) -> str:
        """How an error names this item: "fixture 3 (peg, route item 2)"."""
        return f"fixture {self.fixture.id} ({self.fixture.type.label}, route item {self.k})"


def route_stops(board: Board, route: Route, diff: Difficulty) -> list[Stop]:
    """The route's items resolved against the board (one dictionary, no per-item scans).

    Raises:
        PlanError: the route has only F0, or names a fixture the board lacks.
    """
    if len(route.items) < 2:
        raise PlanError("nothing to route after F0: add fixtures to the route, e.g. 0, +1")
    by_id = {f.id: f for f in board.fixtures}
    pitch = board.grid.pitch_m
    stops = []
    for k, it in enumerate(route.items):
        f = by_id.get(it.fixture_id)
        if f is None:
            raise PlanError(f"route item {k}: there is no fixture {it.fixture_id} on this board")
        xy = ((f.hole[0] - 1) * pitch, (f.hole[1] - 1) * pitch)
        stops.append(
            Stop(k, f, xy, it.sign, board.fixture_geometry[f.type], diff.turning_per_item_deg[k])
        )
    return stops


def travel_height(board: Board, params: PlannerParams) -> float:
    """z of free moves (approach, retreat): ω times the tallest fixture type on the board."""
    types = {f.type for f in board.fixtures}
    return Z0_M + params.omega * max(board.fixture_geometry[t].height_m for t in types)


# --------------------------------------------------------------------------------------
# Reach


class Reach:
    """``Board.in_reach`` for many points: the board → robot transform computed once.

    Points on the box's boundary count as outside (``Board.in_reach`` admits 1e-9 more), so
    every waypoint this accepts is accepted there too, whatever the round-off.
    """

    def __init__(self, board: Board) -> None:
        yaw = math.radians(board.placement.yaw_deg)
        self._yaw = yaw
        self._c, self._s = math.cos(yaw), math.sin(yaw)
        self._t = tuple(float(v) for v in board.placement.xyz_m)
        ws = board.workspace
        self._box = (ws.x_m, ws.y_m, ws.z_m)

    def robot_xy(self, x: float, y: float) -> tuple[float, float]:
        """Robot-frame (x, y) of a board-frame point."""
        return self._c * x - self._s * y + self._t[0], self._s * x + self._c * y + self._t[1]

    def robot_y(self, x: float, y: float) -> float:
        """Robot-frame y of a board-frame point (which arm's side it is on)."""
        return self.robot_xy(x, y)[1]

    def contains(self, x: float, y: float, z: float) -> bool:
        (x0, x1), (y0, y1), (z0, z1) = self._box
        xr, yr = self.robot_xy(x, y)
        zr = z + self._t[2]
        return x0 < xr < x1 and y0 < yr < y1 and z0 <= zr < z1

    def arm_reaches(self, arm: Arm, x: float, y: float, z: float, yaw: float) -> bool:
        """Whether ``arm`` may reach the board-frame tool-down pose with the jaws at
        ``yaw`` (:func:`craft_ui.planner.arm_reach.arm_reaches`)."""
        xr, yr = self.robot_xy(x, y)
        return arm_reaches(arm, xr, yr, z + self._t[2], yaw + self._yaw)

    def arm_contains(self, arm: Arm, x: float, y: float, z: float) -> bool:
        """:meth:`contains`, and on ``arm``'s side of the robot or no further past its
        mid-plane than :func:`arm_reach_across_m` there."""
        if not self.contains(x, y, z):
            return False
        xr, yr = self.robot_xy(x, y)
        past = -yr if arm == "left" else yr
        return past < arm_reach_across_m(xr)


def arm_reach_across_m(x_robot_m: float) -> float:
    """How far one YuMi arm reaches past the robot's mid-plane (y = 0) into the other arm's
    half, tool down at every yaw, at robot-frame x: 0.18 m out to x = 0.25 m, narrowing to
    0.10 m at x = 0.42 m. From a sweep of ``yumi_kinematics.solve_ik`` on the board plane
    (each arm took every yaw to 0.20 m across at x ≤ 0.25 m, 0.15 m at 0.35 m, 0.10 m at
    0.42 m, and none 5 cm further), a little inside it."""
    return min(0.18, max(0.05, 0.18 - 0.47 * (x_robot_m - 0.25)))


def lead_arm_for(reach: Reach, xy: XY) -> Arm:
    """The arm whose half of the workspace holds ``xy``: the YuMi's right arm works the
    robot's −y half, the left arm the +y half (y = 0 goes to the right arm)."""
    return "right" if reach.robot_y(*xy) <= 0.0 else "left"


def gripper_sign(arm: Arm) -> int:
    """sign(gripper) of eq. 6: +1 for the right arm, −1 for the left."""
    return 1 if arm == "right" else -1


# --------------------------------------------------------------------------------------
# The traced cable


def as_polyline(initial_cable: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """The traced cable as an (N, 2) float array.

    Raises:
        PlanError: not an (N ≥ 2, 2) array of finite numbers.
    """
    try:
        p = np.asarray(initial_cable, dtype=np.float64)
    except (TypeError, ValueError):
        raise PlanError("initial_cable must be an (N, 2) array of board-frame points") from None
    if p.ndim != 2 or p.shape[0] < 2 or p.shape[1] < 2 or not np.all(np.isfinite(p[:, :2])):
        raise PlanError(
            f"initial_cable must be an (N ≥ 2, 2) array of finite board-frame points, "
            f"not shape {p.shape}"
        )
    return p[:, :2]


def grasp_on_cable(cable: npt.NDArray[np.float64], arc_m: float, who: str) -> Grasp:
    """The grasp ``arc_m`` along the traced cable from F0 (IV-B.1), across it.

    Raises:
        PlanError: the traced cable is shorter than ``arc_m``.
    """
    length = polyline_length(cable)
    if arc_m > length + 1e-9:
        raise PlanError(
            f"{who} grasps the cable {arc_m:.3f} m from F0, but the traced cable is only "
            f"{length:.3f} m long"
        )
    return grasp_on_polyline(cable, arc_m)


def initial_midpoint(stops: list[Stop]) -> tuple[XY, float]:
    """M of :func:`craft_ui.geometry.initial_midpoint` for the route's F0 and F1."""
    return geometry.initial_midpoint(stops[0].xy, stops[1].xy, stops[0].geometry.height_m)


def initial_grasps(
    stops: list[Stop],
    cable: npt.NDArray[np.float64],
    reachable: Callable[[XY], bool] = lambda xy: True,
) -> tuple[Grasp, Grasp]:
    """G_F's and G_L's grasps on the traced cable, at the arcs of
    :func:`craft_ui.geometry.initial_grasp_arcs` (the one rule, which the perception
    layer's trace reports too).

    Raises:
        PlanError: the traced cable is too short for either.
    """
    f2 = stops[2].xy if len(stops) > 2 else None
    arc_f, arc_l = geometry.initial_grasp_arcs(
        stops[0].xy, stops[1].xy, f2, stops[0].geometry.height_m, cable, reachable
    )
    # G_L past a cable that ends short of it, or one out of reach, is named by the checks
    # that follow (here, or the step writer's for the waypoint).
    return grasp_on_cable(cable, arc_f, "G_F"), grasp_on_cable(cable, arc_l, "G_L")


# --------------------------------------------------------------------------------------
# Step writer


class StepWriter:
    """Appends steps for both arms, tracking each arm's pose and whether it holds the cable.

    Every pose is checked on the way in: z ≥ z0, inside the reach envelope and, with
    ``per_arm``, reached by the arm that takes it at its yaw (:mod:`~craft_ui.planner.arm_reach`);
    a failure raises :class:`PlanError` naming the current route item's fixture.
    """

    def __init__(
        self, board: Board, params: PlannerParams, stops: list[Stop], *, per_arm: bool = True
    ) -> None:
        self.params = params
        # The arms' table describes the YuMi as the default workspace box does; a board
        # that sets its own box (another robot mount, a test rig) is held to that alone.
        self.per_arm = per_arm and board.workspace == Workspace()
        self.reach = Reach(board)
        self.z_travel = travel_height(board, params)
        self.lead: Arm = lead_arm_for(self.reach, stops[1].xy)
        # The leader; initially the arm on F1's side of the robot.
        self.steps: list[Step] = []
        self.pose: dict[Arm, Pose | None] = {"left": None, "right": None}
        self.holding: dict[Arm, bool] = {"left": False, "right": False}
        self.notes: list[str] = []
        self._stop: Stop | None = None
        self._primitive: Primitive = "initial"

    @property
    def follow(self) -> Arm:
        return "left" if self.lead == "right" else "right"

    def working_on(self, stop: Stop, primitive: Primitive) -> None:
        """Set the route item and primitive of the steps that follow."""
        self._stop = stop
        self._primitive = primitive

    @property
    def stop(self) -> Stop:
        assert self._stop is not None, "working_on() first"
        return self._stop

    def in_reach(self, x: float, y: float, z: float) -> bool:
        return z >= Z0_M and self.reach.contains(x, y, z)

    def reaches(self, arm: Arm, x: float, y: float, z: float, yaw: float) -> bool:
        """:meth:`in_reach`, and ``arm`` reaches the pose with its jaws at ``yaw``."""
        return self.in_reach(x, y, z) and (
            not self.per_arm or self.reach.arm_reaches(arm, x, y, z, yaw)
        )

    def graspable(self, xy: XY) -> bool:
        """Whether a grasp there is in reach: on the board and at the travel height."""
        return self.in_reach(xy[0], xy[1], Z0_M) and self.in_reach(xy[0], xy[1], self.z_travel)

    def add(
        self,
        arm: Arm,
        phase: str,
        action: Action,
        x: float,
        y: float,
        z: float,
        yaw: float,
        speed: float,
        *,
        holds_yaw: bool = False,
        from_end_m: float | None = None,
        look_line_m: LookLine | None = None,
    ) -> None:
        stop = self.stop
        # Each waypoint against the arm that takes it, at its yaw: the envelope box holds
        # both arms' halves, and an arm sent across into the other's half reaches some yaws
        # there and not others (a follower's initial grasp 0.25 m across failed its IK).
        if not self.reaches(arm, x, y, z, yaw):
            where = (
                "below the board"
                if z < Z0_M
                else "outside the robot's reach"
                if not self.in_reach(x, y, z)
                else f"outside the {arm} arm's reach with the jaws at {math.degrees(yaw):.0f}°"
            )
            raise PlanError(
                f"{stop.where}: the {arm} gripper's {phase} waypoint "
                f"({x:.3f}, {y:.3f}, {z:.3f}) m is {where}; move the fixture away from the "
                f"edge of the reach envelope (or change the board placement)"
            )
        pose = Pose(x, y, z, wrap_pi(yaw))
        self.steps.append(
            Step(
                index=len(self.steps),
                arm=arm,
                role="lead" if arm == self.lead else "follow",
                primitive=self._primitive,
                fixture=stop.fixture.id,
                item=stop.k,
                phase=phase,
                action=action,
                pose=pose,
                speed_m_s=speed,
                sign=stop.sign,
                holds_yaw=holds_yaw,
                from_end_m=from_end_m,
                look_line_m=look_line_m,
            )
        )
        self.pose[arm] = pose

    def act(
        self,
        arm: Arm,
        phase: str,
        action: Action,
        *,
        from_end_m: float | None = None,
        look_line_m: LookLine | None = None,
    ) -> None:
        """An action in place (``cage``, ``grip``, ``release``)."""
        p = self.pose[arm]
        assert p is not None, f"the {arm} arm has no pose yet"
        v = self.params.approach_speed_m_s
        self.add(
            arm,
            phase,
            action,
            p.x_m,
            p.y_m,
            p.z_m,
            p.yaw_rad,
            v,
            from_end_m=from_end_m,
            look_line_m=look_line_m,
        )
        if action in ("cage", "grip"):
            self.holding[arm] = True
        elif action == "release":
            self.holding[arm] = False

    def grasp(
        self,
        arm: Arm,
        phase: str,
        xy: XY,
        z: float,
        cable_yaw: float,
        action: Action,
        *,
        from_end_m: float | None = None,
        look_line_m: LookLine | None = None,
    ) -> None:
        """Approach from above at the travel height, descend to the cable, close
        (``from_end_m``: that far from the cable's free end; ``look_line_m``: the line a
        run-time look may slide P̃_l along; see :class:`Step`)."""
        v = self.params.approach_speed_m_s
        above = max(self.z_travel, z)
        self.add(arm, phase, "move", xy[0], xy[1], above, cable_yaw, v, look_line_m=look_line_m)
        if z < above:
            self.add(
                arm,
                phase,
                "move",
                xy[0],
                xy[1],
                z,
                cable_yaw,
                v,
                from_end_m=from_end_m,
                look_line_m=look_line_m,
            )
        self.act(arm, phase, action, from_end_m=from_end_m, look_line_m=look_line_m)

    def release(
        self, arm: Arm, phase: str, *, above_m: float = 0.0, rise_m_s: float | None = None
    ) -> None:
        """Open, then retreat straight up to the travel height plus ``above_m``, at
        ``rise_m_s`` (None: the approach speed)."""
        self.act(arm, phase, "release")
        p = self.pose[arm]
        assert p is not None
        z = self.z_travel + above_m
        v = self.params.approach_speed_m_s if rise_m_s is None else rise_m_s
        if p.z_m < z:
            self.add(arm, phase, "move", p.x_m, p.y_m, z, p.yaw_rad, v)

    def plan(self, route: Route, planner: str, diff: Difficulty) -> Plan:
        """The plan, with ``completes_item`` set on the last step of every item and each
        grasp's ``hold_turn_rad``."""
        last: dict[int, int] = {}
        for s in self.steps:
            last[s.item] = s.index
        steps = self.steps
        for index in last.values():
            steps[index] = dataclasses.replace(steps[index], completes_item=True)
        return Plan(
            route=str(route),
            planner=planner,
            steps=tuple(with_hold_turns(steps)),
            difficulty=diff,
            notes=tuple(self.notes),
        )
