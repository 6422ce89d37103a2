"""Inverse kinematics of one YuMi arm, on a robot-only MuJoCo model.

The primary solver is mink (QP-based differential IK with joint-position and joint-velocity
limits); when mink raises (an infeasible QP near a limit) a damped-least-squares step on
``mj_jacSite`` is used instead, with the same limits enforced by clamping. IK never runs on
the simulation model: the cable's hundreds of DOFs would only slow it down (notes/mujoco.md §3).

Targets are TCP poses in the model's world frame (the board frame in the simulation), the
tool pointing down and the tunnel axis (the TCP's x) at a yaw; see
:func:`~craft_ui.robot.yumi.model.tool_down_rotation`. :class:`MinkToolDownSolver` offers the
same IK in the robot frame to the GUI's preview of a simulated run.
"""

# pyright: reportAttributeAccessIssue=false
# (mujoco's compiled bindings ship no type information pyright can read)

from __future__ import annotations

import math
import threading

import mink
import mujoco
import numpy as np
import numpy.typing as npt

from craft_ui.planner.plan import Arm
from craft_ui.robot.sim import yumi
from craft_ui.robot.yumi.model import (
    HOME_RAD,
    JOINT_LOWER_RAD,
    JOINT_UPPER_RAD,
    JOINT_VMAX_RAD_S,
    READY_RAD,
    IkResult,
    tool_down_rotation,
)

Array = npt.NDArray[np.float64]

POSITION_TOLERANCE_M = 2e-3
"""A converged solution is within this distance of the target position."""

ROTATION_TOLERANCE_RAD = math.radians(3.0)
"""… and within this angle of the target orientation."""

SWIVEL_STEP_RAD = math.radians(2.0)
SWIVEL_MAX_STEPS = 90
"""The self-motion walk of :meth:`ArmIk.swivel`: the most any joint turns a step, and how
many steps it takes at most (up to 180° of the fastest joint)."""

SWIVEL_MIN_SHARE = 0.05
"""Where the moved joint's share of the self-motion is below this, the walk stops."""


def rotation_error_rad(R_a: Array, R_b: Array) -> float:
    """Angle of the rotation taking R_b to R_a."""
    cos = (float(np.trace(R_a.T @ R_b)) - 1.0) / 2.0
    return math.acos(min(max(cos, -1.0), 1.0))


class ArmIk:
    """IK for one arm of a robot placed at ``base_pos``/``base_yaw_rad`` in the world.

    Not thread-safe per call, but guarded by a lock so one instance can be shared.
    """

    def __init__(
        self,
        arm: Arm,
        *,
        base_pos: npt.ArrayLike = (0.0, 0.0, 0.0),
        base_yaw_rad: float = 0.0,
        posture_rad: npt.ArrayLike | None = None,
    ) -> None:
        self.arm: Arm = arm
        self.model = mujoco.MjModel.from_xml_string(
            yumi.robot_only_xml(arm, base_pos=base_pos, base_yaw_rad=base_yaw_rad)
        )
        self.data = mujoco.MjData(self.model)
        self._site = mujoco.mj_name2id(
            self.model, mujoco.mjtObj.mjOBJ_SITE, yumi.tcp_site_name(arm)
        )
        self.lower = JOINT_LOWER_RAD.copy()
        self.upper = JOINT_UPPER_RAD.copy()
        self.vmax = JOINT_VMAX_RAD_S.copy()
        self._lock = threading.Lock()
        self._cfg = mink.Configuration(self.model)
        self._frame = mink.FrameTask(
            yumi.tcp_site_name(arm),
            "site",
            position_cost=1.0,
            orientation_cost=0.3,
            lm_damping=1e-3,
        )
        self._posture = mink.PostureTask(self.model, cost=2e-3)
        self.posture_rad = np.asarray(
            posture_rad if posture_rad is not None else HOME_RAD[arm], dtype=float
        )
        self._posture.set_target(self.posture_rad)
        names = [yumi.joint_name(arm, k) for k in range(7)]
        self._limits: list[mink.Limit] = [
            mink.ConfigurationLimit(self.model, gain=0.95),
            mink.VelocityLimit(self.model, dict(zip(names, self.vmax.tolist(), strict=True))),
        ]

    # -- kinematics ---------------------------------------------------------------------

    def fk(self, q_rad: npt.ArrayLike) -> tuple[Array, Array]:
        """TCP position and rotation (world frame) at joint angles ``q_rad``."""
        with self._lock:
            return self._fk(np.asarray(q_rad, dtype=float))

    def _fk(self, q: Array) -> tuple[Array, Array]:
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)
        site = self.data.site_xpos[self._site].copy()
        R = self.data.site_xmat[self._site].reshape(3, 3).copy()
        return site, R

    def set_posture(self, posture_rad: npt.ArrayLike) -> None:
        """The configuration the null space is pulled toward."""
        self.posture_rad = np.asarray(posture_rad, dtype=float)
        self._posture.set_target(self.posture_rad)

    # -- solvers ------------------------------------------------------------------------

    def step(self, q_rad: npt.ArrayLike, target_pos: Array, target_R: Array, dt: float) -> Array:
        """One differential-IK step of length ``dt`` from ``q_rad`` toward the target, within the
        joint-position and joint-velocity limits. Returns the new joint angles."""
        with self._lock:
            return self._step(np.asarray(q_rad, dtype=float), target_pos, target_R, dt)[0]

    def _step(self, q: Array, p: Array, R: Array, dt: float) -> tuple[Array, str]:
        try:
            self._cfg.update(q)
            self._frame.set_target(
                mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(R), p)
            )
            vel = mink.solve_ik(
                self._cfg,
                [self._frame, self._posture],
                dt,
                "daqp",
                damping=1e-3,
                limits=self._limits,
            )
            q_new = q + vel * dt
            solver = "mink"
        except (mink.MinkError, ValueError, np.linalg.LinAlgError):
            q_new = self._dls_step(q, p, R, dt)
            solver = "dls"
        return np.clip(q_new, self.lower, self.upper), solver

    def _jacobian(self, q: Array) -> tuple[Array, Array, Array]:
        """The TCP's position, rotation and 6×7 Jacobian (linear over angular) at ``q``."""
        pos, R_now = self._fk(q)
        mujoco.mj_comPos(self.model, self.data)  # the Jacobian needs the com-based frames
        jacp = np.zeros((3, self.model.nv))
        jacr = np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, self.data, jacp, jacr, self._site)
        return pos, R_now, np.vstack([jacp, jacr])

    def _dls_step(self, q: Array, p: Array, R: Array, dt: float) -> Array:
        """Damped least squares on the 6-D pose error with a null-space pull to the posture;
        joint speeds are scaled into the velocity limits."""
        pos, R_now, J = self._jacobian(q)
        e_rot = _rotation_vector(R @ R_now.T)
        err = np.concatenate([p - pos, 0.5 * e_rot])
        lam = 1e-2
        JJt = J @ J.T + lam**2 * np.eye(6)
        dq = J.T @ np.linalg.solve(JJt, err)
        N = np.eye(7) - J.T @ np.linalg.solve(JJt, J)
        dq += N @ (0.05 * (self.posture_rad - q))
        scale = float(np.max(np.abs(dq) / (self.vmax * dt)))
        if scale > 1.0:
            dq /= scale
        return q + dq

    def swivel(
        self, q_rad: npt.ArrayLike, joint: int, goal_rad: float, margin_rad: npt.ArrayLike
    ) -> Array:
        """``q_rad`` moved along the arm's self-motion (the seven joints' one redundant
        direction: the elbow swings about the shoulder–wrist line and the TCP stays put)
        until joint ``joint`` is at ``goal_rad``, or as far as the other joints allow:
        none may come nearer than ``margin_rad`` (per joint, or one for all) to a limit, or
        where it already is, half that more. ``joint`` itself may start past its limits (a
        winding a whole turn out) and is only walked toward ``goal_rad``.

        With the tool down the self-motion turns the last joint against the arm's share of
        the tool's yaw, so it moves that joint tens of degrees at a fixed pose: room the
        IK's answer nearest its seed does not look for."""
        with self._lock:
            q = np.asarray(q_rad, dtype=float).copy()
            p0, R0 = self._fk(q)
            margin = np.broadcast_to(np.asarray(margin_rad, dtype=float), q.shape)
            lower, upper = self.lower + margin, self.upper - margin
            floor = np.minimum(np.minimum(q - lower, upper - q), 0.0) - 0.5 * margin
            for _ in range(SWIVEL_MAX_STEPS):
                left = goal_rad - float(q[joint])
                if abs(left) < 1e-3:
                    break
                _, _, J = self._jacobian(q)
                v = np.linalg.svd(J)[2][-1]
                if abs(float(v[joint])) < SWIVEL_MIN_SHARE:
                    break  # the self-motion hardly moves that joint here
                v *= math.copysign(1.0, left * float(v[joint]))
                dq = v * min(
                    SWIVEL_STEP_RAD / float(np.max(np.abs(v))), abs(left / float(v[joint]))
                )
                q_new = q + dq
                for _ in range(2):  # back onto the pose the step left to first order
                    pos, R_now, J = self._jacobian(q_new)
                    err = np.concatenate([p0 - pos, 0.5 * _rotation_vector(R0 @ R_now.T)])
                    q_new = q_new + np.linalg.lstsq(J, err, rcond=None)[0]
                # A joint already past the margin may lose half the margin more (the
                # self-motion is curved: one leaving the margin at first may come back
                # into it further on); the others keep it.
                worse = np.minimum(q_new - lower, upper - q_new) < floor
                worse[joint] = False
                if np.any(worse):
                    break
                q = q_new
            return q

    def solve(
        self,
        target_pos: npt.ArrayLike,
        target_R: Array,
        q_seed: npt.ArrayLike,
        *,
        max_iters: int = 150,
        dt: float = 0.05,
        solver: str = "mink",
    ) -> IkResult:
        """Converge to a target from a seed (used to check reachability before moving).

        The iteration uses the same limited steps as :meth:`step`, so a solution it finds is
        one the arm can track (``solver="dls"`` uses only the damped-least-squares fallback); a target outside the arm's reach or joint limits ends with
        ``ok=False`` and the remaining error.
        """
        p = np.asarray(target_pos, dtype=float)
        use_dls = solver == "dls"
        res = self._solve_from(p, target_R, np.asarray(q_seed, dtype=float), max_iters, dt, use_dls)
        if res.ok:
            return res
        # A far target may need another branch: retry from the posture the arm is pulled to,
        # then from the ready and the home pose, where the planner's reach table counts a
        # point reached (:mod:`craft_ui.robot.yumi.reach_table`). The simulator's posture is
        # the parking pose's joints, not the home pose, and without these the right arm
        # 0.2 m past the mid-plane was sent to poses the table holds 4–6 cm deep and came
        # 4–18 mm short (development boards random_t4_s2061: an insert; random_t4_s2067,
        # random_t3_s2066: the last item's pull).
        tried = [np.asarray(q_seed, dtype=float)]
        for seed in (self.posture_rad, READY_RAD[self.arm], HOME_RAD[self.arm]):
            if any(np.allclose(seed, q) for q in tried):
                continue  # the reach table's own solve seeds the ready pose, posture home
            tried.append(seed)
            alt = self._solve_from(p, target_R, seed, max_iters, dt, use_dls)
            if alt.ok:
                return alt
            if alt.position_error_m < res.position_error_m:
                res = alt
        return res

    def _solve_from(
        self, p: Array, target_R: Array, q_seed: Array, max_iters: int, dt: float, use_dls: bool
    ) -> IkResult:
        with self._lock:
            q = np.clip(q_seed, self.lower, self.upper)
            best: tuple[float, Array, float, float] | None = None
            solver = "mink"
            used = 0
            for k in range(1, max_iters + 1):
                used = k
                if use_dls:
                    q, solver = (
                        np.clip(self._dls_step(q, p, target_R, dt), self.lower, self.upper),
                        "dls",
                    )
                else:
                    q, solver = self._step(q, p, target_R, dt)
                pos, R_now = self._fk(q)
                e_p = float(np.linalg.norm(pos - p))
                e_r = rotation_error_rad(R_now, target_R)
                score = e_p + 0.05 * e_r
                if best is None or score < best[0]:
                    best = (score, q.copy(), e_p, e_r)
                if e_p < 0.2 * POSITION_TOLERANCE_M and e_r < 0.2 * ROTATION_TOLERANCE_RAD:
                    break
            assert best is not None
            _, q_best, e_p, e_r = best
            ok = e_p <= POSITION_TOLERANCE_M and e_r <= ROTATION_TOLERANCE_RAD
            return IkResult(q_best, ok, e_p, e_r, used, solver)


def _rotation_vector(R: Array) -> Array:
    """Axis·angle of a rotation matrix."""
    cos = (float(np.trace(R)) - 1.0) / 2.0
    angle = math.acos(min(max(cos, -1.0), 1.0))
    if angle < 1e-9:
        return np.zeros(3)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = math.sin(angle)
    if s < 1e-6:
        # Near π: take the axis from the symmetric part.
        A = (R + np.eye(3)) / 2.0
        axis = A[:, int(np.argmax(np.diag(A)))]
        return unit_vec(axis) * angle
    return w * (angle / (2.0 * s))


def unit_vec(v: Array) -> Array:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


class MinkToolDownSolver:
    """:meth:`ArmIk.solve` in the robot frame, as a
    :class:`~craft_ui.robot.yumi.model.ToolDownSolver` (the simulator's IK, for previewing a
    simulated run). One robot-only model per arm, built on first use."""

    def __init__(self) -> None:
        self._ik: dict[Arm, ArmIk] = {}

    def solve_tool_down(
        self, arm: Arm, xyz_robot_m: npt.ArrayLike, yaw_robot_rad: float, q_seed_rad: npt.ArrayLike
    ) -> IkResult:
        ik = self._ik.get(arm)
        if ik is None:
            ik = self._ik[arm] = ArmIk(arm)
        return ik.solve(xyz_robot_m, tool_down_rotation(yaw_robot_rad), q_seed_rad, max_iters=200)
