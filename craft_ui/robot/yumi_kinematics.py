"""ABB YuMi (IRB 14000) arm kinematics in pure numpy: forward kinematics and damped least-squares IK.

The chain, limits, poses and frames are the one table of :mod:`craft_ui.robot.yumi.model`
(which documents them); this solver is the one the real backend and the GUI's preview of a
real run use. Its TCP is the real arm's: the gripper base turned a quarter turn about z
(:data:`~craft_ui.robot.yumi.model.R_GRIPPER_TCP_FINGERS`), so that, as everywhere, the TCP's
x axis lies along the cable the jaws hold.

Joint vectors are always in ABB's **physical order** (1, 2, 7, 3, 4, 5, 6), radians.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from craft_ui.planner.plan import Arm
from craft_ui.robot.yumi.model import (
    ARM_BASE,
    BASE_LINK_Z_M,
    CHAIN,
    FLANGE_TO_GRIPPER,
    HOME_RAD,
    JOINT_LOWER_RAD,
    JOINT_UPPER_RAD,
    JOINT_VMAX_RAD_S,
    R_GRIPPER_TCP_FINGERS,
    READY_RAD,
    TCP_OFFSET_M,
    IkResult,
    Origin,
    tool_down_rotation,
    tool_down_target,
    tool_yaw_rad,
)

__all__ = [
    "HOME_RAD",
    "JOINT_LOWER_RAD",
    "JOINT_UPPER_RAD",
    "JOINT_VMAX_RAD_S",
    "READY_RAD",
    "IkResult",
    "NumpyToolDownSolver",
    "fk",
    "jacobian",
    "joint_frames",
    "solve_ik",
    "solve_ik_once",
    "tool_down_rotation",
    "tool_down_target",
    "tool_yaw_rad",
]


def _rpy(roll: float, pitch: float, yaw: float) -> npt.NDArray[np.float64]:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) · Ry(pitch) · Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _transform(
    xyz: tuple[float, float, float], rpy: tuple[float, float, float]
) -> npt.NDArray[np.float64]:
    T = np.eye(4)
    T[:3, :3] = _rpy(*rpy)
    T[:3, 3] = xyz
    return T


def _origin(o: Origin, dz: float = 0.0) -> npt.NDArray[np.float64]:
    return _transform((o.xyz[0], o.xyz[1], o.xyz[2] + dz), o.rpy)


_CHAIN: tuple[npt.NDArray[np.float64], ...] = tuple(_origin(o) for o in CHAIN)
_T_BASE = {arm: _origin(o, BASE_LINK_Z_M) for arm, o in ARM_BASE.items()}
_T_GRIPPER_TCP = _transform((0.0, 0.0, TCP_OFFSET_M), (0.0, 0.0, 0.0))
_T_GRIPPER_TCP[:3, :3] = R_GRIPPER_TCP_FINGERS
_T_FLANGE_TCP = _origin(FLANGE_TO_GRIPPER) @ _T_GRIPPER_TCP


def _rot_z(q: float) -> npt.NDArray[np.float64]:
    c, s = math.cos(q), math.sin(q)
    T = np.eye(4)
    T[0, 0], T[0, 1], T[1, 0], T[1, 1] = c, -s, s, c
    return T


def joint_frames(arm: Arm, q_rad: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], ...]:
    """The 7 joint frames (after each joint's rotation) and the TCP frame, in the robot frame.

    Args:
        arm: which arm.
        q_rad: 7 joint angles, physical order, radians.

    Returns:
        8 homogeneous 4×4 transforms ``T_robot_joint_k`` (k = 0…6) then ``T_robot_tcp``.
    """
    q = np.asarray(q_rad, dtype=float)
    if q.shape != (7,):
        raise ValueError(f"q_rad must have 7 joint angles (physical order), got shape {q.shape}")
    frames = []
    T = _T_BASE[arm] @ _rot_z(q[0])
    frames.append(T)
    for k, T_parent_child in enumerate(_CHAIN, start=1):
        T = T @ T_parent_child @ _rot_z(q[k])
        frames.append(T)
    frames.append(T @ _T_FLANGE_TCP)
    return tuple(frames)


def fk(arm: Arm, q_rad: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``T_robot_tcp``: the TCP pose (4×4) of one arm for joint angles ``q_rad`` (physical order)."""
    return joint_frames(arm, q_rad)[-1]


def jacobian(arm: Arm, q_rad: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """The TCP's geometric Jacobian (6×7): rows (v_x, v_y, v_z, ω_x, ω_y, ω_z) in the robot frame."""
    frames = joint_frames(arm, q_rad)
    p_tcp = frames[-1][:3, 3]
    J = np.empty((6, 7))
    for k in range(7):
        z = frames[k][:3, 2]
        J[:3, k] = np.cross(z, p_tcp - frames[k][:3, 3])
        J[3:, k] = z
    return J


def _rotation_error(
    R_target: npt.NDArray[np.float64], R: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """Axis-angle vector (robot frame) rotating ``R`` onto ``R_target``."""
    R_err = R_target @ R.T
    cos_a = float(np.clip((np.trace(R_err) - 1.0) / 2.0, -1.0, 1.0))
    angle = math.acos(cos_a)
    v = np.array([R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0], R_err[1, 0] - R_err[0, 1]])
    if angle < 1e-9:
        return 0.5 * v
    sin_a = math.sin(angle)
    if sin_a < 1e-6:
        # Near π the skew part vanishes: take the axis from the symmetric part.
        axis = np.sqrt(np.clip((np.diag(R_err) + 1.0) / 2.0, 0.0, None))
        k = int(np.argmax(axis))
        signs = np.sign(R_err[k] + R_err[:, k])
        signs[k] = 1.0
        return angle * axis * signs
    return angle / (2.0 * sin_a) * v


def solve_ik(
    arm: Arm,
    T_robot_tcp_target: npt.NDArray[np.float64],
    q_seed_rad: npt.ArrayLike | None = None,
    *,
    restarts: int = 12,
    **options: float,
) -> IkResult:
    """:func:`solve_ik_once`, retried from fixed perturbations of the ready pose if it fails.

    DLS with clamped joint limits can stall against a limit; deterministic restarts (the
    seed without the posture pull, perturbations of the ready pose, then seeds anywhere
    within the limits) find a solution where there is one, nearest branches first.

    Args:
        arm: which arm.
        T_robot_tcp_target: the wanted TCP pose (4×4, robot frame).
        q_seed_rad: first seed (physical order); :data:`READY_RAD` if None.
        restarts: extra attempts after the first.
        **options: passed to :func:`solve_ik_once`.

    Returns:
        The first result that meets the tolerances, else the one with the least position error.
    """
    best = solve_ik_once(arm, T_robot_tcp_target, q_seed_rad, **options)  # type: ignore[arg-type]
    if best.ok or restarts <= 0:
        return best
    rng = np.random.default_rng(0)
    for k in range(restarts):
        opts = dict(options)
        if k == 0:
            seed = READY_RAD[arm] if q_seed_rad is None else np.asarray(q_seed_rad, dtype=float)
            opts["posture_gain"] = 0.0
        elif k < restarts // 2:
            seed = READY_RAD[arm] + rng.normal(0.0, 0.5, 7)
        else:
            # Other elbow and wrist branches: anywhere within the limits.
            seed = rng.uniform(JOINT_LOWER_RAD, JOINT_UPPER_RAD)
            opts["posture_gain"] = 0.0
        r = solve_ik_once(arm, T_robot_tcp_target, seed, **opts)  # type: ignore[arg-type]
        if r.ok:
            return r
        if r.position_error_m < best.position_error_m:
            best = r
    return best


def solve_ik_once(
    arm: Arm,
    T_robot_tcp_target: npt.NDArray[np.float64],
    q_seed_rad: npt.ArrayLike | None = None,
    *,
    max_iterations: int = 200,
    tol_m: float = 1e-4,
    tol_rad: float = 1e-3,
    damping: float = 0.05,
    max_step_rad: float = 0.2,
    posture_gain: float = 0.05,
    posture_rad: npt.ArrayLike | None = None,
) -> IkResult:
    """Damped least-squares IK for one arm's TCP pose, joint limits by clamping.

    The redundant (7th) degree of freedom is resolved by a null-space pull toward
    :data:`READY_RAD`, so successive solves along a path stay on one elbow branch.

    Args:
        arm: which arm.
        T_robot_tcp_target: the wanted TCP pose (4×4, robot frame).
        q_seed_rad: start configuration (physical order); :data:`READY_RAD` if None.
        max_iterations: iteration bound.
        tol_m: position tolerance, metres.
        tol_rad: orientation tolerance, radians.
        damping: DLS damping λ (the solve is ``Jᵀ(JJᵀ + λ²I)⁻¹ e``).
        max_step_rad: largest joint change per iteration, radians.
        posture_gain: weight of the null-space pull toward the posture.
        posture_rad: the posture the null space is pulled toward; :data:`READY_RAD` if None.
            Following a path, pulling toward the goal's solution keeps every waypoint on the
            branch known to reach the goal.

    Returns:
        The best configuration found; ``ok`` says whether it meets the tolerances.
    """
    q = np.array(READY_RAD[arm] if q_seed_rad is None else q_seed_rad, dtype=float)
    q = np.clip(q, JOINT_LOWER_RAD, JOINT_UPPER_RAD)
    posture = READY_RAD[arm] if posture_rad is None else np.asarray(posture_rad, dtype=float)
    p_target = T_robot_tcp_target[:3, 3]
    R_target = T_robot_tcp_target[:3, :3]
    lam2 = damping**2
    # Weight orientation error by a lever arm so metres and radians are commensurate.
    w_rot = 0.1
    err_p = err_r = math.inf
    it = 0
    for it in range(1, max_iterations + 1):
        frames = joint_frames(arm, q)
        T = frames[-1]
        e_p = p_target - T[:3, 3]
        e_r = _rotation_error(R_target, T[:3, :3])
        err_p, err_r = float(np.linalg.norm(e_p)), float(np.linalg.norm(e_r))
        if err_p <= tol_m and err_r <= tol_rad:
            return IkResult(q, True, err_p, err_r, it - 1, "numpy")
        J = np.empty((6, 7))
        p_tcp = T[:3, 3]
        for k in range(7):
            z = frames[k][:3, 2]
            J[:3, k] = np.cross(z, p_tcp - frames[k][:3, 3])
            J[3:, k] = z * w_rot
        e = np.concatenate([e_p, e_r * w_rot])
        JJt = J @ J.T
        dq = J.T @ np.linalg.solve(JJt + lam2 * np.eye(6), e)
        # Null-space projector of the damped pseudo-inverse.
        J_pinv = J.T @ np.linalg.inv(JJt + 1e-6 * np.eye(6))
        dq += (np.eye(7) - J_pinv @ J) @ (posture_gain * (posture - q))
        step = float(np.max(np.abs(dq)))
        if step > max_step_rad:
            dq *= max_step_rad / step
        q = np.clip(q + dq, JOINT_LOWER_RAD, JOINT_UPPER_RAD)
    T = fk(arm, q)
    err_p = float(np.linalg.norm(p_target - T[:3, 3]))
    err_r = float(np.linalg.norm(_rotation_error(R_target, T[:3, :3])))
    return IkResult(q, err_p <= tol_m and err_r <= tol_rad, err_p, err_r, it, "numpy")


class NumpyToolDownSolver:
    """:func:`solve_ik` as a :class:`~craft_ui.robot.yumi.model.ToolDownSolver` (the real
    backend's IK, for previewing a real run)."""

    def solve_tool_down(
        self, arm: Arm, xyz_robot_m: npt.ArrayLike, yaw_robot_rad: float, q_seed_rad: npt.ArrayLike
    ) -> IkResult:
        return solve_ik(arm, tool_down_target(xyz_robot_m, yaw_robot_rad), q_seed_rad)
