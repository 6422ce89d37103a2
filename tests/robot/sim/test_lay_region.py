"""The seeded lay keeps to where the overhead camera sees the table free of the parked
robot: a stretch laid under the robot or out of the view is one no look can trace."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from craft_ui.board import Board, Camera, Placement, load_board
from craft_ui.geometry import random_cable_lay
from craft_ui.robot.sim.lay import PARKED_ROBOT_FOOTPRINT, lay_region, seeded_lay
from craft_ui.robot.sim.render import overhead_robot_mask, render_overhead
from craft_ui.robot.sim.scene import build_scene
from craft_ui.robot.sim.world import LOOK_IMAGE_SIZE_PX, LOOK_VIEW_MARGIN_M, overhead_view_m
from tests.boards import make_board


def edge_board(yaw_deg: float) -> Board:
    """F0 on the board's edge nearest the robot (placed as the static boards are), its
    cable leaving along that edge (90°) or towards the robot (180°): a random walk from
    there soon runs off the plate under the robot."""
    return make_board(
        [
            (0, "connector", (1, 20), yaw_deg),
            (1, "peg", (12, 8), None),
            (2, "peg", (20, 30), None),
        ],
        placement=Placement((0.1, -0.24, 0.0), 0.0),
    )


def in_footprint(board: Board, xy_board_m: np.ndarray) -> np.ndarray:
    T = board.placement.T_robot_board
    xy = xy_board_m @ T[:2, :2].T + T[:2, 3]
    inside = np.zeros(len(xy), dtype=bool)
    for (x0, x1), (y0, y1) in PARKED_ROBOT_FOOTPRINT:
        inside |= (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
    return inside


@pytest.mark.parametrize(
    ("name", "seed"),
    [
        ("tier4_long", 0),
        ("tier4_spiral", 0),
        ("tier3_mixed", 0),
        ("along", 3301),
        ("along", 3302),
        ("towards", 3301),
        ("towards", 3302),
    ],
)
def test_a_seeded_lay_keeps_in_the_view_and_off_the_robot(name: str, seed: int) -> None:
    edge = {"along": 90.0, "towards": 180.0}
    board = edge_board(edge[name]) if name in edge else load_board(name)
    # The walk alone goes there: under the robot or out of the camera's view.
    free = random_cable_lay(board, seed, margin_m=0.2)
    region = lay_region(board)
    assert not all(region.contains(p) for p in free)

    lay = seeded_lay(board, seed)
    lo, hi = overhead_view_m(board, *LOOK_IMAGE_SIZE_PX, LOOK_VIEW_MARGIN_M)
    assert np.all(lay >= lo) and np.all(lay <= hi)
    assert not np.any(in_footprint(board, lay))


def test_a_lay_clear_of_the_robot_and_in_view_is_unchanged() -> None:
    board = load_board("tier2_zigzag")
    assert np.array_equal(seeded_lay(board, 0), random_cable_lay(board, 0))


def test_the_region_refuses_the_robot_and_what_the_camera_does_not_see() -> None:
    board = load_board("tier1_pegs")
    region = lay_region(board)
    nx, ny = board.grid.size_m
    assert region.contains((nx / 2.0, ny / 2.0))
    under_torso = board.placement.board_from_robot((0.0, 0.0, 0.0))[:2]
    assert not region.contains(under_torso)
    lo, _ = overhead_view_m(board, *LOOK_IMAGE_SIZE_PX, LOOK_VIEW_MARGIN_M)
    # Beside the board, in front of the parked arm: on the table, then out of view.
    assert region.contains((nx - 0.02, lo[1] + 0.01))
    assert not region.contains((nx - 0.02, lo[1] - 0.01))
    assert region.contains((nx + 0.15, ny / 2.0))  # on the table in front of the board


@pytest.mark.slow
def test_the_footprint_holds_the_parked_robot_as_the_looks_mask_it() -> None:
    board = load_board("tier1_clip")
    sc = build_scene(board, 0, settle=False)
    w, h, margin = 1600, 1200, 0.4  # wide enough to see the whole parked robot
    robot = overhead_robot_mask(sc, w, h, margin_m=margin)
    _, H = render_overhead(sc, w, h, margin_m=margin)
    camera = Camera(
        H_pixel_from_board=tuple(tuple(float(x) for x in row) for row in H),  # type: ignore[arg-type]
        image_size_px=(w, h),
    )
    v, u = np.nonzero(robot)
    assert len(u) > 1000
    xy = camera.board_from_pixel(np.stack([u, v], axis=1).astype(np.float64))
    assert np.all(in_footprint(board, xy))


@pytest.mark.slow
def test_an_arm_parked_for_a_look_takes_its_parking_joints_again() -> None:
    from craft_ui.robot.sim import SimBackend
    from craft_ui.robot.sim.scene import park_position

    board = load_board("tier1_clip")
    backend = SimBackend(board, seed=0)
    backend.connect()
    try:
        motion, sc = backend.motion, backend.scene
        park = park_position(board, "left")
        q_park = sc.park_q_rad["left"].copy()
        before = overhead_robot_mask(sc, *LOOK_IMAGE_SIZE_PX, margin_m=LOOK_VIEW_MARGIN_M)
        over = np.array([0.30, 0.30, 0.06])  # over the board, the elbow raised
        motion.move("left", over, 0.0, 0.15, follow=False)
        # A straight move back leaves the elbow where the last posture put it...
        motion.move("left", park, 0.0, 0.15, follow=False)
        assert np.max(np.abs(motion.q_cmd["left"] - q_park)) > 1e-2
        motion.move("left", over, 0.0, 0.15, follow=False)
        # ...parking turns the joints back to the ones the lay kept the cable clear of.
        motion.park("left", park, 0.15)
        assert np.max(np.abs(sc.arm_q("left") - q_park)) < 5e-3
        after = overhead_robot_mask(sc, *LOOK_IMAGE_SIZE_PX, margin_m=LOOK_VIEW_MARGIN_M)
        assert np.sum(after != before) < 0.02 * np.sum(before)
    finally:
        backend.close()


def test_where_no_lay_fits_the_view_the_cable_still_lies_and_the_look_decides(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from craft_ui.robot.sim import lay as lay_module

    board = load_board("tier2_zigzag")
    region = lay_region(board)
    # A view that holds nothing but F0's corner: no lay of the cable fits inside it.
    shut = dataclasses.replace(region, hi_m=(region.lo_m[0] + 0.01, region.lo_m[1] + 0.01))
    monkeypatch.setattr(lay_module, "lay_region", lambda _b: shut)
    lay = seeded_lay(board, 0)
    assert len(lay) >= 2 and not all(shut.contains(p) for p in lay)
    assert np.array_equal(lay, random_cable_lay(board, 0, margin_m=0.2))
