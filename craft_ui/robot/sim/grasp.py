"""Where an open cage goes to take the cable: the local correction a camera-guided grasp
makes around the plan's pose, on the simulated cable.

A board-level grasp is centred over the nearest cable point within :data:`SNAP_RADIUS_M` of
the pose and aligned with the cable there; a grasp ``from_end_m`` takes the cable that far
from its free end, wherever that point lies within :data:`END_SEARCH_M` of the pose (what a
camera tracing the cable finds), its tunnel turned so that the end sticks out ahead.
:func:`approach` brings the open cage down there, looking again as it comes.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from craft_ui.geometry import arc_lengths, point_at_arc, true_runs
from craft_ui.planner.plan import Arm, Role, Step
from craft_ui.robot.sim.failures import StepFailed
from craft_ui.robot.sim.motion import ArmMotion
from craft_ui.robot.sim.scene import SimScene

Array = npt.NDArray[np.float64]

SNAP_RADIUS_M = 0.03
"""A board-level grasp is centred on the nearest cable point within this distance."""

DESCENT_SPEED_M_S = 0.05
"""Speed of the last vertical approach of a board-level grasp."""

END_SEARCH_M = 0.5
"""A grasp ``from_end_m`` looks for that point of the cable this far around its pose (what an
overhead camera tracing the cable would find)."""


def cage_height(cable_z: float, capture: float) -> float:
    """Where an open cage's centre goes to take the cable at height ``cable_z``: on it, but
    no lower than the capture height, and at it for a cable lying on the board (the jaw goes
    in under the board surface)."""
    z = max(cable_z, capture)
    return capture if z - capture < 0.003 else z


def stretch_nearest_along(d: Array, s: Array, s_held: float, *, before: bool) -> int:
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


def grasp_point(
    cable: Array,
    target: Array,
    yaw: float,
    role: Role,
    *,
    held_at: Array | None,
    capture_m: float,
    cable_radius_m: float,
) -> tuple[Array, float]:
    """Where to centre an open cage to capture the cable near ``target``, and its yaw.

    Where several stretches of cable pass within :data:`SNAP_RADIUS_M` (a long free
    tail lying across the routed part), and the other gripper holds the cable, the
    stretch nearest the held point *along the cable* on the role's side of it is taken:
    a follower grasps between F0 and the leader (between the last fixture and the
    leader, eq. 7, and in a hand swap), a leader past the follower (G0 past GF). That is
    where a camera-guided grasp that traces the cable from F0 would put it too.

    Args:
        cable: the simulated cable (N, 3), F0 first.
        target: the plan's grasp position; yaw: its yaw (kept where no cable is near).
        role: the grasping arm's role in the step.
        held_at: where the other gripper holds the cable, or None.
        capture_m: the lowest a cage centre can be (its jaw's face on the board).
        cable_radius_m: the cable's radius.
    """
    target = target.copy()
    # Nearest in 3-D, so a grasp on the board does not pick a stretch of cable in the air.
    goal = np.array([target[0], target[1], max(target[2], cable_radius_m)])
    d = np.linalg.norm(cable - goal, axis=1)
    s = arc_lengths(cable)
    k = int(np.argmin(d))
    if held_at is not None and d[k] <= SNAP_RADIUS_M:
        s_held = float(s[int(np.argmin(np.linalg.norm(cable - held_at, axis=1)))])
        k = stretch_nearest_along(d, s, s_held, before=role == "follow")
    if d[k] <= SNAP_RADIUS_M:
        a, _ = point_at_arc(cable, float(s[k]) - 0.02)
        b, _ = point_at_arc(cable, float(s[k]) + 0.02)
        tangent = b[:2] - a[:2]
        yaw = math.atan2(tangent[1], tangent[0])
        u = tangent / max(float(np.linalg.norm(tangent)), 1e-9)
        # The point of the cable nearest the pose, no more than 2 cm from vertex k.
        along = min(max(float(np.dot(target[:2] - cable[k, :2], u)), -0.02), 0.02)
        pt, _ = point_at_arc(cable, float(s[k]) + along)
        target = np.array([pt[0], pt[1], cage_height(float(pt[2]), capture_m)])
    target[2] = max(target[2], capture_m)
    return target, yaw


def end_grasp_point(
    cable: Array, pose: Array, from_end_m: float, *, capture_m: float
) -> tuple[Array, float]:
    """Where to centre an open cage to take the cable ``from_end_m`` from its free end,
    and the yaw that points the tunnel's +x toward the end.

    Raises:
        StepFailed: that point of the cable is not within :data:`END_SEARCH_M` of
            ``pose``.
    """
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
    z = cage_height(float(pt[2]), capture_m)
    return np.array([pt[0], pt[1], z]), yaw


def approach(sc: SimScene, motion: ArmMotion, arm: Arm, step: Step, *, other_holds: bool) -> None:
    """Bring an open cage down over the cable near the step's pose.

    The open cage is an inverted U (the jaw is out), so it captures the cable by coming down
    over it: it is centred above the grasp point (:func:`grasp_point`, or
    :func:`end_grasp_point` for a step ``from_end_m``), aligned with the cable there, and
    lowered until the tunnel is centred on the cable (on the board: until the jaw is just
    under the board surface). ``other_holds``: the other gripper holds the cable.
    """
    with sc.lock:
        sc.set_jaw(arm, open_=True)
    capture = sc.cage.capture_height_m
    other: Arm = "left" if arm == "right" else "right"

    def look(near: Array, yaw: float) -> tuple[Array, float]:
        with sc.lock:
            cable = sc.cable_xyz()
            held_at = sc.cage_pose(other)[0] if other_holds else None
        if step.from_end_m is not None:
            return end_grasp_point(
                cable, np.array(step.pose.xyz), step.from_end_m, capture_m=capture
            )
        return grasp_point(
            cable,
            near,
            yaw,
            step.role,
            held_at=held_at,
            capture_m=capture,
            cable_radius_m=sc.board.cable.radius_m,
        )

    def move(target: Array, yaw: float, speed: float, *, allow_flip: bool = False) -> None:
        motion.move(arm, target, yaw, speed, follow=False, allow_flip=allow_flip)

    target, yaw = look(np.array(step.pose.xyz), step.pose.yaw_rad)
    if float(np.linalg.norm(motion.cmd_pos[arm] - target)) < 0.004:
        return  # already down over the cable (the previous step came down to it)
    above = np.array([target[0], target[1], target[2] + 0.03])
    move(above, yaw, step.speed_m_s, allow_flip=True)
    # The cable may have moved while the gripper came: look again before going down.
    target, yaw = look(target, yaw)
    above = np.array([target[0], target[1], target[2] + 0.03])
    move(above, yaw, DESCENT_SPEED_M_S)
    speed = min(step.speed_m_s, DESCENT_SPEED_M_S)
    move(target, yaw, speed)
    # A lifted stretch may have fallen meanwhile (it was let go, or slid off a fixture):
    # follow it down, over it first at this height (the cage is above the cable).
    for _ in range(2):
        lower, yaw_l = look(target, yaw)
        if float(target[2] - lower[2]) < 0.004:
            break
        over = np.array([lower[0], lower[1], target[2]])
        target, yaw = lower, yaw_l
        move(over, yaw, speed)
        move(target, yaw, speed)
