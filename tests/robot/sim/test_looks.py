"""Looks at the cable from the simulator's overhead camera (craft_ui.robot.looks): the arms
are in the picture and masked from their poses, a look that fails is perception lost, and
the simulated run takes its looks from images unless asked for the truth."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import numpy.typing as npt
import pytest

from craft_ui.annotate import TraceError, TraceResult, image_grasp_selector, trace_cable
from craft_ui.board import Board, Camera, load_board
from craft_ui.errors import ParamError
from craft_ui.geometry import arc_lengths
from craft_ui.robot.looks import (
    LookError,
    end_offset,
    grasp_offset,
    look_at_cable,
    mask_robot,
    sim_capture,
)
from craft_ui.robot.sim.render import overhead_robot_mask, render_overhead
from craft_ui.robot.sim.scene import SimScene, build_scene
from craft_ui.robot.sim.world import LOOK_IMAGE_SIZE_PX
from craft_ui.robot.yumi.model import HOME_RAD, tool_down_rotation

W, H = 1280, 720
ARC_UNDER_ARM_M = 0.4
"""Where along the cable the arm is put, its gripper 3 cm above the cable."""


def _camera(H_px: npt.NDArray[np.float64]) -> Camera:
    rows = tuple(tuple(float(v) for v in row) for row in H_px)
    return Camera(H_pixel_from_board=rows, image_size_px=(W, H))  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def board() -> Board:
    return load_board("tier1_clip")


@pytest.fixture(scope="module")
def scene(board: Board) -> Iterator[tuple[SimScene, npt.NDArray[np.float64]]]:
    """The settled scene with the left gripper hovering over the cable (as a leader holding
    it over a clip, or a follower about to grasp, is seen); and the point under it."""
    sc = build_scene(board, 0)
    cable = sc.cable_xyz()
    k = int(np.searchsorted(arc_lengths(cable[:, :2]), ARC_UNDER_ARM_M))
    p = cable[k]
    res = sc.ik["left"].solve(
        np.array([p[0], p[1], 0.03]), tool_down_rotation(0.0), HOME_RAD["left"], max_iters=400
    )
    assert res.ok
    sc.set_arm_q("left", res.q_rad)
    yield sc, p[:2].copy()


def test_the_robot_mask_is_where_the_arms_are_drawn(scene: tuple[SimScene, object]) -> None:
    sc, _ = scene
    with_arms, _ = render_overhead(sc, W, H, show_robot=True)
    without, _ = render_overhead(sc, W, H, show_robot=False)
    drawn = np.any(with_arms.astype(int) != without.astype(int), axis=2)
    mask = overhead_robot_mask(sc, W, H)
    assert mask.shape == (H, W)
    assert drawn.sum() > 20_000  # the arm reaches over the board
    # The robot's pixels are the ones drawing it changes (up to anti-aliased rims and the
    # cable lying over a gripper, where the cable is drawn on top).
    assert np.count_nonzero(mask & ~drawn) < 0.02 * mask.sum()
    assert np.count_nonzero(drawn & ~mask) < 0.03 * drawn.sum()


def test_masking_the_arm_keeps_the_follower_grasp_off_the_gripper(
    scene: tuple[SimScene, npt.NDArray[np.float64]], board: Board
) -> None:
    sc, under = scene
    truth = sc.cable_xyz()
    rgb, H_px = render_overhead(sc, W, H, show_robot=True)
    camera = _camera(H_px)
    raw = image_grasp_selector(rgb, camera, board=board)(under)
    # Without the mask the dark gripper reads as cable: the grasp lands on it, or across it.
    wrong = grasp_offset(truth, raw.xy_board_m, raw.cable_yaw_rad)
    assert wrong.off_cable_m > 0.005 or wrong.yaw_error_deg > 45.0
    masked, cam2 = sim_capture(sc, board)()
    assert cam2.image_size_px == LOOK_IMAGE_SIZE_PX
    g = image_grasp_selector(masked, cam2, board=board)(under)
    off = grasp_offset(truth, g.xy_board_m, g.cable_yaw_rad)
    assert off.off_cable_m < 0.002
    assert off.yaw_error_deg < 10.0


def test_a_trace_is_followed_beneath_the_arm_to_where_the_cable_comes_out(
    scene: tuple[SimScene, object], board: Board
) -> None:
    sc, _ = scene
    capture = sim_capture(sc, board)
    # The arm hovers over the cable 0.4 m from F0 (and its forearm over it again further
    # on): beneath it the trace is a straight chord, not the cable, but where the cable
    # comes out again it is the cable, and the whole cable's look reaches its free end.
    seen = look_at_cable(capture, board, what="the free end")
    assert seen.trace.status == "complete" and seen.trace.gaps_bridged >= 1
    truth = sc.cable_xyz()
    shown = [p for p in seen.cable_xy_m[::5] if not capture.hides(p, 0.01)]
    assert len(shown) > 0.6 * len(seen.cable_xy_m[::5])
    assert max(grasp_offset(truth, p, 0.0).off_cable_m for p in shown) < 0.004
    assert float(np.linalg.norm(seen.cable_xy_m[-1] - truth[-1, :2])) < 0.02
    # A look that needs only the cable up to the arm takes it as it is seen there.
    near = look_at_cable(capture, board, reach_m=ARC_UNDER_ARM_M - 0.05)
    up_to = near.cable_xy_m[arc_lengths(near.cable_xy_m) < ARC_UNDER_ARM_M - 0.05]
    assert max(grasp_offset(truth, p, 0.0).off_cable_m for p in up_to[::25]) < 0.004


def test_a_plugged_tracer_is_used_and_its_error_is_perception_lost(
    scene: tuple[SimScene, object], board: Board
) -> None:
    sc, _ = scene
    seen_by: list[tuple[int, int] | None] = []

    def tracer(
        image: npt.NDArray[np.uint8], b: Board, camera: Camera, *, hidden: object = None
    ) -> TraceResult:
        seen_by.append(camera.image_size_px)
        return trace_cable(image, b, camera)

    look_at_cable(sim_capture(sc, board), board, tracer=tracer, reach_m=0.1)
    assert seen_by == [LOOK_IMAGE_SIZE_PX]

    def blind(
        image: npt.NDArray[np.uint8], b: Board, camera: Camera, *, hidden: object = None
    ) -> TraceResult:
        raise TraceError("no cable found next to F0")

    with pytest.raises(LookError, match="perception lost: looking for the cable: no cable"):
        look_at_cable(sim_capture(sc, board), board, tracer=blind)


def test_mask_robot_paints_the_plate_and_rejects_a_mismatched_mask() -> None:
    rgb = np.full((40, 60, 3), 230, np.uint8)
    rgb[10:20, 10:20] = 30  # a dark gripper
    robot = np.zeros((40, 60), bool)
    robot[12:18, 12:18] = True
    out, covered = mask_robot(rgb, robot, grow=2)
    n = int(covered.sum())
    assert 36 < n <= 100  # the mask grown by 2 px
    assert np.all(covered[robot])
    assert np.all(out[10:20, 12:18] == 230)  # the plate's colour over the gripper and rim
    assert np.all(out[10, 10] == 30)  # beyond the grown mask the image is as it was
    assert np.count_nonzero(np.any(out != rgb, axis=2)) <= n
    with pytest.raises(LookError, match="same size"):
        mask_robot(rgb, np.zeros((10, 10), bool), grow=1)


def test_grasp_and_end_offsets_against_a_known_cable() -> None:
    cable = np.stack([np.linspace(0.0, 0.2, 21), np.zeros(21)], axis=1)
    off = grasp_offset(cable, (0.1, 0.003), math.radians(170.0))
    assert off.off_cable_m == pytest.approx(0.003, abs=1e-6)
    assert off.yaw_error_deg == pytest.approx(10.0, abs=1e-6)
    seen = cable.copy()
    seen[-3:, 1] = [0.0, 0.001, 0.002]
    e = end_offset(cable, seen)
    assert e.off_cable_m == pytest.approx(0.002, abs=1e-9)
    assert 0.0 < e.yaw_error_deg < 10.0


def test_an_unknown_look_mode_is_bad_input(board: Board) -> None:
    from craft_ui.robot.sim.harness import simulate

    with pytest.raises(ParamError, match="unknown look 'eyes'; use one of image, truth"):
        simulate(board, look="eyes")  # type: ignore[arg-type]


def test_the_capture_knows_where_the_arm_hid_the_board(
    scene: tuple[SimScene, npt.NDArray[np.float64]], board: Board
) -> None:
    sc, under = scene
    capture = sim_capture(sc, board)
    assert not capture.hides(under)  # nothing taken yet
    capture()
    assert capture.hides(under)  # under the hovering gripper
    assert not capture.hides(np.array(board.grid.size_m) * np.array([0.95, 0.05]))


def test_the_trace_starts_at_f0_where_a_hole_beside_the_exit_cuts_the_skeleton() -> None:
    # tier3_mixed at seed 0: F0 at 45°, a hole beside its exit joins the cable's first
    # centimetres in a junction, and the piece before it (shorter than a spur) is pruned, so
    # the skeleton began 22 px from the exit, past the 20.7 px the search reached.
    b = load_board("tier3_mixed")
    sc = build_scene(b, 0)
    rgb, H_px = render_overhead(sc, W, H)
    trace = trace_cable(rgb, b, _camera(H_px))
    truth = sc.cable_xyz()
    assert trace.length_m > 0.25  # to where the cable leaves the plate
    d = [grasp_offset(truth, p, 0.0).off_cable_m for p in trace.points_board_m[::10]]
    assert max(d) < 0.004


def test_a_run_whose_first_look_fails_stops_as_perception_lost(board: Board) -> None:
    from craft_ui.robot.failure import FailureCategory
    from craft_ui.robot.sim.harness import simulate

    def blind(
        image: npt.NDArray[np.uint8], b: Board, camera: Camera, *, hidden: object = None
    ) -> TraceResult:
        raise TraceError("no cable found next to F0")

    run = simulate(board, look="image", tracer=blind)
    assert run.failure is not None and run.failure.startswith("item 1: perception lost")
    assert run.failure_category is FailureCategory.PERCEPTION
    assert run.steps_done == 0 and run.completion_ratio == 0.0


@pytest.mark.slow
def test_the_initial_look_traces_a_cable_leaving_f0_along_a_diagonal() -> None:
    """Development board random_t1_s2071 as its bench trial perturbed it: F0's exit faces
    45° off the grid, and thinning took the cable's first 4 cm off its skeleton ("no cable
    found within 15 mm of F0's exit", the cable in plain view)."""
    from craft_ui.annotate.shapes import connector_exit_m
    from craft_ui.bench.boards import random_board
    from craft_ui.bench.perturb import draw_perturbation, perturbed_board
    from craft_ui.robot.sim import SimBackend

    nominal = random_board(1, 2071)
    p = draw_perturbation(nominal, None, seed=0, trial=0, perturb=True)
    board = perturbed_board(nominal, p)
    b = SimBackend(board, seed=p.lay_seed)
    b.connect()
    try:
        image, camera = sim_capture(b, board)()
        seen = trace_cable(image, board, camera)
        truth = b.cable_xyz()[:, :2]
    finally:
        b.close()
    exit_xy, _ = connector_exit_m(board)
    assert np.allclose(seen.points_board_m[0], exit_xy, atol=1e-6)
    assert seen.length_m > 0.9 * float(arc_lengths(truth)[-1])
