"""Each grasp carries the turn its hold will make (``Step.hold_turn_rad``), so a backend can
choose the grasp's yaw for the wrap ahead."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from craft_ui.board.file import load_board
from craft_ui.planner import Step, build_plan_for_board
from craft_ui.planner.hold import MAX_HOLD_TURN_RAD, hold_turn, with_hold_turns
from craft_ui.planner.plan import Plan, Pose


def _step(k: int, action: str, yaw_deg: float, **kw: object) -> Step:
    pose = Pose(0.1 + 0.01 * k, 0.2, 0.05, math.radians(yaw_deg))
    return Step(k, "right", "lead", "unimanual", 1, 1, "G5", action, pose, 0.1, **kw)  # type: ignore[arg-type]


def test_a_hold_turn_adds_up_the_wrap_modulo_a_half_turn() -> None:
    # 60° a move, four times: 240° in all, although each pose's yaw alone (mod 180°) says
    # nothing of how far round the jaws have come; then 30° back.
    yaws = [0.0, 60.0, 120.0, 180.0, 240.0, 210.0]
    steps = [_step(0, "cage", 0.0)] + [_step(k, "move", y) for k, y in enumerate(yaws[1:], 1)]
    steps.append(_step(len(steps), "release", 210.0))
    steps.append(_step(len(steps), "move", 0.0))  # after the release: not part of the hold
    lo, hi = hold_turn(steps, 0)
    assert lo == pytest.approx(0.0)
    assert hi == pytest.approx(math.radians(240.0))


def test_holding_the_free_end_a_prescribed_yaw_turns_modulo_a_whole_turn() -> None:
    # Holding the end, 150° a step is 150° (which end of the tunnel the cable sticks out of
    # matters), not −30°.
    steps = [_step(0, "grip", 0.0, from_end_m=0.025)]
    steps += [_step(k, "move", 150.0 * k, holds_yaw=True) for k in (1, 2)]
    assert hold_turn(steps, 0) == pytest.approx((0.0, math.radians(300.0)))
    plain = [_step(0, "grip", 0.0), *steps[1:]]
    assert hold_turn(plain, 0) == pytest.approx((math.radians(-60.0), 0.0))


def _phase(step: Step, phase: str) -> Step:
    return dataclasses.replace(step, phase=phase)


def test_a_wrap_s_g1_to_g2_turns_by_the_sweep_of_the_heading_from_p_i() -> None:
    # G1 and G2 point the jaws along the cable away from P_i: from 14° to −81° the cable
    # sweeps −95° past P_i and the held tunnel with it, not +85° (modulo a half turn).
    steps = [
        _step(0, "cage", -36.0),
        _phase(_step(1, "slide", 14.0), "G1"),
        _phase(_step(2, "move", -81.0), "G2"),
        _phase(_step(3, "move", -39.0), "G4"),
    ]
    lo, hi = hold_turn(steps, 0)
    assert lo == pytest.approx(math.radians(-45.0))
    assert hi == pytest.approx(math.radians(50.0))
    # Elsewhere a move still turns the jaws the short way modulo a half turn.
    steps[2] = _phase(steps[2], "G3")
    assert hold_turn(steps, 0)[1] == pytest.approx(math.radians(50.0 + 85.0 + 42.0))


def test_the_turn_is_written_on_the_grasp_and_its_approach_only() -> None:
    # An approach's moves and its close share the grasp's xy.
    at = _step(0, "move", 0.0).pose
    steps = [
        _step(0, "move", 0.0),
        dataclasses.replace(_step(1, "move", 0.0), pose=at),
        dataclasses.replace(_step(2, "cage", 0.0), pose=at),
        _step(3, "move", 90.0),
        _step(4, "release", 90.0),
    ]
    out = with_hold_turns(steps)
    assert [s.hold_turn_rad is not None for s in out] == [True, True, True, False, False]
    assert out[2].hold_turn_rad == pytest.approx((0.0, math.radians(90.0)))


def _plan(name: str) -> Plan:
    board = load_board(name)
    return build_plan_for_board(board, board.route(None))


def test_a_loop_s_grasp_knows_the_wrap_ahead() -> None:
    # tier3_loop wraps fixture 2 by 266°: the leader's initial grasp holds the cable all the
    # way round, so its hold turns by at least that much.
    plan = _plan("tier3_loop")
    g0 = next(s for s in plan.steps if s.phase == "G0" and s.action == "cage")
    assert g0.hold_turn_rad is not None
    lo, hi = g0.hold_turn_rad
    assert math.degrees(hi - lo) > 250.0
    # Its approach moves carry the same turn; steps that are no grasp carry none.
    approach = [s for s in plan.steps if s.phase == "G0" and s.action == "move"]
    assert approach and all(s.hold_turn_rad == g0.hold_turn_rad for s in approach)
    assert all(s.hold_turn_rad is None for s in plan.steps if s.phase in ("G5", "release"))
    # And the JSON form keeps it.
    back = Step.from_json(g0.to_json())
    assert back.hold_turn_rad == pytest.approx(g0.hold_turn_rad)


def test_a_grasp_knows_every_pose_of_its_hold_and_the_turn_there() -> None:
    # Which of the jaws' two grasp yaws reaches the hold's poses is known only from them:
    # a grasp carries each of its arm's steps until it lets go, with the turn by then.
    plan = _plan("tier3_loop")
    steps = list(plan.steps)
    k = next(i for i, s in enumerate(steps) if s.phase == "G0" and s.action == "cage")
    g0 = steps[k]
    assert g0.hold_poses is not None and g0.hold_turn_rad is not None
    held = []
    for s in steps[k + 1 :]:
        if s.arm != g0.arm:
            continue
        if s.action == "release":
            break
        held.append(s)
    assert [h.xyz_m for h in g0.hold_poses] == [s.pose.xyz for s in held]
    turns = [0.0, *(h.turn_rad for h in g0.hold_poses)]
    assert (min(turns), max(turns)) == pytest.approx(g0.hold_turn_rad)
    assert all(s.hold_poses is None for s in held)
    back = Step.from_json(g0.to_json())
    assert back.hold_poses is not None
    assert np.allclose([h.xyz_m for h in back.hold_poses], [h.xyz_m for h in g0.hold_poses])
    assert [h.turn_rad for h in back.hold_poses] == pytest.approx(turns[1:])


@pytest.mark.parametrize("name", ["wrapping_t3_s3006", "wrapping_t4_s3001", "wrapping_t4_s3006"])
def test_no_hold_turns_the_jaws_further_than_the_wrist_can(name: str) -> None:
    # Drawn boards (kept as files: the generator's draws change with its region) whose
    # routes wrap on and on the same way while the next fixture lies on the leader's side
    # (no hand swap can give the cable away): the leader regrasps (two hand swaps) rather
    # than hold on past what its last joint can turn.
    board = load_board(Path(__file__).parent / "data" / f"{name}.json")
    plan = build_plan_for_board(board, board.route(None))
    spans = [
        math.degrees(s.hold_turn_rad[1] - s.hold_turn_rad[0])
        for s in plan.steps
        if s.hold_turn_rad is not None and s.action in ("cage", "grip")
    ]
    assert max(spans) <= math.degrees(MAX_HOLD_TURN_RAD), spans
    assert any("regrasps" in n for n in plan.notes)


def test_the_planner_s_wrist_is_the_yumi_model_s() -> None:
    # The planner may not import the robot layer; its copy of the last joint's range and
    # the margin the simulator keeps must be the model's.
    from craft_ui.planner.hold import WRIST_MARGIN_RAD, WRIST_RANGE_RAD
    from craft_ui.robot.yumi.wrist import HOLD_MARGIN_RAD, JOINT6_LOWER_RAD, JOINT6_UPPER_RAD

    assert WRIST_RANGE_RAD == pytest.approx(JOINT6_UPPER_RAD - JOINT6_LOWER_RAD, abs=1e-3)
    assert WRIST_MARGIN_RAD == pytest.approx(HOLD_MARGIN_RAD)


def test_half_turn_delta_folds_a_direction_into_the_half_turn_about_the_reference() -> None:
    from craft_ui.planner.hold import half_turn_delta

    assert half_turn_delta(0.3, 0.0) == pytest.approx(0.3)
    assert half_turn_delta(math.pi - 0.3, 0.0) == pytest.approx(-0.3)
    assert half_turn_delta(-math.pi + 0.3, 0.0) == pytest.approx(0.3)
    assert half_turn_delta(math.pi / 2.0, 0.0) == pytest.approx(math.pi / 2.0)
    assert half_turn_delta(7.0 * math.pi + 0.1, 0.0) == pytest.approx(0.1)
    assert half_turn_delta(2.0 + math.pi, 1.8) == pytest.approx(0.2)
