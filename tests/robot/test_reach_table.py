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
