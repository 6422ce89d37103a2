"""``SimBackend``: the :class:`~craft_ui.robot.backend.Backend` protocol on the MuJoCo scene.

How a step runs:

* The TCP follows a straight line to the step's pose with a minimum-jerk profile whose mean
  speed is the step's ``speed_m_s``. Every control period (10 ms) one differential-IK step
  (mink, joint and velocity limits) turns the profile's pose into joint targets for the
  arm's position servos (with velocity feed-forward); the arm's simulated TCP carries the
  cage (see :mod:`craft_ui.robot.sim.gripper`). A free move (nothing held) interpolates the
  joints instead when that keeps the TCP no lower than the move's lower end, and finishes in
  joint space if its straight line runs into a joint limit.
* Before any motion the target is solved for reachability on the robot-only model; a target
  out of reach fails the step with a clear text and nothing moves.
* While a gripper holds the cable (``cage`` or ``grip``), its tunnel turns with the cable: the
  yaw follows the direction from the routed cable, 6 cm back toward F0, to the cage (a
  U-turn inside a fixed tunnel would pull the cable through a peg; notes/caging.md §2b), but
  no further than :data:`FOLLOW_PLAN_LIMIT_RAD` from the step's yaw. Otherwise the yaw goes
  to the pose's yaw (the tunnel is symmetric, so yaw is taken modulo π, nearest the current
  one unless the wrist needs the half turn).
* ``cage``/``grip`` with open jaws close around the cable: the cage is centred over the
  nearest cable point within 3 cm of the pose (the local correction a camera-guided grasp
  makes), aligned with it, lowered over it (on the board: until its jaw is just under the
  board surface), and the jaw closes; ``grip`` then pins the nearest cable vertex to the
  cage. An open gripper sent down to the board is coming to take the cable, so it comes down
  over the cable the same way. ``release`` opens (and unpins) where the gripper is, then
  moves to the pose (keeping its yaw if the pose is where it opened: the open cage is still
  around the cable). ``move`` and ``slide`` only move. An open jaw touches nothing (see
  :meth:`~craft_ui.robot.sim.scene.SimScene.set_jaw`). Where a lifted stretch fell while the
  cage came down over it, the cage follows it down before it closes.
* A grasp with ``from_end_m`` takes the cable that far from its free end, wherever that
  point lies within :data:`END_SEARCH_M` of the pose (what a camera tracing the cable finds),
  its tunnel turned so that the end sticks out ahead; ``holds_yaw`` moves then point the end
  along the pose's yaw. Let go inside a connector's socket (the connector's routed check
  passes), the free end is latched there, as a plug snaps in.
* A gripper that should hold the cable but has none inside its tunnel fails the step
  ("dropped the cable"); this is checked during and after every motion.
* After a step with ``completes_item`` the item's routed check
  (:func:`craft_ui.robot.sim.checks.check_item`) on the simulated cable fills ``routed``.

``stop()`` only sets an event; the stepping loop looks at it every control period, so a
running ``execute`` returns ``stopped=True`` within one period of simulated time, and later
calls are refused until ``connect()``.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board
from craft_ui.geometry import arc_lengths, point_at_arc, true_runs, wrap_pi
from craft_ui.planner.plan import ACTIONS, ARMS, Arm, Pose, Role, Step
from craft_ui.robot.backend import (
    ArmState,
    BackendError,
    ConnectOnEnter,
    GripperState,
    RobotState,
    StepResult,
)
from craft_ui.robot.sim import gripper as grip
from craft_ui.robot.sim import yumi
from craft_ui.robot.sim.checks import RoutedCheck, check_item
from craft_ui.robot.sim.ik import tool_down_rotation
from craft_ui.robot.sim.scene import SimConfig, SimError, SimScene, build_scene

Array = npt.NDArray[np.float64]

MAX_SPEED_M_S = 0.5
"""Fastest Cartesian TCP speed a step may ask for."""

YAW_RATE_RAD_S = 3.0
"""Fastest the tunnel turns (about 170°/s)."""

FOLLOW_BACK_M = 0.06
"""How far back toward F0 along the cable the held tunnel's yaw is aimed from."""

FOLLOW_PLAN_LIMIT_RAD = math.radians(60.0)
"""A held tunnel follows the cable, but no further than this from the plan's yaw for the
move: where the cable leaves the cage arched or slack, its direction 6 cm back says little,
and following it turned a wrist into its limit (tier3_loop after the hand swap at F2)."""

LOW_APPROACH_M = 0.01
"""An open gripper sent this low is approaching the cable to take it."""

SNAP_RADIUS_M = 0.03
"""A board-level grasp is centred on the nearest cable point within this distance."""

JAW_TIME_S = 0.3
"""Time given to the jaw to close or open."""

DESCENT_SPEED_M_S = 0.05
"""Speed of the last vertical approach of a board-level grasp."""

JOINT_MARGIN = 0.05
"""A free move keeps its tunnel yaw unless that leaves a joint this close (a fraction of its
range) to a limit."""

TRACKING_LIMIT_M = 0.02
"""The simulated TCP may lag its command by at most this much before a step fails."""

CABLE_CLEARANCE_M = 0.03
"""Below this height an open cage is among the cable lying on the board: a free move there
keeps to its straight line and its yaw, because a swinging cage rakes the cable along."""

LINE_DEVIATION_M = 0.01
"""How far a free joint-space move may stray from the straight line while it is low."""

END_SEARCH_M = 0.5
"""A grasp ``from_end_m`` looks for that point of the cable this far around its pose (what an
overhead camera tracing the cable would find)."""


SETTLE_SPEED_M_S = 0.01
"""The cable counts as at rest when no vertex moves faster than this."""

SETTLE_TIMEOUT_S = 3.0
"""The longest :meth:`SimBackend.settled_cable` waits for the cable to come to rest."""


def _x_yaw(R: Array) -> float:
    """Yaw of a rotation's x axis (a tunnel's) on the horizontal plane."""
    return math.atan2(float(R[1, 0]), float(R[0, 0]))


def min_jerk(s: float) -> float:
    """The minimum-jerk profile 10s³ − 15s⁴ + 6s⁵ on [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def yaw_of(R: Array) -> float:
    """Yaw of a TCP frame's x axis (the tunnel axis)."""
    return math.atan2(float(R[1, 0]), float(R[0, 0]))


def nearest_equivalent_yaw(yaw: float, reference: float) -> float:
    """``yaw`` or ``yaw + π`` (the tunnel is symmetric), whichever is nearest ``reference``,
    unwrapped to lie within π/2 of it."""
    d = wrap_pi(yaw - reference)
    if d > math.pi / 2:
        d -= math.pi
    elif d < -math.pi / 2:
        d += math.pi
    return reference + d


def within_of(yaw: float, reference: float, limit: float) -> float:
    """``yaw``, moved to within ``limit`` of ``reference`` modulo π (the tunnel is
    symmetric) if it is further."""
    ref = nearest_equivalent_yaw(reference, yaw)
    return ref + min(max(yaw - ref, -limit), limit)


def _cage_height(cable_z: float, capture: float) -> float:
    """Where an open cage's centre goes to take the cable at height ``cable_z``: on it, but
    no lower than the capture height, and at it for a cable lying on the board (the jaw goes
    in under the board surface)."""
    z = max(cable_z, capture)
    return capture if z - capture < 0.003 else z


def _stretch_nearest_along(d: Array, s: Array, s_held: float, *, before: bool) -> int:
    """The vertex nearest the goal on the stretch of cable (a run of consecutive vertices
    within :data:`SNAP_RADIUS_M` of it) whose arc length is nearest ``s_held``, among the
    stretches before ``s_held`` (``before``) or after it; the nearest vertex if there is no
    stretch on that side."""
    best, best_key = int(np.argmin(d)), math.inf
    for a, b in true_runs(d <= SNAP_RADIUS_M):
        m = a + int(np.argmin(d[a:b]))
        key = s_held - float(s[m]) if before else float(s[m]) - s_held
        if 0.0 <= key < best_key:
            best, best_key = m, key
    return best


class StepFailed(Exception):
    """Internal: ends a step early with a failure text."""


class _Stopped(Exception):
    """Internal: ``stop()`` was called while a step ran."""


class SimBackend(ConnectOnEnter):
    """The simulated YuMi with caging grippers on a board.

    Args:
        board: the board to simulate.
        seed: seed of the cable's initial lay.
        gripper: ``craft`` (roller, low friction) or ``caging`` (plain caging jaws).
        realtime: pace the simulation to the wall clock (for the GUI); otherwise as fast as
            the machine allows.
        config: numerical settings (defaults when None).
    """

    name = "sim"

    def __init__(
        self,
        board: Board,
        *,
        seed: int = 0,
        gripper: str = "craft",
        realtime: bool = False,
        config: SimConfig | None = None,
    ) -> None:
        grip.cage_spec(gripper)  # validates the kind early
        self.board = board
        self.seed = seed
        self.gripper = gripper
        self.realtime = realtime
        self.config = config or SimConfig()
        self._scene: SimScene | None = None
        self._connected = False
        self._stopped = False
        self._stop = threading.Event()
        self._moving = False
        self._t0 = 0.0
        self._grip: dict[Arm, GripperState] = dict.fromkeys(ARMS, GripperState.OPEN)
        # Holding the cable's free end: +1 if the end sticks out along the cage's +x, -1
        # along -x; None otherwise.
        self._end_side: dict[Arm, float | None] = dict.fromkeys(ARMS, None)
        self._cmd_pos: dict[Arm, Array] = {}
        self._cmd_yaw: dict[Arm, float] = {}
        self._q_cmd: dict[Arm, Array] = {}
        self._observers: list[tuple[Callable[[SimScene], None], float, list[float]]] = []
        self.last_check: RoutedCheck | None = None

    # -- lifecycle ----------------------------------------------------------------------

    def connect(self) -> None:
        """Build the scene (first call) and arm the backend. After ``stop()`` it re-arms
        without resetting the scene: the cable and robot stay where they stopped."""
        if self._scene is None:
            try:
                sc = build_scene(self.board, self.seed, gripper=self.gripper, config=self.config)
            except SimError as err:
                raise BackendError(str(err)) from None
            self._scene = sc
            self._t0 = float(sc.data.time)
            for arm in ARMS:
                p, R = sc.tcp_pose(arm)
                self._cmd_pos[arm] = p
                self._cmd_yaw[arm] = yaw_of(R)
                self._q_cmd[arm] = sc.arm_q(arm)
        self._stop.clear()
        self._stopped = False
        self._connected = True

    def close(self) -> None:
        """Stop anything running and release the scene."""
        self._stop.set()
        self._connected = False
        self._scene = None

    def stop(self) -> None:
        """Halt at once (safe from any thread); ``execute`` is refused until ``connect()``."""
        self._stopped = True
        self._stop.set()

    @property
    def scene(self) -> SimScene:
        """The live simulation (for rendering); BackendError before ``connect()``."""
        if self._scene is None:
            raise BackendError("the simulation is not connected; call connect() first")
        return self._scene

    def add_observer(self, fn: Callable[[SimScene], None], period_s: float) -> None:
        """Call ``fn(scene)`` every ``period_s`` of simulated time while steps run (video)."""
        self._observers.append((fn, period_s, [-math.inf]))

    # -- state --------------------------------------------------------------------------

    def state(self) -> RobotState:
        """Joints, TCP poses (board frame), gripper states and the cable polyline."""
        sc = self.scene
        with sc.lock:
            arms: dict[Arm, ArmState] = {}
            for arm in ARMS:
                p, R = sc.tcp_pose(arm)
                arms[arm] = ArmState(
                    joints_rad=tuple(float(v) for v in sc.arm_q(arm)),
                    tcp=Pose(float(p[0]), float(p[1]), float(p[2]), yaw_of(R)),
                    gripper=self._grip[arm],
                )
            return RobotState(
                time_s=float(sc.data.time) - self._t0,
                arms=arms,
                moving=self._moving,
                cable_xyz_m=sc.cable_xyz(),
            )

    def cable_xyz(self) -> Array:
        """The simulated cable centreline (board frame, F0 first)."""
        sc = self.scene
        with sc.lock:
            return sc.cable_xyz()

    def settled_cable(
        self, timeout_s: float = SETTLE_TIMEOUT_S, speed_m_s: float = SETTLE_SPEED_M_S
    ) -> Array:
        """The cable once it has come to rest (no vertex faster than ``speed_m_s``), the
        grippers holding where they are; as it is after ``timeout_s`` of robot time if it
        has not, or at once if the backend is stopped meanwhile. What a camera waits for
        before it looks: a fetched tail swings for a second or more after the drop.

        Raises:
            BackendError: not connected.
        """
        if not self._connected or self._scene is None:
            raise BackendError("the simulation is not connected; call connect() first")
        sc = self._scene
        dt = self.config.control_period_s
        with sc.lock:
            before = sc.cable_xyz()
        self._wall_ref = (time.perf_counter(), float(sc.data.time))
        try:
            for _ in range(max(1, math.ceil(timeout_s / dt))):
                self._tick(sc)
                with sc.lock:
                    now = sc.cable_xyz()
                if float(np.max(np.linalg.norm(now - before, axis=1))) < speed_m_s * dt:
                    break
                before = now
        except _Stopped:
            pass
        with sc.lock:
            return sc.cable_xyz()

    # -- execution ----------------------------------------------------------------------

    def execute(self, step: Step) -> StepResult:
        """Run one step to completion (see the module docstring for what each action does).

        Raises:
            BackendError: not connected, or stopped and not reconnected.
        """
        if not self._connected or self._scene is None:
            raise BackendError("the simulation is not connected; call connect() first")
        if self._stopped:
            raise BackendError("the simulation was stopped; call connect() to resume")
        sc = self._scene
        t_start = float(sc.data.time)
        self._moving = True
        wall0 = time.perf_counter()
        self._wall_ref = (wall0, t_start)
        try:
            self._validate(step)
            self._run(sc, step)
            self._check_holding(sc, step)
            routed: bool | None = None
            if step.completes_item:
                self.last_check = self.check(step.fixture, step.sign)
                routed = self.last_check.routed
            return StepResult(
                step.index, True, duration_s=float(sc.data.time) - t_start, routed=routed
            )
        except _Stopped:
            return StepResult(
                step.index,
                False,
                stopped=True,
                failure="stopped",
                duration_s=float(sc.data.time) - t_start,
            )
        except StepFailed as err:
            return StepResult(
                step.index,
                False,
                failure=f"step {step.index} ({step.arm} arm, {step.phase}): {err}",
                duration_s=float(sc.data.time) - t_start,
                routed=False if step.completes_item else None,
            )
        except SimError as err:
            return StepResult(
                step.index, False, failure=str(err), duration_s=float(sc.data.time) - t_start
            )
        finally:
            self._moving = False

    def check(self, fixture_id: int, sign: int) -> RoutedCheck:
        """The routed check of a fixture on the current simulated cable."""
        f = self.board.fixtures.by_id(fixture_id)
        return check_item(
            self.cable_xyz(),
            f,
            self.board.grid.xy_of_hole(f.hole),
            self.board.fixture_geometry[f.type],
            sign,
            self.board.cable.radius_m,
        )

    # -- internals ----------------------------------------------------------------------

    def _validate(self, step: Step) -> None:
        if step.arm not in ARMS:
            raise StepFailed(f"unknown arm {step.arm!r}; valid: {', '.join(ARMS)}")
        if step.action not in ACTIONS:
            raise StepFailed(f"unknown action {step.action!r}; valid: {', '.join(ACTIONS)}")
        p = step.pose
        if not all(math.isfinite(v) for v in (p.x_m, p.y_m, p.z_m, p.yaw_rad)):
            raise StepFailed("the target pose is not finite")
        if not 0.0 < step.speed_m_s <= MAX_SPEED_M_S:
            raise StepFailed(f"speed {step.speed_m_s:g} m/s is outside (0, {MAX_SPEED_M_S}] m/s")
        if not self.board.in_reach(p.xyz):
            raise StepFailed(
                f"target ({p.x_m:.3f}, {p.y_m:.3f}, {p.z_m:.3f}) m (board frame) is outside the workspace"
            )

    def _run(self, sc: SimScene, step: Step) -> None:
        arm = step.arm
        target = np.array(step.pose.xyz)
        # The jaw cannot go into the board: the lowest a cage centre can be is where the jaw's
        # face just meets it (the capture height).
        target[2] = max(target[2], sc.cage.capture_height_m)
        held = self._grip[arm] is not GripperState.OPEN
        if step.action in ("move", "slide"):
            if not held and target[2] <= LOW_APPROACH_M:
                # An open gripper only goes down to the board to take the cable: it comes down
                # over the cable as for a grasp, not onto it beside the pose.
                self._approach(sc, arm, step)
            else:
                # Where the plan prescribes the yaw (a U/Y-clip's slot axis φ, eq. 6) a held
                # tunnel turns toward it rather than with the cable.
                self._move(
                    sc,
                    arm,
                    target,
                    step.pose.yaw_rad,
                    step.speed_m_s,
                    follow=held,
                    yaw_goal=self._yaw_goal(arm, step) if (held and step.holds_yaw) else None,
                )
        elif step.action in ("cage", "grip"):
            if held:
                # Already holding: carry the cable to the pose, then tighten or loosen.
                self._move(sc, arm, target, step.pose.yaw_rad, step.speed_m_s, follow=True)
            else:
                self._approach_and_close(sc, arm, step)
            if step.action == "grip":
                self._pinch(sc, arm)
                self._grip[arm] = GripperState.GRIP
                if step.from_end_m is not None:
                    with sc.lock:
                        p, R = sc.cage_pose(arm)
                        out = float((sc.cable_xyz()[-1] - p) @ R[:, 0])
                    self._end_side[arm] = 1.0 if out >= 0.0 else -1.0
            else:
                self._unpinch(sc, arm)
                self._grip[arm] = GripperState.CAGE
            if not self._holds_cable(sc, arm):
                raise StepFailed(
                    f"the gripper closed on nothing: no cable in its jaws at "
                    f"({target[0]:.3f}, {target[1]:.3f}) m"
                )
        elif step.action == "release":
            if self._end_side[arm] is not None:
                self._latch_if_plugged(sc)
            self._unpinch(sc, arm)
            self._set_jaw(sc, arm, open_=True)
            self._grip[arm] = GripperState.OPEN
            self._end_side[arm] = None
            self._run_for(sc, JAW_TIME_S, arm)
            # The open cage is still around the cable: turning it to the pose's yaw there
            # would rake the cable out of the other gripper; the retreat keeps it too.
            yaw = step.pose.yaw_rad
            if float(np.linalg.norm(target[:2] - self._cmd_pos[arm][:2])) < LINE_DEVIATION_M:
                yaw = self._cmd_yaw[arm]
            self._move(sc, arm, target, yaw, step.speed_m_s, follow=False, allow_flip=False)

    def _approach_and_close(self, sc: SimScene, arm: Arm, step: Step) -> None:
        """Close an open gripper around the cable near the step's pose.

        The open cage is an inverted U (the jaw is out), so it captures the cable by coming
        down over it: it is centred above the nearest cable point within
        :data:`SNAP_RADIUS_M` of the pose, aligned with the cable there, lowered until the
        tunnel is centred on the cable (on the board: until the jaw is just under the board
        surface), and the jaw slides in under the cable."""
        self._approach(sc, arm, step)
        self._set_jaw(sc, arm, open_=False)
        self._run_for(sc, JAW_TIME_S, arm)

    def _approach(self, sc: SimScene, arm: Arm, step: Step) -> None:
        """Bring an open cage down over the cable near the step's pose (see
        :meth:`_approach_and_close`)."""
        self._set_jaw(sc, arm, open_=True)

        def look(near: Array, yaw: float) -> tuple[Array, float]:
            if step.from_end_m is not None:
                return self._end_grasp_point(sc, np.array(step.pose.xyz), step.from_end_m)
            return self._grasp_point(sc, arm, near, yaw, step.role)

        target, yaw = look(np.array(step.pose.xyz), step.pose.yaw_rad)
        if float(np.linalg.norm(self._cmd_pos[arm] - target)) < 0.004:
            return  # already down over the cable (the previous step came down to it)
        above = np.array([target[0], target[1], target[2] + 0.03])
        self._move(sc, arm, above, yaw, step.speed_m_s, follow=False)
        # The cable may have moved while the gripper came: look again before going down.
        target, yaw = look(target, yaw)
        above = np.array([target[0], target[1], target[2] + 0.03])
        self._move(sc, arm, above, yaw, DESCENT_SPEED_M_S, follow=False, allow_flip=False)
        speed = min(step.speed_m_s, DESCENT_SPEED_M_S)
        self._move(sc, arm, target, yaw, speed, follow=False, allow_flip=False)
        # A lifted stretch may have fallen meanwhile (it was let go, or slid off a fixture):
        # follow it down, over it first at this height (the cage is above the cable).
        for _ in range(2):
            lower, yaw_l = look(target, yaw)
            if float(target[2] - lower[2]) < 0.004:
                break
            over = np.array([lower[0], lower[1], target[2]])
            target, yaw = lower, yaw_l
            self._move(sc, arm, over, yaw, speed, follow=False, allow_flip=False)
            self._move(sc, arm, target, yaw, speed, follow=False, allow_flip=False)

    def _grasp_point(
        self, sc: SimScene, arm: Arm, target: Array, yaw: float, role: Role
    ) -> tuple[Array, float]:
        """Where to centre an open cage to capture the cable near ``target``, and its yaw.

        Where several stretches of cable pass within :data:`SNAP_RADIUS_M` (a long free
        tail lying across the routed part), and the other gripper holds the cable, the
        stretch nearest the held point *along the cable* on the role's side of it is taken:
        a follower grasps between F0 and the leader (between the last fixture and the
        leader, eq. 7, and in a hand swap), a leader past the follower (G0 past GF). That is
        where a camera-guided grasp that traces the cable from F0 would put it too."""
        capture = sc.cage.capture_height_m
        target = target.copy()
        with sc.lock:
            cable = sc.cable_xyz()
            other: Arm = "left" if arm == "right" else "right"
            held_at = sc.cage_pose(other)[0] if self._grip[other] is not GripperState.OPEN else None
        # Nearest in 3-D, so a grasp on the board does not pick a stretch of cable in the air.
        goal = np.array([target[0], target[1], max(target[2], self.board.cable.radius_m)])
        d = np.linalg.norm(cable - goal, axis=1)
        s = arc_lengths(cable)
        k = int(np.argmin(d))
        if held_at is not None and d[k] <= SNAP_RADIUS_M:
            s_held = float(s[int(np.argmin(np.linalg.norm(cable - held_at, axis=1)))])
            k = _stretch_nearest_along(d, s, s_held, before=role == "follow")
        if d[k] <= SNAP_RADIUS_M:
            a, _ = point_at_arc(cable, float(s[k]) - 0.02)
            b, _ = point_at_arc(cable, float(s[k]) + 0.02)
            tangent = b[:2] - a[:2]
            yaw = math.atan2(tangent[1], tangent[0])
            u = tangent / max(float(np.linalg.norm(tangent)), 1e-9)
            # The point of the cable nearest the pose, no more than 2 cm from vertex k.
            along = min(max(float(np.dot(target[:2] - cable[k, :2], u)), -0.02), 0.02)
            pt, _ = point_at_arc(cable, float(s[k]) + along)
            target = np.array([pt[0], pt[1], _cage_height(float(pt[2]), capture)])
        target[2] = max(target[2], capture)
        return target, yaw

    def _end_grasp_point(self, sc: SimScene, pose: Array, from_end_m: float) -> tuple[Array, float]:
        """Where to centre an open cage to take the cable ``from_end_m`` from its free end,
        and the yaw that points the tunnel's +x toward the end.

        Raises:
            StepFailed: that point of the cable is not within :data:`END_SEARCH_M` of
                ``pose``.
        """
        with sc.lock:
            cable = sc.cable_xyz()
        s = arc_lengths(cable)
        at = max(float(s[-1]) - from_end_m, 0.0)
        pt, _ = point_at_arc(cable, at)
        off = float(np.linalg.norm(pt[:2] - pose[:2]))
        if off > END_SEARCH_M:
            raise StepFailed(
                f"the cable {from_end_m:.2f} m from its free end is {off:.2f} m from where the "
                f"plan expects it ({pose[0]:.3f}, {pose[1]:.3f}) m, beyond the "
                f"{END_SEARCH_M:.2f} m searched"
            )
        ahead_pt, _ = point_at_arc(cable, min(at + 0.01, float(s[-1])))
        ahead = ahead_pt[:2] - pt[:2]
        yaw = math.atan2(float(ahead[1]), float(ahead[0]))
        z = _cage_height(float(pt[2]), sc.cage.capture_height_m)
        return np.array([pt[0], pt[1], z]), yaw

    def _latch_if_plugged(self, sc: SimScene) -> None:
        """A free end let go inside a connector's socket stays there: the connector holds it
        as a plug is held (F0 holds the other end the same way)."""
        with sc.lock:
            for fid in sc.latch_eq:
                if self.check(fid, 0).routed:  # a connector's check: the end inserted
                    sc.latch(fid)
                    return

    def _yaw_goal(self, arm: Arm, step: Step) -> float:
        """The tunnel yaw a ``holds_yaw`` step asks for: the pose's, or, holding the free end,
        the one that points the end along the pose's yaw."""
        side = self._end_side[arm]
        if side is None or side > 0:
            return step.pose.yaw_rad
        return step.pose.yaw_rad + math.pi

    def _toward(self, arm: Arm, yaw_goal: float, reference: float) -> float:
        """``yaw_goal`` unwrapped next to ``reference``: modulo π for a symmetric tunnel, but
        modulo 2π while the arm holds the free end (which end of the tunnel it sticks out of
        matters)."""
        if self._end_side[arm] is not None:
            return reference + wrap_pi(yaw_goal - reference)
        return nearest_equivalent_yaw(yaw_goal, reference)

    def _unwound_goal(self, sc: SimScene, arm: Arm, yaw_goal: float, yaw0: float) -> float | None:
        """Where turning a held tunnel the short way toward ``yaw_goal`` would wind the wrist's
        last joint past its limit, the equivalent goal the other way round that does not
        (None where the short way is fine, or no way is).

        With the tool pointing down, the last joint turns the tunnel about the TCP with the
        rest of the arm still, so the tunnel's yaw and that joint move in lock step: the joint
        after the turn is predicted from the turn alone. A held tunnel has no other way to
        unwind (a free move can flip half a turn; holding the free end, the pinch cannot
        even do that), and a wrist wound on by a long route (a wrap of several pegs) could
        otherwise not turn toward the plan's yaw at all (tier4_long: the tool at −419°)."""
        ik = sc.ik[arm]
        q = self._q_cmd[arm]
        near = self._toward(arm, yaw_goal, yaw0)
        period = math.pi if self._end_side[arm] is None else 2.0 * math.pi
        dq = 1e-3
        q_probe = q.copy()
        q_probe[-1] += dq
        _, R0 = ik.fk(q)
        _, R1 = ik.fk(q_probe)
        # The tunnel (the TCP's x axis) turned per radian of the last joint.
        rate = wrap_pi(_x_yaw(R1) - _x_yaw(R0)) / dq
        if abs(rate) < 0.5:
            return None  # the last joint is not about the tool axis here: no prediction

        def fits(goal: float) -> bool:
            last = float(q[-1]) + (goal - yaw0) / rate
            return bool(ik.lower[-1] < last < ik.upper[-1])

        if fits(near):
            return None
        for goal in sorted((near - period, near + period), key=lambda g: abs(g - yaw0)):
            if fits(goal):
                return goal
        return None

    def _set_jaw(self, sc: SimScene, arm: Arm, *, open_: bool) -> None:
        with sc.lock:
            sc.set_jaw(arm, open_=open_)

    def _pinch(self, sc: SimScene, arm: Arm) -> None:
        with sc.lock:
            m, d = sc.model, sc.data
            p_cage, _ = sc.cage_pose(arm)
            cable = sc.cable_xyz()
            order = np.argsort(np.linalg.norm(cable - p_cage, axis=1))
            for k in order:
                body = int(sc.vertex_body[k])
                if body > 0 and m.body_jntnum[body] == 3:
                    break
            else:
                raise StepFailed("no free cable vertex to pinch")
            eq = sc.pinch_eq[arm]
            m.eq_obj2id[eq] = body
            # Both anchors at the origins: the pinch pulls the nearest vertex (at most half an
            # element away) to the tunnel's centre, where the jaws squeeze it. Anchoring it
            # where it happened to be would pin a point outside the short tunnel, about which
            # a loaded cable could lever itself out.
            m.eq_data[eq, :] = 0.0
            d.eq_active[eq] = 1

    def _unpinch(self, sc: SimScene, arm: Arm) -> None:
        with sc.lock:
            sc.data.eq_active[sc.pinch_eq[arm]] = 0

    def _holds_cable(self, sc: SimScene, arm: Arm) -> bool:
        """Whether the cable passes through the closed tunnel of an arm's cage; for a pinch,
        whether the pinched point of the cable is still in the jaws (the cable may fold at
        a pinch and leave the tunnel on the side it came in, held all the same)."""
        lim = sc.cage.inner_m / 2.0 + 0.002
        with sc.lock:
            if sc.data.qpos[sc.jaw_qpos_adr[arm]] > 0.5 * sc.cage.jaw_travel_m:
                return False
            p, R = sc.cage_pose(arm)
            eq = sc.pinch_eq[arm]
            if sc.data.eq_active[eq]:
                # The pinch pulls the vertex nearest the jaws (at most half an element away
                # along the tunnel when it is made) to their centre.
                pinned = (sc.data.xpos[int(sc.model.eq_obj2id[eq])] - p) @ R
                along = lim + self.config.segment_m / 2.0
                return bool(abs(pinned[0]) <= along and np.all(np.abs(pinned[1:]) <= lim))
            local = (sc.cable_xyz() - p) @ R
        x = local[:, 0]
        for k in range(len(local) - 1):
            if (x[k] <= 0.0 < x[k + 1]) or (x[k + 1] <= 0.0 < x[k]):
                t = x[k] / (x[k] - x[k + 1])
                q = local[k] + t * (local[k + 1] - local[k])
                if abs(q[1]) <= lim and abs(q[2]) <= lim:
                    return True
        return False

    def _check_holding(self, sc: SimScene, step: Step) -> None:
        for arm in ARMS:
            if self._grip[arm] is not GripperState.OPEN and not self._holds_cable(sc, arm):
                raise StepFailed(f"the {arm} gripper dropped the cable")

    def _follow_yaw(self, sc: SimScene, arm: Arm, current: float) -> float:
        """The yaw that aligns a held tunnel with the cable arriving from F0's side."""
        with sc.lock:
            p, _ = sc.cage_pose(arm)
            cable = sc.cable_xyz()
        s = arc_lengths(cable)
        k = int(np.argmin(np.linalg.norm(cable - p, axis=1)))
        back, _ = point_at_arc(cable, max(float(s[k]) - FOLLOW_BACK_M, 0.0))
        v = p[:2] - back[:2]
        if float(np.linalg.norm(v)) < 0.01:
            return current
        return nearest_equivalent_yaw(math.atan2(v[1], v[0]), current)

    def _reachable_yaw(
        self, sc: SimScene, arm: Arm, target: Array, yaws: list[float]
    ) -> tuple[float, Array]:
        """The first candidate tunnel yaw whose IK solution keeps every joint at least
        :data:`JOINT_MARGIN` of its range from its limits (else the one with the most margin),
        and that solution; StepFailed when none is reachable. Candidates come nearest first,
        so the tunnel turns half a turn only when the wrist needs it."""
        ik = sc.ik[arm]
        best: tuple[float, float, Array] | None = None
        first_err = None
        for yaw in yaws:
            res = ik.solve(target, tool_down_rotation(yaw), self._q_cmd[arm], max_iters=200)
            if first_err is None:
                first_err = res
            if not res.ok:
                continue
            q = np.asarray(res.q_rad)
            margin = float(np.min(np.minimum(q - ik.lower, ik.upper - q) / (ik.upper - ik.lower)))
            if margin >= JOINT_MARGIN:
                return yaw, q
            if best is None or margin > best[0]:
                best = (margin, yaw, q)
        if best is None:
            assert first_err is not None
            raise StepFailed(
                f"target ({target[0]:.3f}, {target[1]:.3f}, {target[2]:.3f}) m is out of the {arm} "
                f"arm's reach (IK error {first_err.position_error_m * 1000:.1f} mm, "
                f"{math.degrees(first_err.rotation_error_rad):.1f}°)"
            )
        return best[1], best[2]

    def _move(
        self,
        sc: SimScene,
        arm: Arm,
        target: Array,
        yaw: float,
        speed: float,
        *,
        follow: bool,
        allow_flip: bool = True,
        yaw_goal: float | None = None,
    ) -> None:
        """Move an arm's TCP to ``target``; ``follow``: the tunnel turns with the held cable
        (toward ``yaw_goal`` instead, where the plan prescribes the jaws' yaw);
        ``allow_flip``: a free move may turn the tunnel half a turn if the wrist needs it (not
        next to the cable, where the swing would sweep it away)."""
        p0 = self._cmd_pos[arm].copy()
        yaw0 = self._cmd_yaw[arm]
        yaw_goal_abs = None
        if follow:
            yaw1, q_goal = self._reachable_yaw(sc, arm, target, [yaw0])
            if yaw_goal is not None:
                yaw_goal_abs = self._unwound_goal(sc, arm, yaw_goal, yaw0)
        else:
            near = nearest_equivalent_yaw(yaw, yaw0)
            if self._is_retreat(p0, target):
                # Leaving the cable straight up: turning the open cage while it is still
                # among the cable would sweep the cable away; the next move turns it.
                near = yaw0
                allow_flip = False
            candidates = [near, near - math.pi, near + math.pi] if allow_flip else [near]
            yaw1, q_goal = self._reachable_yaw(sc, arm, target, candidates)
        # The differential IK's null space is pulled toward the goal solution, so it stays on
        # the branch that is known to reach the target instead of running into a limit.
        if not follow and self._joint_path_stays_high(sc, arm, q_goal, p0, target):
            self._move_joints(sc, arm, q_goal, target, yaw1, speed)
            return
        ik = sc.ik[arm]
        posture = ik.posture_rad.copy()
        ik.set_posture(q_goal)
        try:
            self._move_line(
                sc,
                arm,
                p0,
                target,
                yaw0,
                yaw1,
                speed,
                follow=follow,
                yaw_goal=yaw_goal,
                yaw_goal_abs=yaw_goal_abs,
                plan_yaw=yaw,
            )
        except StepFailed:
            if follow:
                raise
            # A free straight line that runs into a limit: finish in joint space instead
            # (from wherever the line got to, so it no longer sweeps low).
            self._move_joints(sc, arm, q_goal, target, yaw1, speed)
        finally:
            ik.set_posture(posture)

    def _move_line(
        self,
        sc: SimScene,
        arm: Arm,
        p0: Array,
        target: Array,
        yaw0: float,
        yaw1: float,
        speed: float,
        *,
        follow: bool,
        yaw_goal: float | None = None,
        yaw_goal_abs: float | None = None,
        plan_yaw: float,
    ) -> None:
        """Move the TCP along the straight line ``p0`` → ``target``. A free move turns the
        tunnel from ``yaw0`` to ``yaw1``; a ``follow`` move turns it toward ``yaw_goal``
        (to exactly ``yaw_goal_abs`` where that is given: the long way round), or else with
        the cable but within :data:`FOLLOW_PLAN_LIMIT_RAD` of the step's ``plan_yaw``."""
        dist = float(np.linalg.norm(target - p0))
        dt = self.config.control_period_s
        if yaw_goal_abs is not None:
            turn = abs(yaw_goal_abs - yaw0)
        elif yaw_goal is not None:
            turn = abs(self._toward(arm, yaw_goal, yaw0) - yaw0)
        else:
            turn = 0.0 if follow else abs(yaw1 - yaw0)
        # Long enough for the tunnel to finish its turn at its rate limit.
        duration = max(dist / speed, turn / YAW_RATE_RAD_S, dt)
        n = max(math.ceil(duration / dt), 1)
        yaw_now = yaw0
        for k in range(1, n + 1):
            s = min_jerk(k / n)
            p = p0 + s * (target - p0)
            if follow:
                if yaw_goal_abs is not None:
                    want = yaw_goal_abs
                elif yaw_goal is not None:
                    want = self._toward(arm, yaw_goal, yaw_now)
                else:
                    want = within_of(
                        self._follow_yaw(sc, arm, yaw_now), plan_yaw, FOLLOW_PLAN_LIMIT_RAD
                    )
                step_max = YAW_RATE_RAD_S * dt
                yaw_now += min(max(want - yaw_now, -step_max), step_max)
            else:
                yaw_now = yaw0 + s * (yaw1 - yaw0)
            self._command(sc, arm, p, yaw_now)
            self._tick(sc)
            if k % 10 == 0:
                self._check_tracking(sc, arm)
                if follow and not self._holds_cable(sc, arm):
                    raise StepFailed(f"the {arm} gripper dropped the cable")
        # Let the servo catch up with the final target.
        for _ in range(30):
            if self._tracking_error(sc, arm) < 0.001:
                break
            self._command(sc, arm, target, yaw_now)
            self._tick(sc)
        self._check_tracking(sc, arm)

    @staticmethod
    def _is_retreat(p0: Array, target: Array) -> bool:
        """Whether a move goes up from among the cable, about vertically."""
        return (
            float(p0[2]) < CABLE_CLEARANCE_M
            and float(target[2]) > float(p0[2])
            and float(np.linalg.norm(target[:2] - p0[:2])) < LINE_DEVIATION_M
        )

    def _joint_path_stays_high(
        self, sc: SimScene, arm: Arm, q_goal: Array, p0: Array, target: Array
    ) -> bool:
        """Whether the joint-space path to ``q_goal`` keeps the TCP no lower than the lower end
        of the move, and close to the straight line wherever it is among the cable (below
        :data:`CABLE_CLEARANCE_M`): an open cage sweeping low would drag the cable along."""
        q0 = self._q_cmd[arm]
        floor = min(float(p0[2]), float(target[2])) - 0.005
        seg = target - p0
        seg_len2 = max(float(seg @ seg), 1e-12)
        for s in np.linspace(0.0, 1.0, 21)[1:-1]:
            p, _ = sc.ik[arm].fk(q0 + s * (q_goal - q0))
            if p[2] < floor:
                return False
            if p[2] < CABLE_CLEARANCE_M:
                u = min(max(float((p - p0) @ seg) / seg_len2, 0.0), 1.0)
                if float(np.linalg.norm(p - (p0 + u * seg))) > LINE_DEVIATION_M:
                    return False
        return True

    def _move_joints(
        self, sc: SimScene, arm: Arm, q_goal: Array, target: Array, yaw: float, speed: float
    ) -> None:
        """A free move (nothing held): interpolate the joints to the IK solution of the target,
        minimum-jerk, taking as long as the TCP distance at ``speed`` or the joint velocity
        limits need. Only a held cable needs the straight Cartesian line."""
        q0 = self._q_cmd[arm].copy()
        dist = float(np.linalg.norm(target - self._cmd_pos[arm]))
        dt = self.config.control_period_s
        vmax = sc.ik[arm].vmax
        # The minimum-jerk peak speed is 1.875 times the mean.
        t_joint = float(np.max(1.875 * np.abs(q_goal - q0) / vmax))
        n = max(math.ceil(max(dist / speed, t_joint, dt) / dt), 1)
        lead = yumi.SERVO_KV / yumi.SERVO_KP
        for k in range(1, n + 1):
            q_prev = self._q_cmd[arm]
            q = q0 + min_jerk(k / n) * (q_goal - q0)
            self._q_cmd[arm] = q
            with sc.lock:
                sc.data.ctrl[sc.arm_act[arm]] = q + lead * (q - q_prev) / dt
            self._tick(sc)
        self._cmd_pos[arm] = target.copy()
        self._cmd_yaw[arm] = yaw
        for _ in range(30):
            if self._tracking_error(sc, arm) < 0.001:
                break
            with sc.lock:
                sc.data.ctrl[sc.arm_act[arm]] = q_goal
            self._tick(sc)
        self._check_tracking(sc, arm)

    def _command(self, sc: SimScene, arm: Arm, p: Array, yaw: float) -> None:
        dt = self.config.control_period_s
        q_prev = self._q_cmd[arm]
        q = sc.ik[arm].step(q_prev, p, tool_down_rotation(yaw), dt)
        self._q_cmd[arm] = q
        self._cmd_pos[arm] = p.copy()
        self._cmd_yaw[arm] = yaw
        qd = (q - q_prev) / dt
        lead = yumi.SERVO_KV / yumi.SERVO_KP  # velocity feed-forward
        with sc.lock:
            sc.data.ctrl[sc.arm_act[arm]] = q + lead * qd

    def _tracking_error(self, sc: SimScene, arm: Arm) -> float:
        with sc.lock:
            p, _ = sc.tcp_pose(arm)
        return float(np.linalg.norm(p - self._cmd_pos[arm]))

    def _check_tracking(self, sc: SimScene, arm: Arm) -> None:
        err = self._tracking_error(sc, arm)
        if err > TRACKING_LIMIT_M:
            ik = sc.ik[arm]
            q = self._q_cmd[arm]
            at_limit = [
                f"joint {yumi.JOINT_NAMES_PHYSICAL[k]}"
                for k in range(7)
                if min(q[k] - ik.lower[k], ik.upper[k] - q[k]) < math.radians(1.0)
            ]
            why = (
                f"{' and '.join(at_limit)} at {'its limit' if len(at_limit) == 1 else 'their limits'}"
                if at_limit
                else "out of reach or at a singularity"
            )
            turned = math.degrees(self._cmd_yaw[arm])
            raise StepFailed(
                f"the {arm} arm cannot follow the path ({why}; TCP {err * 1000:.0f} mm off its "
                f"command, tool yaw {turned:+.0f}°)"
            )

    def _run_for(self, sc: SimScene, seconds: float, arm: Arm) -> None:
        n = max(round(seconds / self.config.control_period_s), 1)
        for _ in range(n):
            self._tick(sc)

    def _tick(self, sc: SimScene) -> None:
        """One control period of physics; honours stop() and real-time pacing."""
        if self._stop.is_set():
            raise _Stopped()
        with sc.lock:
            sc.step(self.config.substeps)
            now = float(sc.data.time)
        for fn, period, last in self._observers:
            if now - last[0] >= period - 1e-9:
                last[0] = now
                with sc.lock:
                    fn(sc)
        if self.realtime:
            wall0, sim0 = self._wall_ref
            ahead = (now - sim0) - (time.perf_counter() - wall0)
            if ahead > 0:
                self._stop.wait(ahead)
