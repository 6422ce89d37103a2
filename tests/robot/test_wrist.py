"""The wrist's room over a hold (robot.yumi.wrist): one rule, the same answer from both
backends' kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from craft_ui.planner.plan import ARMS, Arm
from craft_ui.robot.real.motion import hold_wrist_room_rad
from craft_ui.robot.yumi.model import READY_RAD, tool_down_rotation
from craft_ui.robot.yumi.wrist import (
    JOINT6,
    JOINT6_LOWER_RAD,
    JOINT6_UPPER_RAD,
    centred_joint6_rad,
    hold_joint6_rad,
    hold_room_rad,
    joint6_room_rad,
    joint6_yaw_rate,
)


def _turning_back(q: np.ndarray) -> np.ndarray:
    # A tool held down whose yaw turns against joint 6 (rate −1).
    return tool_down_rotation(-float(q[JOINT6]))


def _q(q6_rad: float) -> np.ndarray:
    q = np.zeros(7)
    q[JOINT6] = q6_rad
    return q


def test_joint6_s_room_is_to_its_nearer_limit_and_negative_past_it() -> None:
    assert joint6_room_rad([0.0]) == pytest.approx(JOINT6_UPPER_RAD)
    assert joint6_room_rad([0.0, JOINT6_UPPER_RAD - 0.3]) == pytest.approx(0.3)
    assert joint6_room_rad([JOINT6_LOWER_RAD - 0.1]) == pytest.approx(-0.1)


def test_the_turn_moves_joint6_by_its_yaw_rate() -> None:
    assert joint6_yaw_rate(_turning_back, _q(1.0)) == pytest.approx(-1.0)
    # Rate −1: turning the jaws +3 rad takes joint 6 from 1.0 down to −2.0, 2.0 from −4.0.
    room = hold_room_rad(_turning_back, _q(1.0), (0.0, 3.0))
    assert room == pytest.approx(-2.0 - JOINT6_LOWER_RAD)
    # The other way round the same turn winds it past its upper limit.
    assert hold_room_rad(_turning_back, _q(1.0), (-3.0, 0.0)) < 0.0


def test_where_the_ik_knows_joint6_its_angle_counts_beside_the_turn_s() -> None:
    # The IK's arm at the hold's end may be on a branch the arm following the hold never
    # reaches: the worse of the two counts. Turned +3 rad at rate −1 joint 6 goes to −3.0;
    # the IK's 0.5 there leaves more room, the turn's less.
    known = hold_room_rad(_turning_back, _q(0.0), (0.0, 3.0), (None, 0.5))
    assert known == pytest.approx(-3.0 - JOINT6_LOWER_RAD)
    worse = hold_room_rad(_turning_back, _q(0.0), (0.0, 1.0), (None, JOINT6_UPPER_RAD - 0.2))
    assert worse == pytest.approx(0.2)
    ends = hold_joint6_rad(_turning_back, _q(0.0), (0.0, 3.0), (None, 0.5))
    assert sorted(ends) == pytest.approx([-3.0, 0.0, 0.0, 0.5])


def test_joint6_is_aimed_where_the_hold_s_sweep_lies_midway_between_its_limits() -> None:
    # A hold sweeping joint 6 from −0.2 rad (the grasp) to +5.0 rad: past the upper limit
    # as it stands; started 2.4 rad lower, it keeps the same room to both limits.
    goal = centred_joint6_rad(-0.2, [-0.2, 5.0])
    assert goal == pytest.approx(-2.6)
    assert joint6_room_rad([goal, goal + 5.2]) == pytest.approx(JOINT6_UPPER_RAD - (goal + 5.2))
    assert goal - JOINT6_LOWER_RAD == pytest.approx(JOINT6_UPPER_RAD - (goal + 5.2))


def test_a_joint6_that_does_not_turn_the_yaw_predicts_nothing() -> None:
    def tilted(q: np.ndarray) -> np.ndarray:
        return np.eye(3)  # joint 6 not about a vertical tool axis

    assert joint6_yaw_rate(tilted, _q(0.0)) is None
    assert hold_room_rad(tilted, _q(0.5), (-3.0, 3.0)) == pytest.approx(JOINT6_UPPER_RAD - 0.5)


@pytest.mark.parametrize("arm", ARMS)
def test_the_simulator_and_the_real_arm_predict_the_same_room(arm: Arm) -> None:
    # The simulator (MuJoCo chain) and the real backend (numpy chain) choose a grasp's yaw
    # by the same room; turned toward either limit, they must agree on it.
    from craft_ui.robot.sim.ik import ArmIk
    from craft_ui.robot.sim.yaw import HoldAhead, hold_wrist_margin_rad

    ik = ArmIk(arm)
    q = np.asarray(READY_RAD[arm], dtype=float)
    _, R = ik.fk(q)
    yaw = math.atan2(float(R[1, 0]), float(R[0, 0]))
    standing = joint6_room_rad([float(q[JOINT6])])
    for turn in ((0.0, math.radians(200.0)), (math.radians(-250.0), 0.0)):
        sim = hold_wrist_margin_rad(ik, q, yaw, HoldAhead(turn, None))
        real = hold_wrist_room_rad(arm, q, turn)
        assert sim == pytest.approx(real, abs=math.radians(0.5))
        assert real < standing - math.radians(10.0)  # the turn counted, not joint 6 alone
