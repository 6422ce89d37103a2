"""The planner's reach table against the simulator's IK that made it
(craft_ui.robot.yumi.reach_table)."""

from __future__ import annotations

from craft_ui.robot.sim.ik import ArmIk
from craft_ui.robot.yumi.reach_table import EDGE_M, check, reached, row


def test_a_rows_edges_are_found_to_the_bisections_step() -> None:
    ik = ArmIk("left")
    spans = row(0.25, 0.0, 0.0)
    assert len(spans) == 2
    start = spans[0]
    # The left arm with the jaws at 0° gives out about 0.24 m across the mid-plane, between
    # two grid points; the stored start is reached, a bisection step further is not.
    assert -0.25 < start < -0.225
    assert reached(ik, 0.25, start, 0.0, 0.0)
    assert not reached(ik, 0.25, start - EDGE_M - 1e-4, 0.0, 0.0)


def test_the_table_accepts_no_pose_about_the_edge_that_the_ik_does_not_reach() -> None:
    # Each arm's own IK (the right arm's, not the left's mirror), on poses drawn about the
    # edge of its reach across the mid-plane; a reading of the grid as "reached where any
    # grid point around is" accepted about a quarter of the unreached ones.
    counts = check(30, seed=0)
    assert counts.poses - counts.ik_reached >= 5  # the draw holds unreached poses
    assert counts.false_accepts == 0


def test_a_row_is_walked_past_a_point_the_ik_misses_between_reached_ones() -> None:
    # With the jaws at 40°, 0.26 m out, the IK from the ready pose misses y ≈ −0.175 m
    # (another branch) but reaches on to about −0.265 m: the stretch beyond is kept.
    ik = ArmIk("left")
    spans = row(0.26, 0.0, 40.0)
    assert len(spans) == 4
    assert spans[0] < -0.25 < spans[1] < -0.175 < spans[2]
    assert reached(ik, 0.26, -0.25, 0.0, 40.0)
    assert not reached(ik, 0.26, -0.175, 0.0, 40.0)


def test_the_simulators_ik_reaches_what_the_table_does_from_wherever_its_posture_is() -> None:
    """The table counts a pose reached from the ready or the home pose; the simulator's IK
    solves from the arm's joints and retries from its posture, which the scene sets to the
    parking pose. Development board random_t4_s2067's last pull: the right arm 0.2 m past
    the mid-plane, reached from the home pose only, came 15 mm short from the other two."""
    import math

    import numpy as np

    from craft_ui.planner.arm_reach import arm_reaches
    from craft_ui.robot.yumi.model import tool_down_rotation

    ik = ArmIk("right")
    q = np.array([2.84, -1.5, -2.94, -0.91, 1.41, -0.66, -3.08])  # the arm's joints then
    ik.set_posture(q)
    target = np.array([0.3624, 0.2042, 0.0035])  # robot frame
    yaw = math.radians(262.1)
    assert arm_reaches("right", float(target[0]), float(target[1]), float(target[2]), yaw)
    res = ik.solve(target, tool_down_rotation(yaw), q, max_iters=200)
    assert res.ok, res.position_error_m
