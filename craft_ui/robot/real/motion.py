"""Joint paths of the real YuMi: a step's Cartesian target as EGM samples, and the move to ready.

Everything here is planned before anything moves (an unreachable target fails with nothing
sent) and is a pure function of the board, the config and the start joints, so the
backend's preflight and its execution plan the same path.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board
from craft_ui.planner.plan import ARMS, Arm, Step
from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.backend import GripperState
from craft_ui.robot.profile import MIN_JERK_PEAK_TO_MEAN, min_jerk
from craft_ui.robot.real.config import YuMiConfig
from craft_ui.robot.real.egm import angle_error_rad
from craft_ui.robot.yumi.model import JOINT_NUMBERS
from craft_ui.robot.yumi.wrist import JOINT6, hold_room_rad

READY_CLEARANCE_M = 0.10
"""Least distance between the two arms' elbows, wrists and TCPs along the move to ready."""
READY_MIN_HEIGHT_M = 0.03
"""Least TCP height above the board top along the move to ready."""


@dataclasses.dataclass(frozen=True)
class ReadyMove:
    """The joint move of both arms from where they are to the ready pose.

    Attributes:
        q_start_rad: each arm's start joints (physical order).
        q_goal_rad: each arm's ready joints (:data:`~craft_ui.robot.yumi_kinematics.READY_RAD`).
        samples_rad: each arm's joint samples, one per EGM period, same count for both.
        duration_s: how long the move takes.
        tcp_path_robot_m: each arm's TCP along the move (robot frame), for a preview.
    """

    q_start_rad: dict[Arm, tuple[float, ...]]
    q_goal_rad: dict[Arm, tuple[float, ...]]
    samples_rad: dict[Arm, npt.NDArray[np.float64]]
    duration_s: float
    tcp_path_robot_m: dict[Arm, npt.NDArray[np.float64]]

    @property
    def needed(self) -> bool:
        """False when both arms already stand at the ready pose."""
        return len(self.samples_rad["left"]) > 0


class MotionPlanner:
    """Plans the real backend's joint paths (see the module docstring)."""

    def __init__(self, board: Board, config: YuMiConfig) -> None:
        self.board = board
        self.config = config

    def trajectory(
        self, step: Step, q_start: npt.NDArray[np.float64], gripper: GripperState
    ) -> npt.NDArray[np.float64] | str:
        """Joint samples, one per EGM period, to the step's pose (or a one-line reason why not).

        The goal is solved first (with restarts); the TCP then follows a straight line whose
        waypoints are solved with the null space pulled toward the goal's solution, so the
        path stays on the branch that reaches it. If no straight path exists (a joint limit
        in the way), a joint-space move is used when its TCP stays inside the workspace and
        no lower than the lower of its two ends.
        """
        cfg = self.config
        arm = step.arm
        T0 = yk.fk(arm, q_start)
        p0 = T0[:3, 3]
        yaw0 = yk.tool_yaw_rad(T0[:3, :3])
        p1 = self.board.placement.robot_from_board(step.pose.xyz)
        yaw1 = step.pose.yaw_rad + math.radians(self.board.placement.yaw_deg)
        length_m = float(np.linalg.norm(p1 - p0))
        tilt = float(np.linalg.norm(T0[:3, 2] - np.array([0.0, 0.0, -1.0])))
        # Parallel jaws are symmetric: ψ and ψ + π cage the cable alike; take the shorter
        # turn, or the other one if only it is reachable.
        d_short = math.remainder(yaw1 - yaw0, math.pi)
        d_long = d_short - math.copysign(math.pi, d_short) if d_short != 0 else math.pi
        if length_m < 1e-4 and abs(d_short) < math.radians(0.2) and tilt < 1e-3:
            return np.empty((0, 7))
        goal = None
        d_yaw = d_short
        options = []
        for d in (d_short, d_long):
            r = yk.solve_ik(arm, yk.tool_down_target(p1, yaw0 + d), q_start)
            if r.ok:
                options.append((d, r))
                if gripper is not GripperState.OPEN:
                    break  # a held cable turns the short way
        if options and step.hold_turn_rad is not None and gripper is GripperState.OPEN:
            # The grasp's hold ahead is known: of the jaws' two yaws take the one whose
            # wrist (joint 6) keeps the most room over the whole turn the hold will make;
            # the other can wind it into its limit mid-wrap, with nothing left to unwind it.
            turn = step.hold_turn_rad
            d_yaw, goal = max(options, key=lambda o: hold_wrist_room_rad(arm, o[1].q_rad, turn))
        elif options:
            # An empty gripper may take either yaw: take the one leaving the wrist (joint 6)
            # the most room, so a caged wrap that follows does not run it into its limit.
            d_yaw, goal = min(options, key=lambda o: abs(float(o[1].q_rad[JOINT6])))
        if goal is None:
            x, y, z = step.pose.xyz
            return (
                f"step {step.index}: the {arm} arm cannot reach ({x:.3f}, {y:.3f}, {z:.3f}) m "
                f"(board frame) at yaw {step.pose.yaw_deg:.0f}°"
            )
        n = max(
            1,
            math.ceil(
                max(length_m / cfg.waypoint_spacing_m, abs(d_yaw) / math.radians(1.0), tilt * 50)
            ),
        )
        waypoints, q_failed = self._straight_path(
            arm, q_start, T0, p1, yaw0, d_yaw, tilt, n, goal.q_rad
        )
        if waypoints is None and gripper is GripperState.OPEN:
            # Only an empty gripper may leave the straight line: a held cable would be dragged.
            waypoints = self._joint_path(arm, q_start, goal.q_rad, p0, p1)
        if waypoints is None:
            return (
                f"step {step.index}: the {arm} arm has no safe path to ({step.pose.x_m:.3f}, "
                f"{step.pose.y_m:.3f}, {step.pose.z_m:.3f}) m: the straight line leaves its reach "
                f"on the present elbow and wrist branch (nearest limit: {_nearest_limit(q_failed)}); "
                "a hand swap or another grasp yaw would free it"
            )
        n = len(waypoints) - 1
        Q = np.array(waypoints)
        # Time each segment by its slowest limit (TCP speed, joint speeds), then lay a
        # minimum-jerk profile over that time-distance: its peak rate is 1.875× the mean.
        vmax = yk.JOINT_VMAX_RAD_S * cfg.joint_speed_fraction
        seg_s = np.maximum(
            np.max(np.abs(np.diff(Q, axis=0)) / vmax, axis=1),
            length_m / n / step.speed_m_s,
        )
        u_knots = np.concatenate([[0.0], np.cumsum(seg_s)])
        T_s = MIN_JERK_PEAK_TO_MEAN * max(float(u_knots[-1]), 0.05)
        ticks = max(1, math.ceil(T_s / cfg.egm_period_s))
        tau = np.arange(1, ticks + 1) / ticks
        u = min_jerk(tau) * u_knots[-1]
        return np.stack([np.interp(u, u_knots, Q[:, k]) for k in range(7)], axis=1)

    def _straight_path(
        self,
        arm: Arm,
        q_start: npt.NDArray[np.float64],
        T0: npt.NDArray[np.float64],
        p1: npt.NDArray[np.float64],
        yaw0: float,
        d_yaw: float,
        tilt: float,
        n: int,
        q_goal: npt.NDArray[np.float64],
    ) -> tuple[list[npt.NDArray[np.float64]] | None, npt.NDArray[np.float64]]:
        """Joint waypoints of the straight TCP line (None where it cannot be followed), and
        the configuration where following toward the goal broke down (for the message).

        Two ways of spending the arm's redundancy are tried: pulled toward the goal's
        solution (stays on the branch known to reach it), then, where that goal lies on
        another branch, pulled only away from the joint limits (stays on the present
        branch, turning the elbow away from a limit it would otherwise run into).
        """
        p0 = T0[:3, 3]
        margin = np.radians(20.0)
        q_failed = q_start
        for pull in ("goal", "limits"):
            waypoints = [q_start]
            q = q_start
            for k in range(1, n + 1):
                s = k / n
                T = yk.tool_down_target(p0 + s * (p1 - p0), yaw0 + s * d_yaw)
                if k < n and tilt > 1e-3:
                    # Bring a tilted tool down gradually along the path.
                    T[:3, :3] = _slerp(T0[:3, :3], T[:3, :3], s)
                last = k == n
                posture = (
                    q_goal
                    if pull == "goal"
                    else np.clip(q, yk.JOINT_LOWER_RAD + margin, yk.JOINT_UPPER_RAD - margin)
                )
                r = yk.solve_ik_once(
                    arm,
                    T,
                    q,
                    max_iterations=200 if last else 60,
                    tol_m=1e-4 if last else 5e-4,
                    tol_rad=2e-3 if last else 1e-2,
                    posture_rad=posture,
                    posture_gain=0.1 if pull == "goal" else 0.5,
                )
                if not r.ok or angle_error_rad(r.q_rad, q) > 0.35:
                    if pull == "goal":
                        q_failed = r.q_rad
                    break
                q = r.q_rad
                waypoints.append(q)
            else:
                return waypoints, q_failed
        return None, q_failed

    def _joint_path(
        self,
        arm: Arm,
        q_start: npt.NDArray[np.float64],
        q_goal: npt.NDArray[np.float64],
        p0: npt.NDArray[np.float64],
        p1: npt.NDArray[np.float64],
    ) -> list[npt.NDArray[np.float64]] | None:
        """A joint-space line, if its TCP stays in the workspace and above the lower end."""
        n = max(2, math.ceil(float(np.max(np.abs(q_goal - q_start))) / math.radians(1.0)))
        z_min = min(float(p0[2]), float(p1[2])) - 1e-3
        path = [q_start + (k / n) * (q_goal - q_start) for k in range(n + 1)]
        for q in path:
            p = yk.fk(arm, q)[:3, 3]
            if p[2] < z_min or not self.board.workspace.contains_robot(p, tol_m=0.02):
                return None
        return path

    def ready_move(self, q_start: dict[Arm, npt.NDArray[np.float64]]) -> ReadyMove | str:
        """Both arms' joint-space move to the ready pose, or one line saying why it is unsafe.

        A straight line in joint space, time-scaled with a minimum-jerk profile at
        ``ready_speed_fraction`` of the joint speed limits, both arms arriving together.
        Checked at every sample: joint limits, the TCPs above the board top, and the wrists
        and TCPs of the two arms apart (the arms come from anywhere, ABB's calibration pose
        included).
        """
        cfg = self.config
        vmax = yk.JOINT_VMAX_RAD_S * cfg.ready_speed_fraction
        goal = {arm: np.asarray(yk.READY_RAD[arm], dtype=float) for arm in ARMS}
        start = {arm: np.asarray(q_start[arm], dtype=float) for arm in ARMS}
        span_s = max(float(np.max(np.abs(goal[a] - start[a]) / vmax)) for a in ARMS)
        if span_s < math.radians(0.1) / float(np.min(vmax)):
            empty: dict[Arm, npt.NDArray[np.float64]] = {arm: np.empty((0, 7)) for arm in ARMS}
            return ReadyMove(
                {a: tuple(start[a].tolist()) for a in ARMS},
                {a: tuple(goal[a].tolist()) for a in ARMS},
                empty,
                0.0,
                {a: yk.fk(a, start[a])[None, :3, 3] for a in ARMS},
            )
        T_s = MIN_JERK_PEAK_TO_MEAN * span_s
        ticks = max(1, math.ceil(T_s / cfg.egm_period_s))
        s = min_jerk(np.arange(1, ticks + 1) / ticks)
        samples: dict[Arm, npt.NDArray[np.float64]] = {
            a: start[a] + s[:, None] * (goal[a] - start[a]) for a in ARMS
        }
        board_top_z = float(self.board.placement.xyz_m[2])
        tcp: dict[Arm, list[npt.NDArray[np.float64]]] = {a: [] for a in ARMS}
        check_every = max(1, ticks // 200)
        for k in [*range(0, ticks, check_every), ticks - 1]:
            points: dict[Arm, tuple[npt.NDArray[np.float64], ...]] = {}
            for a in ARMS:
                q = samples[a][k]
                if np.any(q < yk.JOINT_LOWER_RAD - 1e-9) or np.any(q > yk.JOINT_UPPER_RAD + 1e-9):
                    return f"move to ready: the {a} arm starts outside its joint limits ({_nearest_limit(q)})"
                frames = yk.joint_frames(a, q)
                p_tcp = frames[-1][:3, 3]
                if p_tcp[2] < board_top_z + READY_MIN_HEIGHT_M:
                    return (
                        f"move to ready: the {a} arm's TCP would pass {100 * (p_tcp[2] - board_top_z):.0f} cm "
                        "above the board top: jog it up, then connect"
                    )
                points[a] = (frames[3][:3, 3], frames[5][:3, 3], p_tcp)  # elbow, wrist, TCP
                tcp[a].append(p_tcp)
            gap = min(
                float(np.linalg.norm(pl - pr)) for pl in points["left"] for pr in points["right"]
            )
            if gap < READY_CLEARANCE_M:
                return (
                    f"move to ready: the arms would come within {100 * gap:.0f} cm of each other "
                    "on the way: jog them apart, then connect"
                )
        return ReadyMove(
            {a: tuple(start[a].tolist()) for a in ARMS},
            {a: tuple(goal[a].tolist()) for a in ARMS},
            samples,
            ticks * cfg.egm_period_s,
            {a: np.array(tcp[a]) for a in ARMS},
        )


def hold_wrist_room_rad(
    arm: Arm, q_rad: npt.NDArray[np.float64], turn_rad: tuple[float, float]
) -> float:
    """The least room (radians; negative past a limit) the wrist's joint 6 keeps to its
    limits from ``q_rad`` through a hold that turns the tool by ``turn_rad`` (least, most)
    (:func:`~craft_ui.robot.yumi.wrist.hold_room_rad` by the numpy chain; the joint after a
    turn is predicted from the turn alone)."""
    return hold_room_rad(lambda q: yk.fk(arm, q)[:3, :3], q_rad, turn_rad)


def _nearest_limit(q: npt.NDArray[np.float64]) -> str:
    """'joint 6 at -220° (limit -229°)': the joint closest to one of its limits."""
    to_lower = q - yk.JOINT_LOWER_RAD
    to_upper = yk.JOINT_UPPER_RAD - q
    k = int(np.argmin(np.minimum(to_lower, to_upper)))
    limit = yk.JOINT_LOWER_RAD[k] if to_lower[k] < to_upper[k] else yk.JOINT_UPPER_RAD[k]
    return (
        f"joint {JOINT_NUMBERS[k]} at {math.degrees(q[k]):.0f}° (limit {math.degrees(limit):.0f}°)"
    )


def _slerp(
    R0: npt.NDArray[np.float64], R1: npt.NDArray[np.float64], s: float
) -> npt.NDArray[np.float64]:
    """Rotation a fraction ``s`` of the way from ``R0`` to ``R1`` (about their relative axis)."""
    R_rel = R1 @ R0.T
    cos_a = float(np.clip((np.trace(R_rel) - 1.0) / 2.0, -1.0, 1.0))
    angle = math.acos(cos_a)
    if angle < 1e-9:
        return R1.copy()
    axis = np.array(
        [R_rel[2, 1] - R_rel[1, 2], R_rel[0, 2] - R_rel[2, 0], R_rel[1, 0] - R_rel[0, 1]]
    )
    norm = float(np.linalg.norm(axis))
    if norm < 1e-9:
        return R1.copy() if s > 0.5 else R0.copy()
    axis /= norm
    a = s * angle
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R_s = np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K
    return R_s @ R0
