"""A trial's perturbation: fixed by the seed, shared by the planners and grippers of a trial,
within its stated ranges, and a board the robot can still route."""

from __future__ import annotations

import dataclasses
import math

import pytest

from craft_ui.bench.perturb import (
    FRICTION_SCALE_RANGE,
    SHIFTS,
    draw_perturbation,
    perturbed_board,
)
from craft_ui.bench.sweep import trial_specs
from craft_ui.bench.trial import board_of
from craft_ui.board import load_board
from craft_ui.errors import BoardError, ParamError
from craft_ui.planner import build_plan_for_board
from tests.bench.fake_trial import SWEEP


@pytest.mark.parametrize("name", ["tier1_pegs", "tier3_mixed", "tier4_long", "random_t2_s1"])
def test_a_perturbed_board_is_valid_in_reach_and_moved_by_one_hole_at_most(name: str) -> None:
    nominal = board_of(name)
    moved_any = 0
    for trial in range(6):
        p = draw_perturbation(nominal, None, seed=3, trial=trial)
        board = perturbed_board(nominal, p)
        moved_any += len(p.fixture_shifts)
        for fid, dc, dr in p.fixture_shifts:
            assert (dc, dr) in SHIFTS[1:]
            a, b = nominal.fixtures.by_id(fid).hole, board.fixtures.by_id(fid).hole
            assert math.dist(a, b) == 1.0
        assert {f.id for f in board.fixtures} == {f.id for f in nominal.fixtures}
        assert FRICTION_SCALE_RANGE[0] <= p.gripper_friction_scale <= FRICTION_SCALE_RANGE[1]
        plan = build_plan_for_board(board, board.route())
        assert all(board.in_reach(s.pose.xyz) for s in plan.steps)
    assert moved_any > 0


def test_the_seed_fixes_the_perturbation_and_trials_differ() -> None:
    board = load_board("tier2_zigzag")
    a = draw_perturbation(board, None, seed=5, trial=0)
    assert a == draw_perturbation(board, None, seed=5, trial=0)
    others = [draw_perturbation(board, None, seed=5, trial=k) for k in range(1, 4)]
    others.append(draw_perturbation(board, None, seed=6, trial=0))
    assert all(o.lay_seed != a.lay_seed for o in others)
    assert len({o.gripper_friction_scale for o in [a, *others]}) == 5


def test_without_perturbation_only_the_lay_varies() -> None:
    board = load_board("tier2_zigzag")
    p = draw_perturbation(board, None, seed=4, trial=2, perturb=False)
    assert p.lay_seed == 6 and p.fixture_shifts == () and p.gripper_friction_scale == 1.0
    assert perturbed_board(board, p) == board


def test_every_planner_and_gripper_meets_the_same_perturbed_trial() -> None:
    specs = [s for s in trial_specs(SWEEP) if s.board == "tier3_loop" and s.trial == 1]
    assert len(specs) == 4
    board = board_of("tier3_loop")
    drawn = {draw_perturbation(board, s.route, seed=s.seed, trial=s.trial) for s in specs}
    assert len(drawn) == 1


def test_a_shift_the_board_does_not_allow_is_refused() -> None:
    board = load_board("tier1_pegs")
    f = board.fixtures.by_id(1)
    other = board.fixtures.by_id(2)
    p = draw_perturbation(board, None, seed=0, trial=0, perturb=False)
    onto = dataclasses.replace(
        p, fixture_shifts=((1, other.hole[0] - f.hole[0], other.hole[1] - f.hole[1]),)
    )
    with pytest.raises(BoardError, match="share hole"):
        perturbed_board(board, onto)


def test_the_gripper_friction_reaches_the_simulated_jaws() -> None:
    from craft_ui.robot.sim.config import SimConfig
    from craft_ui.robot.sim.gripper import cage_spec
    from craft_ui.robot.sim.world import scene_xml

    assert cage_spec("craft", 1.2).friction == pytest.approx(0.06)
    assert cage_spec("caging", 0.8).friction == pytest.approx(0.64)
    board = load_board("tier1_pegs")
    xml, _ = scene_xml(
        board, "caging", SimConfig(gripper_friction_scale=1.25), texture_path="x.png"
    )
    assert 'friction="1 0.005 0.0001"' in xml
    assert 'friction="0.8 0.005 0.0001"' not in xml  # the nominal caging jaws
    with pytest.raises(ParamError, match="gripper_friction_scale"):
        SimConfig(gripper_friction_scale=0.0)
