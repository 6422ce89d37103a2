"""The one runner (craft_ui.robot.runner): its looks, what a failed look does to the run, and
why a run failed, on a scripted backend."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
import pytest

from craft_ui.annotate import render_overhead
from craft_ui.annotate.calibration import pixel_scale_px_per_m
from craft_ui.board import Board, Camera, load_board
from craft_ui.planner.plan import Plan, Step
from craft_ui.robot.backend import StepResult
from craft_ui.robot.failure import FailureCategory
from craft_ui.robot.looks import ROBOT_MASK_GROW_M, LookError, MaskedCapture
from craft_ui.robot.runner import Perception, Runner, RunResult, run_route
from craft_ui.robot.supervisor import SupervisorState
from tests.robot.fakes import RecordingBackend, make_plan


@pytest.fixture(scope="module")
def board() -> Board:
    return load_board(None)


@pytest.fixture
def backend() -> Iterator[RecordingBackend]:
    b = RecordingBackend()
    b.connect()
    yield b
    b.close()


class _BlankCamera:
    """An overhead image with no cable in it; optionally the robot hid every point."""

    def __init__(self, board: Board, *, hidden: bool) -> None:
        r = render_overhead(board)
        self.image = np.full_like(r.image_rgb, 255)
        self.camera = r.truth.camera
        self.hidden = hidden
        self.taken = 0

    def __call__(self) -> tuple[npt.NDArray[np.uint8], Camera]:
        self.taken += 1
        return self.image, self.camera

    def hides(self, xy_m: npt.ArrayLike, within_m: float = 0.0) -> bool:
        return self.hidden


def _run(board: Board, backend: Any, plan: Plan, perception: Perception) -> RunResult:
    runner = Runner(board, backend, perception=perception)
    try:
        return runner.run(plan, timeout_s=30)
    finally:
        runner.close()


def test_a_follower_look_that_finds_no_cable_fails_the_run_as_perception_lost(
    board: Board, backend: RecordingBackend
) -> None:
    plan = make_plan(board, bimanual_items=frozenset({3}))
    camera = _BlankCamera(board, hidden=False)
    result = _run(board, backend, plan, Perception(capture=camera))
    assert camera.taken == 1
    assert result.state is SupervisorState.FAILED
    assert result.failure is not None
    assert result.failure.startswith("item 3: perception lost: looking for the follower's grasp")
    assert result.failure_category is FailureCategory.PERCEPTION
    assert [i for _, i in backend.accepted] == list(range(8))  # not the follower's grasp
    assert result.routed == (True, True, False) and result.completion_ratio == pytest.approx(2 / 3)


def test_a_follower_grasp_the_robot_hid_from_the_camera_keeps_the_planned_grasp(
    board: Board, backend: RecordingBackend
) -> None:
    plan = make_plan(board, bimanual_items=frozenset({3}))
    result = _run(board, backend, plan, Perception(capture=_BlankCamera(board, hidden=True)))
    assert result.state is SupervisorState.DONE and result.failure is None
    assert result.completion_ratio == 1.0 and result.steps_done == len(plan.steps)


def _robot_disc(
    camera: Camera, shape: tuple[int, ...], gap_m: float, p_l: npt.NDArray[np.float64]
) -> npt.NDArray[np.bool_]:
    """A robot in the image: a disc 30 mm across whose rim, once a look has grown it, ends
    ``gap_m`` beside ``p_l``."""
    radius_m = 0.015
    centre = p_l + np.array([gap_m + ROBOT_MASK_GROW_M + radius_m, 0.0])
    h, w = shape[:2]
    vv, uu = np.mgrid[0:h, 0:w]
    edge = camera.pixel_from_board(np.stack([centre, centre + np.array([radius_m, 0.0])]))
    cu, cv = edge[0]
    r_px = float(np.linalg.norm(edge[1] - edge[0]))
    return (uu - cu) ** 2 + (vv - cv) ** 2 <= r_px**2


def _blank_with_robot(board: Board, gap_m: float, p_l: npt.NDArray[np.float64]) -> MaskedCapture:
    """A blank image whose robot (:func:`_robot_disc`, masked as a look masks it) ends
    ``gap_m`` beside ``p_l``."""
    r = render_overhead(board)
    image = np.full_like(r.image_rgb, 255)
    camera = r.truth.camera
    robot = _robot_disc(camera, image.shape, gap_m, p_l)
    return MaskedCapture(lambda: (image, camera), lambda: robot, board)


@pytest.mark.parametrize(("gap_m", "kept"), [(0.008, True), (0.04, False)])
def test_a_follower_grasp_beside_the_robot_keeps_the_planned_grasp_only_close_to_it(
    gap_m: float, kept: bool, board: Board, backend: RecordingBackend
) -> None:
    # Between a fixture and the leader's arm a few millimetres from P̃_l, the cable's
    # visible stretch is shorter than what the image keeps as cable: unseen, not elsewhere.
    # Beyond a speck's reach of P̃_l the robot cannot have cut it away.
    plan = make_plan(board, bimanual_items=frozenset({3}))
    follow = next(s for s in plan.steps if s.item == 3 and s.role == "follow")
    p_l = np.array([follow.pose.x_m, follow.pose.y_m])
    capture = _blank_with_robot(board, gap_m, p_l)
    result = _run(board, backend, plan, Perception(capture=capture))
    if kept:
        assert result.state is SupervisorState.DONE and result.failure is None
        assert result.steps_done == len(plan.steps)
    else:
        assert result.failure_category is FailureCategory.PERCEPTION
        assert result.failure is not None and "follower's grasp" in result.failure


class _StepsBackend(RecordingBackend):
    """A :class:`RecordingBackend` that also keeps every step it ran; with
    ``fail_back_from_aside`` an arm's move back from aside (its second) fails, out of reach."""

    def __init__(self, *, fail_back_from_aside: bool = False) -> None:
        super().__init__()
        self.ran: list[Step] = []
        self.fail_back_from_aside = fail_back_from_aside

    def execute(self, step: Step) -> StepResult:
        self.ran.append(step)
        result = super().execute(step)
        if self.fail_back_from_aside and sum(s.phase == "aside" for s in self.ran) == 2:
            failure = "target (0.400, 0.300, 0.050) m is out of the left arm's reach"
            return StepResult(step.index, ok=False, failure=failure)
        return result


def _dark_line(image: npt.NDArray[np.uint8], camera: Camera, board: Board, ends_m: Any) -> None:
    """Draws a straight stretch of cable (board frame, metres) into ``image``."""
    width_px = 2.0 * board.cable.radius_m * pixel_scale_px_per_m(camera, ends_m[0])
    (u0, v0), (u1, v1) = np.round(camera.pixel_from_board(ends_m)).astype(int)
    cv2.line(image, (u0, v0), (u1, v1), (40, 40, 40), max(2, round(width_px)), cv2.LINE_AA)


_BESIDE_P_L_M = [[0.008, 0.0], [0.034, 0.0]]
"""A stretch of cable from 8 mm to 34 mm beside P̃_l, under :func:`_robot_disc` at 3 mm."""


def _hidden_p_l_run(
    board: Board,
    line_m: Any,
    robot: Any,
    *,
    fail_back: bool = False,
    look_line_m: Any = None,
) -> tuple[RunResult, _StepsBackend, Step, npt.NDArray[np.float64]]:
    """A run of the bimanual item 3 on a blank image with one stretch of cable ``line_m``
    (ends as offsets from P̃_l, metres) and the robot's pixels from ``robot(camera, shape,
    p_l, moved_aside)``, ``moved_aside`` once an aside step ran; with ``fail_back`` the
    arm's move back from aside fails; with ``look_line_m`` (P_i and G2 as (dx, dy, z),
    offsets from P̃_l) the follower's grasp carries that look line. Returns the result,
    the backend, the follower's grasp step and P̃_l."""
    plan = make_plan(board, bimanual_items=frozenset({3}))
    follow = next(s for s in plan.steps if s.item == 3 and s.role == "follow")
    p_l = np.array([follow.pose.x_m, follow.pose.y_m])
    if look_line_m is not None:
        (ax, ay, az), (bx, by, bz) = look_line_m
        line = ((p_l[0] + ax, p_l[1] + ay, az), (p_l[0] + bx, p_l[1] + by, bz))
        follow = dataclasses.replace(follow, look_line_m=line)
        steps = tuple(follow if s.index == follow.index else s for s in plan.steps)
        plan = dataclasses.replace(plan, steps=steps)
    r = render_overhead(board)
    camera = r.truth.camera
    image = np.full_like(r.image_rgb, 255)
    _dark_line(image, camera, board, p_l + np.asarray(line_m))
    backend = _StepsBackend(fail_back_from_aside=fail_back)

    def robot_pixels() -> npt.NDArray[np.bool_]:
        moved = any(s.phase == "aside" for s in backend.ran)
        return robot(camera, image.shape, p_l, moved)

    backend.connect()
    try:
        capture = MaskedCapture(lambda: (image, camera), robot_pixels, board)
        result = _run(board, backend, plan, Perception(capture=capture))
    finally:
        backend.close()
    return result, backend, follow, p_l


@pytest.mark.parametrize("arm_over_p_l", [False, True])
def test_a_look_that_finds_the_cable_at_p_l_hidden_moves_the_follower_aside_and_back(
    arm_over_p_l: bool, board: Board
) -> None:
    # A stretch of cable runs from 8 mm to 34 mm from P̃_l, away from it. Where nothing
    # hides it, the follower takes it at once. Where the follower's own arm hides it (its
    # rim 3 mm from P̃_l), the look finds no cable: the arm moves aside, the second look
    # shows the stretch, the arm comes back where it stood, and the follower takes that
    # stretch (without the move aside, the planned grasp at P̃_l, on nothing).
    def robot(camera: Camera, shape: Any, p_l: Any, moved: bool) -> npt.NDArray[np.bool_]:
        disc = _robot_disc(camera, shape, 0.003, p_l)
        return disc if arm_over_p_l and not moved else np.zeros_like(disc)

    result, backend, follow, p_l = _hidden_p_l_run(board, _BESIDE_P_L_M, robot)
    assert result.state is SupervisorState.DONE and result.failure is None
    asides = [s for s in backend.ran if s.phase == "aside"]
    assert len(asides) == 2 * int(arm_over_p_l)
    if asides:  # back where the arm stood (this backend reports poses that do not move)
        assert asides[1].pose == backend.state().arms[asides[1].arm].tcp != asides[0].pose
    taken = next(s for s in backend.ran if s.index == follow.index and s.phase != "aside").pose
    assert taken.x_m - p_l[0] == pytest.approx(0.008, abs=0.004)


def test_a_second_look_that_shows_a_cable_farther_than_the_board_still_hidden_keeps_the_plan(
    board: Board,
) -> None:
    # The follower's arm hides a stretch 25 mm from P̃_l; the leader's, a disc whose rim
    # ends 3 mm beside P̃_l, stays. With the follower aside the look shows that stretch,
    # but the board nearer P̃_l is still hidden, and the stretch beneath may be the cable
    # the plan expects: the planned grasp stands (taking the stretch in view, 25 mm off,
    # would be the look's answer without that check).
    line = [[-0.025, -0.01], [-0.025, 0.01]]

    def robot(camera: Camera, shape: Any, p_l: Any, moved: bool) -> npt.NDArray[np.bool_]:
        leader = _robot_disc(camera, shape, 0.003, p_l)
        follower_at = p_l - np.array([0.025 + ROBOT_MASK_GROW_M + 0.015, 0.0])
        return leader if moved else leader | _robot_disc(camera, shape, 0.0, follower_at)

    result, backend, follow, p_l = _hidden_p_l_run(board, line, robot)
    assert result.state is SupervisorState.DONE and result.failure is None
    assert sum(s.phase == "aside" for s in backend.ran) == 2
    taken = next(s for s in backend.ran if s.index == follow.index and s.phase != "aside").pose
    assert (taken.x_m, taken.y_m) == pytest.approx(tuple(p_l), abs=1e-9)


@pytest.mark.parametrize(("robot_gap_m", "taken_at_once"), [(0.003, False), (0.03, True)])
def test_a_first_look_whose_cable_in_view_lies_beyond_the_board_the_robot_hid_looks_again(
    robot_gap_m: float, taken_at_once: bool, board: Board
) -> None:
    # The first look sees a stretch 25 mm from P̃_l, and the leader's arm (a disc whose rim
    # ends 3 mm beside P̃_l on the other side) hides the board nearer: the stretch beneath
    # may be the one the leader holds, the one in view another (t4 s2155, the tail). The
    # follower moves aside, the second look still shows only that stretch with the board
    # nearer hidden, and the planned grasp stands; without the check, the first look took
    # the stretch 25 mm off. Where the arm ends 30 mm off, beyond the stretch, nothing
    # nearer was hidden: the stretch is taken at once.
    line = [[-0.025, -0.01], [-0.025, 0.01]]

    def robot(camera: Camera, shape: Any, p_l: Any, moved: bool) -> npt.NDArray[np.bool_]:
        return _robot_disc(camera, shape, robot_gap_m, p_l)

    result, backend, follow, p_l = _hidden_p_l_run(board, line, robot)
    assert result.state is SupervisorState.DONE and result.failure is None
    assert sum(s.phase == "aside" for s in backend.ran) == (0 if taken_at_once else 2)
    taken = next(s for s in backend.ran if s.index == follow.index and s.phase != "aside").pose
    if taken_at_once:
        assert taken.x_m - p_l[0] == pytest.approx(-0.025, abs=0.004)
    else:
        assert (taken.x_m, taken.y_m) == pytest.approx(tuple(p_l), abs=1e-9)


@pytest.mark.parametrize(("off_line_m", "slides"), [(0.0, True), (0.03, False)])
def test_a_p_l_the_leaders_arm_still_hides_slides_along_eq_7s_line_to_the_cable_in_view(
    off_line_m: float, slides: bool, board: Board
) -> None:
    # The leader's arm (a disc 30 mm across over P̃_l) hides P̃_l in both looks; eq. 7's
    # line runs from P_i, 12 cm before P̃_l (τ = 0.6), to G2 8 cm past it, rising from the
    # board to 33 mm. A stretch of cable crosses the line 6 cm before P̃_l (τ = 0.3), beyond
    # the selector's 5 cm search from P̃_l. The follower takes it there, at the line's
    # height (10 mm): without the line, the planned grasp at P̃_l, on nothing. A stretch
    # 3 cm beside the line is not the run the plan's line stands for: the plan stands.
    cross = [[-0.06, off_line_m - 0.01], [-0.06, off_line_m + 0.01]]

    def robot(camera: Camera, shape: Any, p_l: Any, moved: bool) -> npt.NDArray[np.bool_]:
        return _robot_disc(camera, shape, -ROBOT_MASK_GROW_M - 0.015, p_l)  # centred on P̃_l

    line = ((-0.12, 0.0, 0.0), (0.08, 0.0, 0.033))
    result, backend, follow, p_l = _hidden_p_l_run(board, cross, robot, look_line_m=line)
    assert result.state is SupervisorState.DONE and result.failure is None
    assert sum(s.phase == "aside" for s in backend.ran) == 2
    taken = next(s for s in backend.ran if s.index == follow.index and s.phase != "aside").pose
    if slides:
        assert taken.x_m - p_l[0] == pytest.approx(-0.06, abs=0.003)
        assert taken.y_m - p_l[1] == pytest.approx(0.0, abs=0.003)
        assert taken.z_m == pytest.approx(0.3 * 0.033, abs=0.002)
    else:
        assert (taken.x_m, taken.y_m, taken.z_m) == pytest.approx(follow.pose.xyz, abs=1e-9)


def test_an_arm_that_cannot_come_back_from_aside_fails_the_run_as_that_move_failed(
    board: Board,
) -> None:
    def robot(camera: Camera, shape: Any, p_l: Any, moved: bool) -> npt.NDArray[np.bool_]:
        disc = _robot_disc(camera, shape, 0.003, p_l)
        return np.zeros_like(disc) if moved else disc

    result, _, _, _ = _hidden_p_l_run(board, [[0.008, 0.0], [0.034, 0.0]], robot, fail_back=True)
    assert result.failure == (
        "item 3: moving the left arm back from aside: target (0.400, 0.300, 0.050) m is out "
        "of the left arm's reach"
    ), result.failure
    assert result.failure_category is FailureCategory.UNREACHABLE


@pytest.mark.parametrize("after_release", [False, True])
def test_the_free_end_look_is_taken_after_the_release_where_the_perception_asks(
    after_release: bool, board: Board, backend: RecordingBackend, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Step 6 releases the cable at the last fixture, and the plan wants its look before it.
    plan = make_plan(board)
    steps = list(plan.steps)
    steps[6] = dataclasses.replace(steps[6], action="release")
    plan = dataclasses.replace(plan, steps=tuple(steps))
    monkeypatch.setattr("craft_ui.planner.free_end_step", lambda p: 6)
    looked_after: list[list[int]] = []

    def replan_free_end(b: Board, p: Plan, xy: npt.NDArray[np.float64]) -> Plan | None:
        return None

    monkeypatch.setattr("craft_ui.planner.replan_free_end", replan_free_end)

    def cable() -> npt.NDArray[np.float64]:
        looked_after.append([i for _, i in backend.accepted])
        return np.zeros((5, 3))

    perception = Perception(cable=cable, initial=cable, free_end_after_release=after_release)
    runner = Runner(board, backend, perception=perception)
    try:
        result = runner.run(plan, timeout_s=30)
    finally:
        runner.close()
    assert result.state is SupervisorState.DONE
    assert looked_after == [list(range(7 if after_release else 6))]


def test_a_free_end_look_that_fails_fails_the_run_as_perception_lost(
    board: Board, backend: RecordingBackend, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("craft_ui.planner.free_end_step", lambda p: 6)

    def cable() -> npt.NDArray[np.float64]:
        raise LookError("perception lost: looking for the free end: no trace from F0")

    result = _run(board, backend, make_plan(board), Perception(cable=cable))
    assert result.failure == (
        "item 3: planning the free end from the cable as it lies: perception lost: looking "
        "for the free end: no trace from F0"
    )
    assert result.failure_category is FailureCategory.PERCEPTION
    assert [i for _, i in backend.accepted] == list(range(6))


class _ExplainingBackend(RecordingBackend):
    last_check: Any = None

    def execute(self, step: Any) -> Any:
        result = super().execute(step)
        if step.completes_item:
            why = "the cable caught on F1" if result.routed is False else "routed"
            self.last_check = type("Check", (), {"detail": why})()
        return result


def test_a_failed_routed_check_is_named_with_the_backends_reason(board: Board) -> None:
    backend = _ExplainingBackend(routed={5: False})
    backend.connect()
    result = _run(board, backend, make_plan(board), Perception())
    assert result.failure == "item 2 (fixture 2) not routed: the cable caught on F1"
    assert result.failure_category is FailureCategory.CAUGHT
    assert result.routed == (True, False, False) and result.completion_ratio == pytest.approx(1 / 3)


def test_a_failed_step_is_named_with_the_backends_reason(
    board: Board, backend: RecordingBackend
) -> None:
    backend.fail_at[4] = "step 4 (left arm, G2): the left gripper dropped the cable"
    result = _run(board, backend, make_plan(board), Perception())
    assert result.failure == "step 4 (left arm, G2): the left gripper dropped the cable"
    assert result.failure_category is FailureCategory.DROPPED
    assert result.steps_done == 4


def test_an_initial_look_that_fails_is_a_failed_run_that_sends_nothing(
    board: Board, backend: RecordingBackend
) -> None:
    def blind() -> npt.NDArray[np.float64]:
        raise LookError("perception lost: looking for the initial grasps: no trace from F0")

    result = run_route(board, None, backend, Perception(initial=blind))
    assert result.failure is not None and result.failure.startswith("item 1: perception lost")
    assert result.failure_category is FailureCategory.PERCEPTION
    assert result.steps_done == 0 and backend.accepted == []
    assert result.completion_ratio == 0.0 and not any(result.routed)


def test_a_plan_refused_for_where_the_looked_at_cable_lies_is_a_failed_run(
    board: Board, backend: RecordingBackend
) -> None:
    # The cable seen running off the board's near edge puts the follower's first grasp
    # beyond its arm's reach: the run fails at planning, with a category, instead of
    # raising as bad input would (the board and route are fine).
    from craft_ui.planner import default_cable_lay

    start = np.asarray(default_cable_lay(board), dtype=np.float64)[0]
    off_board = start + np.outer(np.linspace(0.0, 1.5, 100), (-1.0, 0.0))
    result = run_route(board, None, backend, Perception(initial=lambda: off_board))
    assert result.failure is not None and "outside the robot's reach" in result.failure
    assert result.failure_category is FailureCategory.UNREACHABLE
    assert result.steps_done == 0 and backend.accepted == []


def test_the_sim_json_is_the_run_json_without_the_step_counts() -> None:
    r = RunResult(
        (True, False), 0.5, 3.0, 4.0, "x dropped the cable", FailureCategory.DROPPED, 7, 20,
        SupervisorState.FAILED,
    )  # fmt: skip
    run = r.to_json()
    sim = r.to_json(steps=False)
    assert run == {**sim, "steps_done": 7, "steps_total": 20}
    assert set(sim) == {
        "routed", "completion_ratio", "execution_time_s", "wall_time_s", "failure",
        "failure_category",
    }  # fmt: skip
    assert sim["failure_category"] == "dropped"
