"""The planner's output: a :class:`Plan` of :class:`Step`s, and its JSON form ``craft_ui.plan/1``."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal, NamedTuple

from craft_ui.planner.difficulty import Difficulty
from craft_ui.planner.params import PlannerParams

PLAN_SCHEMA = "craft_ui.plan/1"

Arm = Literal["left", "right"]
Role = Literal["lead", "follow"]
Primitive = Literal["initial", "unimanual", "bimanual", "hand_swap", "baseline"]
Action = Literal["move", "cage", "grip", "release", "slide"]
LookLine = tuple[tuple[float, float, float], tuple[float, float, float]]
"""Eq. 7's straight cable from P_i to G2 (board frame, x, y, z, metres): a follower grasp's
``look_line_m``."""

ARMS: tuple[Arm, ...] = ("left", "right")
ACTIONS: tuple[Action, ...] = ("move", "cage", "grip", "release", "slide")


def other_arm(arm: Arm) -> Arm:
    """The arm that is not ``arm``."""
    return "left" if arm == "right" else "right"


@dataclasses.dataclass(frozen=True)
class Pose:
    """A gripper target in the board frame: TCP position (metres) and yaw about z (radians).

    The tool always points down (-z); ``yaw_rad`` is the direction of the jaws' closing
    axis' normal, i.e. the cable direction the gripper cages across.
    """

    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float = 0.0

    @property
    def xyz(self) -> tuple[float, float, float]:
        return (self.x_m, self.y_m, self.z_m)

    @property
    def yaw_deg(self) -> float:
        return math.degrees(self.yaw_rad)

    def to_json(self) -> dict[str, float]:
        return {"x_m": self.x_m, "y_m": self.y_m, "z_m": self.z_m, "yaw_deg": self.yaw_deg}

    @staticmethod
    def from_json(d: dict[str, Any]) -> Pose:
        return Pose(
            float(d["x_m"]), float(d["y_m"]), float(d["z_m"]), math.radians(float(d["yaw_deg"]))
        )


class HoldPose(NamedTuple):
    """Where an arm holding the cable will be on one of its steps (TCP, board frame) and how
    far its jaws' yaw will have turned from the grasp's by then (radians, unwrapped)."""

    xyz_m: tuple[float, float, float]
    turn_rad: float

    def to_json(self) -> dict[str, Any]:
        return {"xyz_m": list(self.xyz_m), "turn_deg": math.degrees(self.turn_rad)}

    @staticmethod
    def from_json(d: dict[str, Any]) -> HoldPose:
        x, y, z = (float(v) for v in d["xyz_m"])
        return HoldPose((x, y, z), math.radians(float(d["turn_deg"])))


@dataclasses.dataclass(frozen=True)
class Step:
    """One command for one gripper.

    Attributes:
        index: position in the plan, from 0.
        arm: which YuMi arm.
        role: whether that arm leads (routes) or follows (holds slack, inserts) here.
        primitive: which primitive produced it.
        fixture: the fixture id the primitive works on.
        item: index of the route item (0 = F0) the primitive works on; revisits of one
            fixture have different items.
        phase: the paper's label (``G1`` … ``G5``, ``G̃3`` written ``Gt3``, …).
        action: ``move`` (caged or empty, the cable follows), ``cage`` (close loosely so
            the cable slides), ``grip`` (pinch), ``release`` (open), ``slide`` (move while
            caged, letting the cable run through the jaws).
        pose: target in the board frame.
        speed_m_s: Cartesian speed of the motion to ``pose``.
        completes_item: True on the last step of an item's primitive: the point at which the
            item's routed check is made.
        sign: the route item's wrap sign (+1 clockwise, -1 counter-clockwise, 0 unsigned), so
            a backend can check the item without the route.
        holds_yaw: a fixture prescribes the jaws' yaw on this move (a U/Y-clip's slot axis φ,
            eq. 6): a gripper holding the cable keeps ``pose.yaw_rad`` instead of turning
            with the cable.
        from_end_m: on the steps of a grasp (its descent and its ``grip``), take the cable
            this far from its free end rather than where the pose is: the pose is only the
            planner's estimate of that point, and the backend finds the end (in simulation
            on its cable, on a robot with a camera by tracing it). Once it holds the end, a
            gripper's ``holds_yaw`` moves point the end along ``pose.yaw_rad``. None: an
            ordinary grasp.
        hold_turn_rad: on the steps of a grasp (its approach moves and its ``cage`` or
            ``grip``), the least and the most the jaws' yaw turns from the grasp's
            (radians, counter-clockwise positive, unwrapped) while the arm holds the cable
            from this grasp until it lets go: the wrap ahead, which a backend needs when it
            chooses which of the jaws' two half-turn-symmetric yaws to grasp with, so the
            wrist can make the whole turn without reaching a joint limit. None: not a grasp.
        hold_turn_at_m: with ``hold_turn_rad``, the poses' positions (board frame, metres)
            at which the hold reaches its least and its most turn, so the wrist can be
            checked where the arm will be then (the rest of the arm turns the tool too).
        hold_poses: with ``hold_turn_rad``, every step of the hold after the grasp: where
            the arm will be and the jaws' turn then. The jaws' two half-turn-symmetric
            grasp yaws stay half a turn apart all through the hold, and near the edge of
            the reach one of them may reach a pose the other does not.
    """

    index: int
    arm: Arm
    role: Role
    primitive: Primitive
    fixture: int
    item: int
    phase: str
    action: Action
    pose: Pose
    speed_m_s: float
    completes_item: bool = False
    sign: int = 0
    holds_yaw: bool = False
    from_end_m: float | None = None
    hold_turn_rad: tuple[float, float] | None = None
    hold_turn_at_m: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    hold_poses: tuple[HoldPose, ...] | None = None
    look_line_m: LookLine | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "arm": self.arm,
            "role": self.role,
            "primitive": self.primitive,
            "fixture": self.fixture,
            "item": self.item,
            "phase": self.phase,
            "action": self.action,
            "pose": self.pose.to_json(),
            "speed_m_s": self.speed_m_s,
            "completes_item": self.completes_item,
            "sign": self.sign,
            "holds_yaw": self.holds_yaw,
            "from_end_m": self.from_end_m,
            "hold_turn_deg": (
                None
                if self.hold_turn_rad is None
                else [math.degrees(self.hold_turn_rad[0]), math.degrees(self.hold_turn_rad[1])]
            ),
            "hold_turn_at_m": (
                None if self.hold_turn_at_m is None else [list(p) for p in self.hold_turn_at_m]
            ),
            "hold_poses": (
                None if self.hold_poses is None else [h.to_json() for h in self.hold_poses]
            ),
            "look_line_m": (
                None if self.look_line_m is None else [list(p) for p in self.look_line_m]
            ),
        }

    @staticmethod
    def from_json(d: dict[str, Any]) -> Step:
        return Step(
            index=int(d["index"]),
            arm=d["arm"],
            role=d["role"],
            primitive=d["primitive"],
            fixture=int(d["fixture"]),
            item=int(d.get("item", 0)),
            phase=str(d["phase"]),
            action=d["action"],
            pose=Pose.from_json(d["pose"]),
            speed_m_s=float(d["speed_m_s"]),
            completes_item=bool(d.get("completes_item", False)),
            sign=int(d.get("sign", 0)),
            holds_yaw=bool(d.get("holds_yaw", False)),
            from_end_m=None if d.get("from_end_m") is None else float(d["from_end_m"]),
            hold_turn_rad=_turn_range(d.get("hold_turn_deg")),
            hold_turn_at_m=_two_points(d.get("hold_turn_at_m")),
            hold_poses=(
                None
                if d.get("hold_poses") is None
                else tuple(HoldPose.from_json(h) for h in d["hold_poses"])
            ),
            look_line_m=_two_points(d.get("look_line_m")),
        )


def _turn_range(v: Any) -> tuple[float, float] | None:
    """A step's ``hold_turn_deg`` ([least, most] in degrees, or null) in radians."""
    if v is None:
        return None
    lo, hi = (math.radians(float(x)) for x in v)
    return (lo, hi)


@dataclasses.dataclass(frozen=True)
class PlanInputs:
    """The CRAFT planner's inputs besides the board and the route.

    Attributes:
        initial_cable_xy_m: the traced cable it planned from, board frame, F0 first.
        params: its parameters.
        free_end_views: the cable as seen before a final connector and after each of its
            fetches, as planned from (see ``craft.build_plan``).
        next_look_step: the index of the step before which a newer view of the cable would
            be planned from (a final connector's first step, or the grasp after a fetch);
            None where none would.
    """

    initial_cable_xy_m: tuple[tuple[float, float], ...]
    params: PlannerParams
    free_end_views: tuple[tuple[tuple[float, float], ...], ...] = ()
    next_look_step: int | None = None


@dataclasses.dataclass(frozen=True)
class Plan:
    """An ordered list of steps for a route on a board.

    Attributes:
        route: canonical route text.
        planner: ``craft`` or ``baseline``.
        steps: the commands, in execution order (``steps[k].index == k``).
        difficulty: eq. 8 for the route.
        notes: human-readable remarks the planner made (e.g. why a hand swap happened).
        inputs: what the CRAFT planner planned from, so that a part of the plan can be
            planned again from a newer view of the cable (None on plans read from JSON
            and the baseline's); not part of the JSON, nor of equality.
    """

    route: str
    planner: str
    steps: tuple[Step, ...]
    difficulty: Difficulty
    notes: tuple[str, ...] = ()
    inputs: PlanInputs | None = dataclasses.field(default=None, compare=False, repr=False)

    def to_json(self) -> dict[str, Any]:
        """The ``craft-ui plan --json`` object (docs/contracts.md)."""
        return {
            "schema": PLAN_SCHEMA,
            "route": self.route,
            "planner": self.planner,
            "difficulty": self.difficulty.to_json(),
            "steps": [s.to_json() for s in self.steps],
            "notes": list(self.notes),
        }

    def steps_for_item(self, item: int) -> tuple[Step, ...]:
        """The steps working on one route item."""
        return tuple(s for s in self.steps if s.item == item)


def _two_points(
    v: Any,
) -> tuple[tuple[float, float, float], tuple[float, float, float]] | None:
    """Two board points ([[x, y, z], [x, y, z]], or null): a step's ``hold_turn_at_m`` or
    ``look_line_m``."""
    if v is None:
        return None
    a, b = (tuple(float(x) for x in p) for p in v)
    return ((a[0], a[1], a[2]), (b[0], b[1], b[2]))
