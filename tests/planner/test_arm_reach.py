"""Each waypoint is checked against the reach of the arm that takes it, at its yaw."""

from __future__ import annotations

import math

import numpy as np
import pytest

from craft_ui.board import Placement, Workspace
from craft_ui.errors import PlanError
from craft_ui.planner._steps import StepWriter, route_stops
from craft_ui.planner.arm_reach import arm_reaches
from craft_ui.planner.difficulty import difficulty
from craft_ui.planner.params import PlannerParams
from craft_ui.planner.plan import Arm
from tests.boards import make_board


def test_an_arm_across_the_mid_plane_reaches_some_yaws_and_not_others() -> None:
    # 0.25 m into the right arm's half, the left arm's IK reaches the jaws across the
    # robot's x axis but not along it; the right arm the same, mirrored.
    for yaw_deg in (0.0, 30.0, 180.0):
        assert not arm_reaches("left", 0.25, -0.253, 0.004, math.radians(yaw_deg))
        assert not arm_reaches("right", 0.25, 0.253, 0.004, math.radians(-yaw_deg))
    for yaw_deg in (60.0, 90.0, 120.0):
        assert arm_reaches("left", 0.25, -0.253, 0.004, math.radians(yaw_deg))
        assert arm_reaches("right", 0.25, 0.253, 0.004, math.radians(-yaw_deg))
    # Each arm on its own side, and beyond the table (left to the workspace box).
    assert arm_reaches("right", 0.25, -0.253, 0.004, 0.0)
    assert arm_reaches("left", 0.60, -0.253, 0.004, 0.0)


# Poses at the edge of an arm's reach across the mid-plane that the simulator's IK does not
# reach (robot frame, yaw in degrees; the IK's remaining position error from the ready
# pose, ``craft_ui.robot.sim.ik.ArmIk.solve``, measured when the table was made) and that a
# reading of the grid as "reached where any grid point around is" accepted. The first four
# are a follower's hold beyond a U-clip, a follower's initial grasp and an insert (at two
# yaws) that failed in simulation after the planner had accepted them.
_IK_REFUSES = [
    ("right", 0.309, 0.251, 0.033, -45.0),  # 4.9 mm
    ("left", 0.233, -0.253, 0.004, 165.0),  # 6.1 mm
    ("right", 0.284, 0.238, 0.011, -15.0),  # 2.3 mm
    ("right", 0.284, 0.238, 0.011, -165.0),  # 2.5 mm
    ("left", 0.174, -0.285, 0.022, 36.0),  # 12.2 mm
    ("right", 0.263, 0.312, 0.0, -115.0),  # 10.0 mm
    ("right", 0.338, 0.231, 0.011, -33.0),  # 12.3 mm
    ("left", 0.363, -0.216, 0.022, 36.0),  # 6.6 mm
    ("left", 0.238, -0.299, 0.011, 35.0),  # 32.0 mm
]


@pytest.mark.parametrize(("arm", "x", "y", "z", "yaw_deg"), _IK_REFUSES)
def test_a_pose_past_the_edge_of_the_arms_reach_is_refused(
    arm: Arm, x: float, y: float, z: float, yaw_deg: float
) -> None:
    assert not arm_reaches(arm, x, y, z, math.radians(yaw_deg))


def test_the_edge_between_grid_points_is_read_to_millimetres() -> None:
    # The left arm at robot x 0.25 m with the jaws at 0°: the IK reaches y = −0.235 m and
    # not −0.242 m (its edge lies between the grid's −0.225 and −0.25 m). Between grid
    # points in x and height the edge is read off too: the right arm, halfway between
    # grid points in x and between heights, reaches y = 0.242 m and not 0.252 m (its IK's
    # edge: 0.248–0.250 m).
    assert arm_reaches("left", 0.25, -0.235, 0.0, 0.0)
    assert not arm_reaches("left", 0.25, -0.242, 0.0, 0.0)
    assert arm_reaches("right", 0.2625, 0.242, 0.016, 0.0)
    assert not arm_reaches("right", 0.2625, 0.252, 0.016, 0.0)


def test_a_pose_next_to_a_table_yaw_is_read_at_that_yaw() -> None:
    # tier4_long's free end, which the left arm takes in simulation at 88°: the table's
    # 90° reaches it, its 80° (the IK's branch from the ready pose) gives out 9 mm short.
    assert arm_reaches("left", 0.377, 0.392, 0.0, math.radians(88.0))
    assert arm_reaches("left", 0.377, 0.392, 0.0, math.radians(90.0))
    assert not arm_reaches("left", 0.377, 0.392, 0.0, math.radians(80.0))


def test_a_waypoint_the_arm_does_not_reach_at_its_yaw_is_refused() -> None:
    board = make_board(
        [(0, "connector", (2, 2), 0.0), (1, "peg", (10, 10), None)],
        placement=Placement((0.10, -0.24, 0.0), 0.0),
        workspace=Workspace(),
    )
    route = board.route("0, +1")
    stops = route_stops(board, route, difficulty(board, route))
    w = StepWriter(board, PlannerParams(), stops)
    w.working_on(stops[1], "initial")
    # Board (0.15, −0.013) is robot (0.25, −0.253): in the box, in the right arm's half.
    w.add("right", "G0", "move", 0.15, -0.013, 0.004, 0.0, 0.1)
    w.add("left", "GF", "move", 0.15, -0.013, 0.004, math.radians(90.0), 0.1)
    with pytest.raises(PlanError, match="outside the left arm's reach with the jaws at 180°"):
        w.add("left", "GF", "move", 0.15, -0.013, 0.004, math.pi, 0.1)


def test_a_fetch_moved_into_reach_goes_where_the_arm_taking_it_reaches() -> None:
    # A view of the tail far into the left arm's half (in the workspace box): the right
    # arm, which plugs the end into a socket on its side, takes it only once it has slid
    # toward the socket into its own reach, at the cable's yaw and the carry's.
    from craft_ui.planner.free_end import FreeEnd

    board = make_board(
        [(0, "connector", (2, 2), 0.0), (1, "peg", (10, 10), None)],
        placement=Placement((0.10, -0.24, 0.0), 0.0),
        workspace=Workspace(),
    )
    route = board.route("0, +1")
    stops = route_stops(board, route, difficulty(board, route))
    w = StepWriter(board, PlannerParams(), stops)
    cable = np.array([[0.0, 0.0], [0.3, 0.0]])
    free_end = FreeEnd(PlannerParams(), w, cable, [])
    far, socket = (0.26, 0.56), (0.26, 0.10)  # robot y +0.32 and −0.14
    assert w.in_reach(*far, w.z_travel) and not w.reaches("right", *far, 0.0, 0.0)
    c = free_end._into_reach(far, socket, "right", 0.0)  # pyright: ignore[reportPrivateUsage]
    assert c != far
    assert all(w.reaches("right", *c, z, 0.0) for z in (0.0, w.z_travel))
