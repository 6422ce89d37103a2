"""G_F's initial pinch and its carry to M when F1 is close to F0 (a board drawn with
``python -m craft_ui.bench.boards --tier 3 --seed 3106``: F1 9 cm from F0, its exit
facing F1)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from craft_ui.board import (
    Arrangement,
    Board,
    CableSpec,
    Fixture,
    FixtureType,
    Grid,
    Placement,
)
from craft_ui.geometry import CONNECTOR_LEAD_M
from craft_ui.planner import build_plan_for_board
from craft_ui.planner.plan import Plan, Step
from craft_ui.robot.sim import SimBackend
from craft_ui.robot.sim.config import SimConfig
from craft_ui.robot.sim.harness import sim_looks
from craft_ui.robot.sim.scene import PINCH_TOLERANCE_M, pinch_vertex


def _straight_cable(segment_m: float = 0.02, n: int = 20) -> np.ndarray:
    x = segment_m * np.arange(n)
    return np.stack([x, np.zeros(n), np.full(n, 0.0025)], axis=1)


def test_a_pinch_holds_the_vertex_at_or_past_the_jaws_not_the_nearest() -> None:
    cable = _straight_cable()
    # Jaws at 45 mm: the nearest vertex is at 40 mm, 5 mm of G_F's cable short.
    assert pinch_vertex(cable, np.array([0.045, 0.003, 0.003])) == 3
    assert pinch_vertex(cable, np.array([0.06, 0.0, 0.003])) == 3
    assert pinch_vertex(cable, np.array([0.06 + 0.5 * PINCH_TOLERANCE_M, 0.0, 0.003])) == 3
    assert pinch_vertex(cable, np.array([0.035, -0.002, 0.003])) == 2
    assert pinch_vertex(cable, np.array([10.0, 0.0, 0.0])) == len(cable) - 1


def _close_f1_board() -> Board:
    """F1 9 cm from F0, its exit facing F1 (t3 seed 3106's first fixtures)."""
    return Board(
        name="close-f1",
        grid=Grid(30, 40, 0.0125),
        cable=CableSpec(length_m=2.1, radius_m=0.0025),
        fixtures=Arrangement(
            (
                Fixture(0, FixtureType.CONNECTOR, (8, 1), 135.0),
                Fixture(1, FixtureType.U_CLIP, (4, 7), 75.0),
                Fixture(2, FixtureType.U_CLIP, (16, 11), 75.0),
            )
        ),
        routes={"default": "0, 1, 2"},
    )


def _pegs_board() -> Board:
    """t2 seed 3108: G_F's jaws close just past a vertex, the next one 18 mm on."""
    return Board(
        name="pegs",
        grid=Grid(30, 40, 0.0125),
        cable=CableSpec(length_m=1.6, radius_m=0.0025),
        fixtures=Arrangement(
            (
                Fixture(0, FixtureType.CONNECTOR, (1, 7), 0.0),
                Fixture(1, FixtureType.PEG, (11, 7)),
                Fixture(2, FixtureType.PEG, (17, 13)),
                Fixture(3, FixtureType.PEG, (8, 29)),
                Fixture(4, FixtureType.PEG, (19, 37)),
            )
        ),
        routes={"default": "0, +1, -2, +3, -4"},
    )


def _initial_follow(s: Step, action: str) -> bool:
    return s.primitive == "initial" and s.role == "follow" and s.action == action


def _execute_through(b: SimBackend, plan: Plan, action: str) -> None:
    """Execute the plan up to G_F's first initial step with ``action``; each step must hold."""
    last = next(s.index for s in plan.steps if _initial_follow(s, action))
    for step in plan.steps[: last + 1]:
        res = b.execute(step)
        assert res.ok, res.failure


@pytest.mark.slow
@pytest.mark.parametrize(
    ("make", "through"),
    [
        # The carry to M, then the leader's slide over F1, up to G_F's loosening at M (F1 is
        # a clip: G_F keeps the cable, as a cage, and slides to G̃4).
        (_close_f1_board, "cage"),
        # The pinch itself: the vertex past the jaws lies beyond what the hold reaches.
        (_pegs_board, "grip"),
    ],
)
def test_g_f_holds_the_cable_from_its_pinch_through_its_carry_to_m(
    make: Callable[[], Board], through: str
) -> None:
    board = make()
    b = SimBackend(board, seed=0)
    b.connect()
    try:
        plan = build_plan_for_board(
            board, board.route(None), initial_cable=b.cable_xyz()[:, :2], planner="craft"
        )
        _execute_through(b, plan, through)
    finally:
        b.close()


@pytest.mark.slow
def test_at_a_clip_f1_g_f_slides_from_m_to_gt4_and_the_clip_is_routed() -> None:
    """G_F keeps the cable at F1's clip: caged, it slides along the cable the leader has
    pulled straight from M to G2, grips at G̃4, and the descent seats the cable."""
    board = _close_f1_board()
    b = SimBackend(board, seed=0)
    b.connect()
    try:
        plan = build_plan_for_board(
            board, board.route(None), initial_cable=b.cable_xyz()[:, :2], planner="craft"
        )
        done = next(s for s in plan.steps if s.item == 1 and s.completes_item)
        for step in plan.steps[: done.index + 1]:
            res = b.execute(step)
            assert res.ok, res.failure
        check = b.check(1, 0)
        assert check.routed, check.detail
    finally:
        b.close()


def _exit_aside_board() -> Board:
    """t4 seed 3702 as its bench trial perturbed it: F1 6 cm from F0, F0's exit 35° off the
    way to F1 and M at F0's height, 2.4 cm from the end of the connector's straight lead."""
    holes = ((1, 11), (6, 8), (15, 12), (8, 17), (5, 31), (9, 36), (16, 30), (22, 24))
    kinds = (
        (FixtureType.CONNECTOR, 315.0),
        (FixtureType.PEG, None),
        (FixtureType.PEG, None),
        (FixtureType.U_CLIP, 120.0),
        (FixtureType.PEG, None),
        (FixtureType.C_CLIP, 90.0),
        (FixtureType.PEG, None),
        (FixtureType.U_CLIP, 300.0),
    )
    return Board(
        name="exit-aside",
        grid=Grid(30, 40, 0.0125),
        placement=Placement((0.1, -0.24, 0.0), 0.0),
        cable=CableSpec(length_m=1.9, radius_m=0.0025),
        fixtures=Arrangement(
            tuple(
                Fixture(i, t, h, y) for i, (h, (t, y)) in enumerate(zip(holes, kinds, strict=True))
            )
        ),
        routes={"default": "0, -1, -2, 3, -4, -5, +6, 7"},
    )


@pytest.mark.slow
def test_g_f_carries_the_cable_to_m_with_a_free_bend_past_the_connectors_lead() -> None:
    """G_F's grasp 8 mm past the end of the clamped first element: the pinch took the first
    free vertex, the one stiff element from the clamp into the jaws bore on their mouth as
    the carry lifted and turned them, and levered the vertex out (step 6 dropped)."""
    board = _exit_aside_board()
    b = SimBackend(board, seed=1811923036, config=SimConfig(gripper_friction_scale=1.189399))
    b.connect()
    try:
        # Planned on the traced image, as the run is (the grasp's yaw as the trace has it).
        look = sim_looks(b, board, board.route(None), "image").initial
        assert look is not None
        plan = build_plan_for_board(
            board, board.route(None), initial_cable=look()[:, :2], planner="craft"
        )
        _execute_through(b, plan, "release")
    finally:
        b.close()


def test_the_planners_connector_lead_covers_the_simulated_clamp() -> None:
    """The planner's lead is at least the cable the simulator clamps along F0's exit (its
    first element, ``pin id="0 1"``), or G_F's cable comes short of M again."""
    assert SimConfig().segment_m <= CONNECTOR_LEAD_M + 1e-9
