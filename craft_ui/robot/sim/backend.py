"""``SimBackend``: the :class:`~craft_ui.robot.backend.Backend` protocol on the MuJoCo scene.

The backend keeps the lifecycle (connect, stop, close), the state it reports, and what each
step's action does; the physics is the scene's (:mod:`craft_ui.robot.sim.scene`), the arm
motion :mod:`craft_ui.robot.sim.motion`'s, the tunnel's yaw :mod:`craft_ui.robot.sim.yaw`'s
and where a grasp goes :mod:`craft_ui.robot.sim.grasp`'s.

What the actions do:

* ``cage``/``grip`` with open jaws close around the cable: the cage is centred over the
  nearest cable point within 3 cm of the pose (the local correction a camera-guided grasp
  makes), aligned with it, lowered over it (on the board: until its jaw is just under the
  board surface), and the jaw closes; ``grip`` then pins the nearest cable vertex to the
  cage (a grip ``from_end_m``: the vertex of the end's stretch, and where that stretch is
  not in the closed tunnel the jaw opens and the cage comes down again where the end now
  lies). An open gripper sent down to the board is coming to take the cable, so it comes down
  over the cable the same way. ``release`` opens (and unpins) where the gripper is, then
  moves to the pose (keeping its yaw if the pose is where it opened: the open cage is still
  around the cable). ``move`` and ``slide`` only move. An open jaw touches nothing (see
  :meth:`~craft_ui.robot.sim.scene.SimScene.set_jaw`). Where a lifted stretch fell while the
  cage came down over it, the cage follows it down before it closes.
* While a gripper holds the cable its tunnel turns with the cable; where the plan
  prescribes the jaws' yaw (``holds_yaw``) toward that yaw instead (holding the free end:
  so that the end points along it). Let go inside a connector's socket (the connector's
  routed check passes), the free end is latched there, as a plug snaps in.
* A gripper that should hold the cable but has none inside its tunnel fails the step
  ("dropped the cable"); this is checked during and after every motion.
* After a step with ``completes_item`` the item's routed check
  (:func:`craft_ui.robot.sim.checks.check_fixture`) on the simulated cable fills ``routed``.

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
from craft_ui.planner.plan import ACTIONS, ARMS, Arm, Pose, Step
from craft_ui.robot.backend import (
    ArmState,
    BackendError,
    ConnectOnEnter,
    GripperState,
    RobotState,
    StepResult,
)
from craft_ui.robot.sim import gripper as grip
from craft_ui.robot.sim.checks import RoutedCheck, check_fixture
from craft_ui.robot.sim.config import SimConfig, SimError
from craft_ui.robot.sim.failures import StepFailed, Stopped
from craft_ui.robot.sim.grasp import approach
from craft_ui.robot.sim.motion import LINE_DEVIATION_M, ArmMotion
from craft_ui.robot.sim.scene import SimScene, build_scene
from craft_ui.robot.sim.yaw import HoldAhead, held_yaw_goal
from craft_ui.robot.yumi.model import tool_yaw_rad

Array = npt.NDArray[np.float64]

MAX_SPEED_M_S = 0.5
"""Fastest Cartesian TCP speed a step may ask for."""

LOW_APPROACH_M = 0.01
"""An open gripper sent this low is approaching the cable to take it."""

JAW_TIME_S = 0.3
"""Time given to the jaw to close or open."""

END_REGRASPS = 2
"""A grip on the free end whose tunnel closed without that stretch of cable in it opens and
comes down again where the end now lies, at most this many times."""

REGRASP_LIFT_M = 0.03
"""How far an open cage rises off the cable before it comes down again for a regrasp."""

SETTLE_SPEED_M_S = 0.01
"""The cable counts as at rest when no vertex moves faster than this."""

SETTLE_TIMEOUT_S = 3.0
"""The longest :meth:`SimBackend.settled_cable` waits for the cable to come to rest."""


class SimBackend(ConnectOnEnter):
    """The simulated YuMi with caging grippers on a board.

    Args:
        board: the board to simulate.
        seed: seed of the cable's initial lay.
        gripper: ``craft`` (roller, low friction) or ``caging`` (plain caging jaws).
        realtime: pace the simulation to the wall clock (for the GUI); otherwise as fast as
            the machine allows.
        config: numerical settings (defaults when None).
        lay_xy_m: the cable's initial lay as a polyline (board frame, F0 first: a traced
            cable, as a plan was made from) instead of the seeded one.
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
        lay_xy_m: npt.ArrayLike | None = None,
    ) -> None:
        grip.cage_spec(gripper)  # validates the kind early
        self.board = board
        self.seed = seed
        self.lay_xy_m = None if lay_xy_m is None else np.asarray(lay_xy_m, dtype=np.float64)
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
        self._motion: ArmMotion | None = None
        self._observers: list[tuple[Callable[[SimScene], None], float, list[float]]] = []
        self.last_check: RoutedCheck | None = None

    # -- lifecycle ----------------------------------------------------------------------

    def connect(self) -> None:
        """Build the scene (first call) and arm the backend. After ``stop()`` it re-arms
        without resetting the scene: the cable and robot stay where they stopped."""
        if self._scene is None:
            try:
                sc = build_scene(
                    self.board,
                    self.seed,
                    gripper=self.gripper,
                    config=self.config,
                    lay_xy_m=self.lay_xy_m,
                )
            except SimError as err:
                raise BackendError(str(err)) from None
            self._scene = sc
            self._t0 = sc.time_s
            self._motion = ArmMotion(sc, self.config.control_period_s, lambda: self._tick(sc))
        self._stop.clear()
        self._stopped = False
        self._connected = True

    def close(self) -> None:
        """Stop anything running and release the scene."""
        self._stop.set()
        self._connected = False
        # The motion is kept: a step still running on the released scene ends at its next
        # control period (the stop event), as stopped; connect() builds both anew.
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

    @property
    def motion(self) -> ArmMotion:
        """The arms' commands; BackendError before ``connect()``."""
        if self._motion is None:
            raise BackendError("the simulation is not connected; call connect() first")
        return self._motion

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
                    tcp=Pose(float(p[0]), float(p[1]), float(p[2]), tool_yaw_rad(R)),
                    gripper=self._grip[arm],
                )
            return RobotState(
                time_s=sc.time_s - self._t0,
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
        self._wall_ref = (time.perf_counter(), sc.time_s)
        try:
            for _ in range(max(1, math.ceil(timeout_s / dt))):
                self._tick(sc)
                with sc.lock:
                    now = sc.cable_xyz()
                if float(np.max(np.linalg.norm(now - before, axis=1))) < speed_m_s * dt:
                    break
                before = now
        except Stopped:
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
        t_start = sc.time_s
        self._moving = True
        wall0 = time.perf_counter()
        self._wall_ref = (wall0, t_start)
        try:
            self._validate(step)
            self._run(sc, step)
            self._check_holding(sc)
            routed: bool | None = None
            if step.completes_item:
                self.last_check = self.check(step.fixture, step.sign)
                routed = self.last_check.routed
            return StepResult(step.index, True, duration_s=sc.time_s - t_start, routed=routed)
        except Stopped:
            return StepResult(
                step.index,
                False,
                stopped=True,
                failure="stopped",
                duration_s=sc.time_s - t_start,
            )
        except StepFailed as err:
            return StepResult(
                step.index,
                False,
                failure=f"step {step.index} ({step.arm} arm, {step.phase}): {err}",
                duration_s=sc.time_s - t_start,
                routed=False if step.completes_item else None,
            )
        except SimError as err:
            return StepResult(step.index, False, failure=str(err), duration_s=sc.time_s - t_start)
        finally:
            self._moving = False

    def check(self, fixture_id: int, sign: int) -> RoutedCheck:
        """The routed check of a fixture on the current simulated cable."""
        return check_fixture(self.board, fixture_id, sign, self.cable_xyz())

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
        # An open arm on its way to a grasp chooses the grasp's yaw for the hold ahead.
        self.motion.hold_turn[arm] = (
            None
            if held or step.hold_turn_rad is None
            else HoldAhead(step.hold_turn_rad, step.hold_turn_at_m, step.hold_poses or ())
        )
        if step.action in ("move", "slide"):
            if not held and target[2] <= LOW_APPROACH_M:
                # An open gripper only goes down to the board to take the cable: it comes down
                # over the cable as for a grasp, not onto it beside the pose.
                approach(sc, self.motion, arm, step, other_holds=self._other_holds(arm))
            else:
                # Where the plan prescribes the yaw (a U/Y-clip's slot axis φ, eq. 6) a held
                # tunnel turns toward it rather than with the cable.
                self._move(
                    arm,
                    target,
                    step.pose.yaw_rad,
                    step.speed_m_s,
                    follow=held,
                    yaw_goal=(
                        held_yaw_goal(step.pose.yaw_rad, self._end_side[arm])
                        if (held and step.holds_yaw)
                        else None
                    ),
                )
        elif step.action in ("cage", "grip"):
            if held:
                # Already holding: carry the cable to the pose, then tighten or loosen.
                self._move(arm, target, step.pose.yaw_rad, step.speed_m_s, follow=True)
            else:
                self._approach_and_close(sc, arm, step)
            if step.action == "grip":
                # G_F's initial pinch: its carry to M lifts the cable from F0's exit to it.
                initial_follow = step.primitive == "initial" and step.role == "follow"
                if not sc.pinch(arm, step.from_end_m, past=initial_follow and not held):
                    raise StepFailed("no free cable vertex to pinch")
                self._grip[arm] = GripperState.GRIP
                if step.from_end_m is not None:
                    with sc.lock:
                        p, R = sc.cage_pose(arm)
                        out = float((sc.cable_xyz()[-1] - p) @ R[:, 0])
                    self._end_side[arm] = 1.0 if out >= 0.0 else -1.0
            else:
                sc.unpinch(arm)
                self._grip[arm] = GripperState.CAGE
            if not sc.holds_cable(arm):
                raise StepFailed(
                    f"the gripper closed on nothing: no cable in its jaws at "
                    f"({target[0]:.3f}, {target[1]:.3f}) m"
                )
        elif step.action == "release":
            if self._end_side[arm] is not None:
                self._latch_if_plugged(sc)
            sc.unpinch(arm)
            self._set_jaw(sc, arm, open_=True)
            self._grip[arm] = GripperState.OPEN
            self._end_side[arm] = None
            self._run_for(sc, JAW_TIME_S)
            # The open cage is still around the cable: turning it to the pose's yaw there
            # would rake the cable out of the other gripper; the retreat keeps it too.
            yaw = step.pose.yaw_rad
            if float(np.linalg.norm(target[:2] - self.motion.cmd_pos[arm][:2])) < LINE_DEVIATION_M:
                yaw = self.motion.cmd_yaw[arm]
            self._move(arm, target, yaw, step.speed_m_s, follow=False, allow_flip=False)

    def _approach_and_close(self, sc: SimScene, arm: Arm, step: Step) -> None:
        """Close an open gripper around the cable near the step's pose.

        The open cage is an inverted U (the jaw is out), so it captures the cable by coming
        down over it: it is centred above the nearest cable point within
        :data:`~craft_ui.robot.sim.grasp.SNAP_RADIUS_M` of the pose, aligned with the cable there, lowered until the
        tunnel is centred on the cable (on the board: until the jaw is just under the board
        surface), and the jaw slides in under the cable."""
        approach(sc, self.motion, arm, step, other_holds=self._other_holds(arm))
        self._set_jaw(sc, arm, open_=False)
        self._run_for(sc, JAW_TIME_S)
        # A cage that comes down where the free end lies across another stretch of the
        # cable touches that stretch first and can push the light end aside (t3 boards:
        # 5 cm), closing on the other stretch; a grip there carries a mid-cable point to
        # the socket. As a camera-guided grasp is checked before the carry: open, look
        # again and come down where the end now lies.
        for _ in range(END_REGRASPS):
            if (
                step.from_end_m is None
                or sc.end_stretch_in_tunnel(arm, step.from_end_m) is not None
            ):
                break
            self._set_jaw(sc, arm, open_=True)
            self._run_for(sc, JAW_TIME_S)
            lift = self.motion.cmd_pos[arm] + np.array([0.0, 0.0, REGRASP_LIFT_M])
            self._move(arm, lift, self.motion.cmd_yaw[arm], step.speed_m_s, follow=False)
            approach(sc, self.motion, arm, step, other_holds=self._other_holds(arm))
            self._set_jaw(sc, arm, open_=False)
            self._run_for(sc, JAW_TIME_S)

    def _other_holds(self, arm: Arm) -> bool:
        other: Arm = "left" if arm == "right" else "right"
        return self._grip[other] is not GripperState.OPEN

    def _move(
        self,
        arm: Arm,
        target: Array,
        yaw: float,
        speed: float,
        *,
        follow: bool,
        allow_flip: bool = True,
        yaw_goal: float | None = None,
    ) -> None:
        """:meth:`ArmMotion.move`, knowing whether the arm holds the cable's free end."""
        self.motion.move(
            arm,
            target,
            yaw,
            speed,
            follow=follow,
            allow_flip=allow_flip,
            yaw_goal=yaw_goal,
            holding_end=self._end_side[arm] is not None,
        )

    def _latch_if_plugged(self, sc: SimScene) -> None:
        """A free end let go inside a connector's socket stays there: the connector holds it
        as a plug is held (F0 holds the other end the same way)."""
        with sc.lock:
            for fid in sc.connector_latches():
                if self.check(fid, 0).routed:  # a connector's check: the end inserted
                    sc.latch(fid)
                    return

    def _check_holding(self, sc: SimScene) -> None:
        for arm in ARMS:
            if self._grip[arm] is not GripperState.OPEN and not sc.holds_cable(arm):
                raise StepFailed(f"the {arm} gripper dropped the cable")

    def _set_jaw(self, sc: SimScene, arm: Arm, *, open_: bool) -> None:
        with sc.lock:
            sc.set_jaw(arm, open_=open_)

    def _run_for(self, sc: SimScene, seconds: float) -> None:
        n = max(round(seconds / self.config.control_period_s), 1)
        for _ in range(n):
            self._tick(sc)

    def _tick(self, sc: SimScene) -> None:
        """One control period of physics; honours stop() and real-time pacing."""
        if self._stop.is_set():
            raise Stopped()
        with sc.lock:
            sc.step(self.config.substeps)
            now = sc.time_s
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
