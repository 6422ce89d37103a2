"""A grasp chosen for a hold of more than a turn: the elbow's swing (the arm's self-motion)
and the last joint's other winding give the wrist the room the IK's first answer lacks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from craft_ui.planner.plan import HoldPose
from craft_ui.robot.sim import SimBackend
from craft_ui.robot.sim.ik import ArmIk, rotation_error_rad
from craft_ui.robot.sim.yaw import HoldAhead, hold_poses_unreached, hold_wrist_margin_rad
from craft_ui.robot.yumi.model import READY_RAD
from craft_ui.robot.yumi.wrist import HOLD_MARGIN_RAD, JOINT6
from tests.robot.sim.test_sim_backend import _board, _grasp_across_the_cable  # pyright: ignore[reportPrivateUsage]


@pytest.mark.parametrize("way", [-1.0, 1.0])
def test_the_elbow_s_swing_turns_joint6_and_keeps_the_tcp_where_it_is(way: float) -> None:
    ik = ArmIk("right")
    q = np.asarray(READY_RAD["right"], dtype=float)
    margin = np.full(7, math.radians(5.0))
    goal = float(q[JOINT6]) + way * math.radians(30.0)
    swung = ik.swivel(q, JOINT6, goal, margin)
    assert swung[JOINT6] == pytest.approx(goal, abs=math.radians(0.5))
    # The other joints moved too (a swing, not a turn of joint 6 alone), within the margin.
    others = np.delete(swung - q, JOINT6)
    assert float(np.max(np.abs(others))) > math.radians(5.0)
    assert np.all(swung >= ik.lower + margin - 1e-9) and np.all(swung <= ik.upper - margin + 1e-9)
    p0, R0 = ik.fk(q)
    p1, R1 = ik.fk(swung)
    assert float(np.linalg.norm(p1 - p0)) < 1e-4
    assert rotation_error_rad(R1, R0) < math.radians(0.1)


def test_the_swing_stops_where_another_joint_would_leave_its_margin() -> None:
    ik = ArmIk("right")
    q = np.asarray(READY_RAD["right"], dtype=float)
    margin = np.full(7, math.radians(5.0))
    swung = ik.swivel(q, JOINT6, float(q[JOINT6]) + math.radians(170.0), margin)
    assert float(swung[JOINT6] - q[JOINT6]) < math.radians(170.0)
    room = np.minimum(swung - ik.lower, ik.upper - swung)
    assert float(np.min(np.delete(room, JOINT6))) >= 0.5 * math.radians(5.0) - 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("turn_deg", [(-380.0, 0.0), (0.0, 380.0)])
def test_a_grasp_for_a_hold_of_more_than_a_turn_leaves_the_wrist_room(
    turn_deg: tuple[float, float],
) -> None:
    # 380° of the last joint's 458°: of the jaws' two yaws and the joint's windings, none
    # that the IK answers nearest its seed leaves the joint 20° to each limit (a tier-3
    # loop's grasp: joint 6 out of room halfway round); swinging the elbow moves it there.
    hold = HoldAhead((math.radians(turn_deg[0]), math.radians(turn_deg[1])), None)
    b = SimBackend(_board(), seed=2)
    with b:
        m = b.motion
        p, cable_yaw, _ = _grasp_across_the_cable(b)
        m.hold_turn["right"] = hold
        m.move("right", np.array([p[0], p[1], 0.06]), cable_yaw, 0.1, follow=False)
        ik = b.scene.ik["right"]
        q = m.q_cmd["right"]
        assert hold_wrist_margin_rad(ik, q, m.cmd_yaw["right"], hold) >= HOLD_MARGIN_RAD
        assert np.all(q >= ik.lower) and np.all(q <= ik.upper)
        # The arm is where it was sent, the jaws along the cable (either way round).
        tcp, R = b.scene.tcp_pose("right")
        assert float(np.linalg.norm(tcp - np.array([p[0], p[1], 0.06]))) < 0.003
        yaw = math.atan2(float(R[1, 0]), float(R[0, 0]))
        assert abs(math.sin(yaw - cable_yaw)) < math.sin(math.radians(5.0))


@pytest.mark.slow
def test_the_elbow_swings_only_where_the_wrist_would_run_out_without_it() -> None:
    # The swing takes the elbow off the posture the IK keeps to, so a hold that fits as the
    # IK answers (200°) is grasped as without it; one that fits no yaw so (380°) is swung.
    b = SimBackend(_board(), seed=2)
    with b:
        m = b.motion
        swung: list[bool] = []
        choose = m._choose_yaw  # pyright: ignore[reportPrivateUsage]

        def spy(arm, target, yaws, hold_turn, *, swing=False):  # type: ignore[no-untyped-def]
            swung.append(swing)
            return choose(arm, target, yaws, hold_turn, swing=swing)

        m._choose_yaw = spy  # type: ignore[method-assign]  # pyright: ignore[reportPrivateUsage]
        p, cable_yaw, _ = _grasp_across_the_cable(b)
        for turn_deg, want in ((200.0, False), (380.0, True)):
            swung.clear()
            m.hold_turn["right"] = HoldAhead((0.0, math.radians(turn_deg)), None)
            m.move(
                "right", np.array([p[0], p[1], 0.06 + 0.01 * want]), cable_yaw, 0.1, follow=False
            )
            assert any(swung) == want, turn_deg


@pytest.mark.slow
def test_a_grasp_takes_the_half_turn_that_reaches_every_pose_of_its_hold() -> None:
    # The jaws' two grasp yaws stay half a turn apart all through the hold; a hold pose
    # near the edge of the reach that the nearest yaw cannot reach (a hand swap's pull on
    # a tier-4 board, 14 mm short) makes the grasp take the other one.
    pose = HoldPose((0.36, -0.08, 0.01), 0.0)
    b = SimBackend(_board(), seed=2)
    with b:
        m = b.motion
        ik = b.scene.ik["right"]
        p, cable_yaw, _ = _grasp_across_the_cable(b)
        above = np.array([p[0], p[1], 0.06])
        m.move("right", above, cable_yaw, 0.1, follow=False)
        blind = HoldAhead((0.0, 0.0), None)
        hold = HoldAhead((0.0, 0.0), None, (pose,))
        nearest = m.cmd_yaw["right"]
        assert math.cos(nearest - cable_yaw) > 0.99  # without the hold: the nearest yaw
        low = b.scene.cage.capture_height_m
        assert hold_poses_unreached(ik, m.q_cmd["right"], nearest, hold, low) == 1
        m.hold_turn["right"] = hold
        m.move("right", above + np.array([0.0, 0.0, 0.01]), cable_yaw, 0.1, follow=False)
        assert math.cos(m.cmd_yaw["right"] - cable_yaw) < -0.99  # the other half-turn
        assert hold_poses_unreached(ik, m.q_cmd["right"], m.cmd_yaw["right"], hold, low) == 0
        assert hold_poses_unreached(ik, m.q_cmd["right"], m.cmd_yaw["right"], blind, low) == 0


@pytest.mark.slow
def test_a_grasp_whose_every_turn_winds_the_wrist_past_its_limit_takes_the_iks_winding(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # Every candidate yaw reached, but the turn from the arm's joints to each would wind the
    # last joint a turn past its limit: the grasp is taken on the IK's own winding (a joint
    # move), not reported out of reach with the IK converged (development board
    # random_t4_s2062, step 3: "out of the left arm's reach (IK error 0.2 mm)").
    import craft_ui.robot.sim.motion as motion

    def past_the_limit(ik, q0, yaw0, q1, yaw1):  # type: ignore[no-untyped-def]
        out = np.array(q1, dtype=float)
        out[-1] = float(ik.upper[-1]) + 1.0
        return out

    monkeypatch.setattr(motion, "winding_as_turned", past_the_limit)
    b = SimBackend(_board(), seed=2)
    with b:
        m = b.motion
        p, cable_yaw, _ = _grasp_across_the_cable(b)
        m.hold_turn["right"] = HoldAhead((0.0, math.radians(90.0)), None)
        target = np.array([p[0], p[1], 0.06])
        m.move("right", target, cable_yaw, 0.1, follow=False)
        tcp, _ = b.scene.tcp_pose("right")
        assert float(np.linalg.norm(tcp - target)) < 0.003
        ik = b.scene.ik["right"]
        q = m.q_cmd["right"]
        assert np.all(q >= ik.lower) and np.all(q <= ik.upper)
