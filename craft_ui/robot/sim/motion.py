"""How a simulated arm moves: the TCP along a straight line, or the joints interpolated.

The TCP follows a straight line to the step's pose with a minimum-jerk profile whose mean
speed is the step's ``speed_m_s``. Every control period one differential-IK step (mink,
joint and velocity limits) turns the profile's pose into joint targets for the arm's
position servos (with velocity feed-forward); the arm's simulated TCP carries the cage (see
:mod:`craft_ui.robot.sim.gripper`). A free move (nothing held) interpolates the joints
instead when that keeps the TCP no lower than the move's lower end, and finishes in joint
space if its straight line runs into a joint limit. Before any motion the target is solved
for reachability on the robot-only model; a target out of reach fails the step with a clear
text and nothing moves. The tunnel's yaw follows :mod:`craft_ui.robot.sim.yaw`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from craft_ui.planner.plan import ARMS, Arm
from craft_ui.robot.profile import MIN_JERK_PEAK_TO_MEAN, min_jerk
from craft_ui.robot.sim import yumi
from craft_ui.robot.sim.failures import StepFailed
from craft_ui.robot.sim.scene import SimScene
from craft_ui.robot.sim.yaw import (
    FOLLOW_PLAN_LIMIT_RAD,
    HoldAhead,
    follow_yaw,
    hold_poses_unreached,
    hold_wrist_margin_rad,
    nearest_equivalent_yaw,
    swung_for_hold,
    toward,
    unwound_goal,
    winding_as_turned,
    within_limits,
    within_of,
)
from craft_ui.robot.yumi.model import JOINT_NUMBERS, tool_down_rotation, tool_yaw_rad
from craft_ui.robot.yumi.wrist import HOLD_MARGIN_RAD

Array = npt.NDArray[np.float64]

YAW_RATE_RAD_S = 3.0
"""Fastest the tunnel turns (about 170°/s)."""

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


UNWOUND_SCORE = -100.0
"""The score of a grasp reached only on the IK's own winding (turning to it from the arm's
joints would wind the wrist's last joint past its limit): below any other candidate's,
the worst of which lose about 18 a turn the wrist would run past its limit over the hold,
or 1 a hold pose out of reach."""


class ArmMotion:
    """The arms' commands on a scene: where each TCP was last sent (``cmd_pos``, board frame),
    its tunnel's yaw (``cmd_yaw``) and joint targets (``q_cmd``), and the moves that change
    them.

    Args:
        sc: the scene.
        dt: the control period, seconds.
        tick: advances the physics one control period (and may raise
            :class:`~craft_ui.robot.sim.failures.Stopped`).
    """

    def __init__(self, sc: SimScene, dt: float, tick: Callable[[], None]) -> None:
        self.sc = sc
        self.dt = dt
        self._tick = tick
        self.cmd_pos: dict[Arm, Array] = {}
        self.cmd_yaw: dict[Arm, float] = {}
        self.q_cmd: dict[Arm, Array] = {}
        self.hold_turn: dict[Arm, HoldAhead | None] = dict.fromkeys(ARMS)
        self._hold_chosen: dict[Arm, tuple[HoldAhead, bool] | None] = dict.fromkeys(ARMS)
        """The hold a grasp's branch was last chosen for, and whether the hold decided it."""
        """The turn the hold after the grasp an open arm is on its way to will make
        (``Step.hold_turn_rad``), set by the backend for each step; None: unknown."""
        for arm in ARMS:
            p, R = sc.tcp_pose(arm)
            self.cmd_pos[arm] = p
            self.cmd_yaw[arm] = tool_yaw_rad(R)
            self.q_cmd[arm] = sc.arm_q(arm)

    def _follow_yaw(self, arm: Arm, current: float) -> float:
        """The yaw that aligns a held tunnel with the cable arriving from F0's side."""
        with self.sc.lock:
            p, _ = self.sc.cage_pose(arm)
            cable = self.sc.cable_xyz()
        return follow_yaw(cable, p, current)

    def _reachable_yaw(
        self,
        arm: Arm,
        target: Array,
        yaws: list[float],
        hold_turn: HoldAhead | None = None,
    ) -> tuple[float, Array]:
        """The first candidate tunnel yaw whose IK solution keeps every joint at least
        :data:`JOINT_MARGIN` of its range from its limits (else the one with the most margin),
        and that solution; StepFailed when none is reachable. Candidates come nearest first,
        so the tunnel turns half a turn only when the wrist needs it. With ``hold_turn`` (the
        turn the hold after this grasp makes), a candidate must also keep the wrist's last
        joint :data:`~craft_ui.robot.yumi.wrist.HOLD_MARGIN_RAD` from its limits over that
        turn; where none does, the one that keeps the most of both."""
        _, yaw, q = self._choose_yaw(arm, target, yaws, hold_turn)
        return yaw, q

    def _choose_yaw(
        self,
        arm: Arm,
        target: Array,
        yaws: list[float],
        hold_turn: HoldAhead | None,
        *,
        swing: bool = False,
    ) -> tuple[float, float, Array]:
        """:meth:`_reachable_yaw` with its score (at least 1: every margin kept; below 0:
        the wrist's last joint would run past a limit over the hold; :data:`UNWOUND_SCORE`:
        reached only on the IK's own winding, in joint space). ``swing``: a
        candidate short of the wrist's room for the hold swings the elbow for it first."""
        ik = self.sc.ik[arm]
        best: tuple[float, float, Array] | None = None
        first_err = None
        for yaw in yaws:
            res = ik.solve(target, tool_down_rotation(yaw), self.q_cmd[arm], max_iters=200)
            if first_err is None:
                first_err = res
            if not res.ok:
                continue
            q = np.asarray(res.q_rad)
            if hold_turn is not None:
                # Which winding the move ends on is the turn's (half a turn either way
                # differ by a whole turn of the last joint), and the hold starts there.
                q = winding_as_turned(ik, self.q_cmd[arm], self.cmd_yaw[arm], q, yaw)
                if swing and (
                    not within_limits(ik, q)
                    or hold_wrist_margin_rad(ik, q, yaw, hold_turn) < HOLD_MARGIN_RAD
                ):
                    q = swung_for_hold(ik, q, yaw, hold_turn, JOINT_MARGIN * (ik.upper - ik.lower))
                if not within_limits(ik, q):
                    # The turn from here would wind the wrist's last joint past its limit
                    # before the grasp; the IK's own winding is reached in joint space (a
                    # free move that runs into the limit finishes there, :meth:`move`). Worst
                    # of all candidates, but a grasp: every candidate failing this way was
                    # reported out of reach with the IK converged (development board
                    # random_t4_s2062, step 3: "out of the left arm's reach (IK error 0.2 mm)").
                    if best is None:
                        best = (UNWOUND_SCORE, yaw, np.asarray(res.q_rad))
                    continue
            margin = float(np.min(np.minimum(q - ik.lower, ik.upper - q) / (ik.upper - ik.lower)))
            score = margin / JOINT_MARGIN
            if hold_turn is not None:
                wrist = hold_wrist_margin_rad(ik, q, yaw, hold_turn) / HOLD_MARGIN_RAD
                score = min(score, wrist)
                # A hold pose out of reach fails the run as surely as a wrist past its
                # limit, and each one more is worse.
                missed = hold_poses_unreached(ik, q, yaw, hold_turn, self.sc.cage.capture_height_m)
                if missed:
                    score = min(score, -1.0 - missed)
            if score >= 1.0:
                return score, yaw, q
            if best is None or score > best[0]:
                best = (score, yaw, q)
        if best is None:
            assert first_err is not None
            raise StepFailed(
                f"target ({target[0]:.3f}, {target[1]:.3f}, {target[2]:.3f}) m is out of the {arm} "
                f"arm's reach (IK error {first_err.position_error_m * 1000:.1f} mm, "
                f"{math.degrees(first_err.rotation_error_rad):.1f}°)"
            )
        return best

    def _choose_for_hold(
        self, arm: Arm, target: Array, yaws: list[float], hold: HoldAhead, *, allow_flip: bool
    ) -> tuple[float, Array]:
        """:meth:`_reachable_yaw` for a grasp with ``hold`` ahead; where every candidate as
        the IK answers it would wind the wrist's last joint past a limit over the hold,
        the candidates again with the elbow swung for the hold
        (:func:`~craft_ui.robot.sim.yaw.swung_for_hold`), and (turning allowed) the last
        joint's other windings: the same jaws a whole turn round, which the free move turns
        them to. A hold of more than a turn may fit only there (a tier-3 loop's 369°: joint
        6 out of room halfway round on one winding, past its limit at the grasp on the
        other). The swing moves the elbow off the posture the IK keeps to, so it is taken
        only where the wrist would otherwise run out (tier4_long keeps its grasps)."""
        score, yaw, q = self._choose_yaw(arm, target, yaws, hold)
        if score >= 0.0:
            return yaw, q
        near = yaws[0]
        more = [near + k * math.pi for k in (2, -2, 3, -3)] if allow_flip else []
        swung = self._choose_yaw(arm, target, [*yaws, *more], hold, swing=True)
        if swung[0] > score:
            return swung[1], swung[2]
        return yaw, q

    def move(
        self,
        arm: Arm,
        target: Array,
        yaw: float,
        speed: float,
        *,
        follow: bool,
        allow_flip: bool = True,
        yaw_goal: float | None = None,
        holding_end: bool = False,
    ) -> None:
        """Move an arm's TCP to ``target``; ``follow``: the tunnel turns with the held cable
        (toward ``yaw_goal`` instead, where the plan prescribes the jaws' yaw);
        ``allow_flip``: a free move may turn the tunnel half a turn if the wrist needs it (not
        next to the cable, where the swing would sweep it away); ``holding_end``: the arm holds
        the cable's free end (its tunnel's yaw counts modulo 2π)."""
        p0 = self.cmd_pos[arm].copy()
        yaw0 = self.cmd_yaw[arm]
        yaw_goal_abs = None
        if follow:
            yaw1, q_goal = self._reachable_yaw(arm, target, [yaw0])
            if yaw_goal is not None:
                yaw_goal_abs = unwound_goal(
                    self.sc.ik[arm], self.q_cmd[arm], yaw_goal, yaw0, holding_end=holding_end
                )
        else:
            near = nearest_equivalent_yaw(yaw, yaw0)
            if self._is_retreat(p0, target):
                # Leaving the cable straight up: turning the open cage while it is still
                # among the cable would sweep the cable away; the next move turns it.
                near = yaw0
                allow_flip = False
            hold = self.hold_turn[arm]
            chosen = self._hold_chosen[arm]
            if hold is not None and chosen is not None and chosen[0] == hold:
                # The grasp's branch is chosen for its hold once, on the way (at the travel
                # height). Where the hold decided it, the moves down over the cable keep it
                # (a half turn there on a fresh prediction sweeps the cable away, dev board
                # t3_s3005); elsewhere they choose as without the hold (tier4_spiral's
                # follower turns for its joints' margin at the cable).
                if chosen[1]:
                    allow_flip = False
                hold = None
            candidates = [near, near - math.pi, near + math.pi] if allow_flip else [near]
            if hold is None:
                yaw1, q_goal = self._reachable_yaw(arm, target, candidates)
            else:
                yaw1, q_goal = self._choose_for_hold(
                    arm, target, candidates, hold, allow_flip=allow_flip
                )
                plain, _ = self._reachable_yaw(arm, target, candidates, None)
                self._hold_chosen[arm] = (hold, abs(plain - yaw1) > 1e-9)
        # The differential IK's null space is pulled toward the goal solution, so it stays on
        # the branch that is known to reach the target instead of running into a limit.
        if not follow and self.joint_path_stays_high(arm, q_goal, p0, target):
            self._move_joints(arm, q_goal, target, yaw1, speed)
            return
        ik = self.sc.ik[arm]
        posture = ik.posture_rad.copy()
        ik.set_posture(q_goal)
        try:
            self._move_line(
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
                holding_end=holding_end,
            )
        except StepFailed:
            if follow:
                raise
            # A free straight line that runs into a limit: finish in joint space instead
            # (from wherever the line got to, so it no longer sweeps low).
            self._move_joints(arm, q_goal, target, yaw1, speed)
        finally:
            ik.set_posture(posture)

    def park(self, arm: Arm, target: Array, speed: float) -> None:
        """Move an empty arm to its parking pose ``target`` (the TCP, board frame, tool down)
        and there turn its joints to the ones the scene was built with
        (:attr:`~craft_ui.robot.sim.scene.SimScene.park_q_rad`): the straight move leaves
        the elbow wherever the arm's last posture put it, and a raised elbow reaches into
        the overhead camera's view, over cable the seeded lay put beside the board."""
        self.move(arm, target, 0.0, speed, follow=False)
        q_park = self.sc.park_q_rad[arm]
        if float(np.max(np.abs(self.q_cmd[arm] - q_park))) > 1e-3:
            self._move_joints(arm, q_park, target, 0.0, speed)

    def _move_line(
        self,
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
        holding_end: bool,
    ) -> None:
        """Move the TCP along the straight line ``p0`` → ``target``. A free move turns the
        tunnel from ``yaw0`` to ``yaw1``; a ``follow`` move turns it toward ``yaw_goal``
        (to exactly ``yaw_goal_abs`` where that is given: the long way round), or else with
        the cable but within :data:`FOLLOW_PLAN_LIMIT_RAD` of the step's ``plan_yaw``."""
        dist = float(np.linalg.norm(target - p0))
        dt = self.dt
        if yaw_goal_abs is not None:
            turn = abs(yaw_goal_abs - yaw0)
        elif yaw_goal is not None:
            turn = abs(toward(yaw_goal, yaw0, holding_end=holding_end) - yaw0)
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
                    want = toward(yaw_goal, yaw_now, holding_end=holding_end)
                else:
                    want = within_of(
                        self._follow_yaw(arm, yaw_now), plan_yaw, FOLLOW_PLAN_LIMIT_RAD
                    )
                step_max = YAW_RATE_RAD_S * dt
                yaw_now += min(max(want - yaw_now, -step_max), step_max)
            else:
                yaw_now = yaw0 + s * (yaw1 - yaw0)
            self.command(arm, p, yaw_now)
            self._tick()
            if k % 10 == 0:
                self.check_tracking(arm)
                if follow and not self.sc.holds_cable(arm):
                    raise StepFailed(f"the {arm} gripper dropped the cable")
        # Let the servo catch up with the final target.
        for _ in range(30):
            if self.tracking_error(arm) < 0.001:
                break
            self.command(arm, target, yaw_now)
            self._tick()
        self.check_tracking(arm)

    @staticmethod
    def _is_retreat(p0: Array, target: Array) -> bool:
        """Whether a move goes up from among the cable, about vertically."""
        return (
            float(p0[2]) < CABLE_CLEARANCE_M
            and float(target[2]) > float(p0[2])
            and float(np.linalg.norm(target[:2] - p0[:2])) < LINE_DEVIATION_M
        )

    def joint_path_stays_high(self, arm: Arm, q_goal: Array, p0: Array, target: Array) -> bool:
        """Whether the joint-space path to ``q_goal`` keeps the TCP no lower than the lower end
        of the move, and close to the straight line wherever it is among the cable (below
        :data:`CABLE_CLEARANCE_M`): an open cage sweeping low would drag the cable along."""
        q0 = self.q_cmd[arm]
        floor = min(float(p0[2]), float(target[2])) - 0.005
        seg = target - p0
        seg_len2 = max(float(seg @ seg), 1e-12)
        for s in np.linspace(0.0, 1.0, 21)[1:-1]:
            p, _ = self.sc.ik[arm].fk(q0 + s * (q_goal - q0))
            if p[2] < floor:
                return False
            if p[2] < CABLE_CLEARANCE_M:
                u = min(max(float((p - p0) @ seg) / seg_len2, 0.0), 1.0)
                if float(np.linalg.norm(p - (p0 + u * seg))) > LINE_DEVIATION_M:
                    return False
        return True

    def _move_joints(
        self, arm: Arm, q_goal: Array, target: Array, yaw: float, speed: float
    ) -> None:
        """A free move (nothing held): interpolate the joints to the IK solution of the target,
        minimum-jerk, taking as long as the TCP distance at ``speed`` or the joint velocity
        limits need. Only a held cable needs the straight Cartesian line."""
        q0 = self.q_cmd[arm].copy()
        dist = float(np.linalg.norm(target - self.cmd_pos[arm]))
        dt = self.dt
        vmax = self.sc.ik[arm].vmax
        # The minimum-jerk peak speed is 1.875 times the mean.
        t_joint = float(np.max(MIN_JERK_PEAK_TO_MEAN * np.abs(q_goal - q0) / vmax))
        n = max(math.ceil(max(dist / speed, t_joint, dt) / dt), 1)
        lead = yumi.SERVO_KV / yumi.SERVO_KP
        for k in range(1, n + 1):
            q_prev = self.q_cmd[arm]
            q = q0 + min_jerk(k / n) * (q_goal - q0)
            self.q_cmd[arm] = q
            self.sc.command_arm(arm, q + lead * (q - q_prev) / dt)
            self._tick()
        self.cmd_pos[arm] = target.copy()
        self.cmd_yaw[arm] = yaw
        for _ in range(30):
            if self.tracking_error(arm) < 0.001:
                break
            self.sc.command_arm(arm, q_goal)
            self._tick()
        self.check_tracking(arm)

    def command(self, arm: Arm, p: Array, yaw: float) -> None:
        dt = self.dt
        q_prev = self.q_cmd[arm]
        q = self.sc.ik[arm].step(q_prev, p, tool_down_rotation(yaw), dt)
        self.q_cmd[arm] = q
        self.cmd_pos[arm] = p.copy()
        self.cmd_yaw[arm] = yaw
        qd = (q - q_prev) / dt
        lead = yumi.SERVO_KV / yumi.SERVO_KP  # velocity feed-forward
        self.sc.command_arm(arm, q + lead * qd)

    def tracking_error(self, arm: Arm) -> float:
        with self.sc.lock:
            p, _ = self.sc.tcp_pose(arm)
        return float(np.linalg.norm(p - self.cmd_pos[arm]))

    def check_tracking(self, arm: Arm) -> None:
        err = self.tracking_error(arm)
        if err > TRACKING_LIMIT_M:
            ik = self.sc.ik[arm]
            q = self.q_cmd[arm]
            at_limit = [
                f"joint {JOINT_NUMBERS[k]}"
                for k in range(7)
                if min(q[k] - ik.lower[k], ik.upper[k] - q[k]) < math.radians(1.0)
            ]
            why = (
                f"{' and '.join(at_limit)} at {'its limit' if len(at_limit) == 1 else 'their limits'}"
                if at_limit
                else "out of reach or at a singularity"
            )
            turned = math.degrees(self.cmd_yaw[arm])
            raise StepFailed(
                f"the {arm} arm cannot follow the path ({why}; TCP {err * 1000:.0f} mm off its "
                f"command, tool yaw {turned:+.0f}°)"
            )
