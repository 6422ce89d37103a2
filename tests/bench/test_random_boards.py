"""Random routing configurations: in their tier, plannable, reproducible, and new."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from craft_ui.bench.boards import (
    MIN_SPACING_HOLES,
    REGION_X_M,
    REGION_Y_M,
    main,
    random_board,
)
from craft_ui.board import FixtureType, board_to_json, load_board, static_board_names
from craft_ui.errors import ParamError
from craft_ui.planner import build_plan_for_board, difficulty


@pytest.mark.parametrize("tier", [1, 2, 3, 4])
def test_a_random_board_is_in_its_tier_and_plannable(tier: int) -> None:
    for seed in range(3):
        board = random_board(tier, seed)
        route = board.route()
        assert difficulty(board, route).tier == tier
        plan = build_plan_for_board(board, route)
        assert plan.steps and all(board.in_reach(s.pose.xyz) for s in plan.steps)
        holes = [f.hole for f in board.fixtures]
        assert all(
            math.dist(a, b) >= MIN_SPACING_HOLES for i, a in enumerate(holes) for b in holes[:i]
        )


def test_every_fixture_is_drawn_in_the_region_boards_are_promised_to_work_in() -> None:
    # Past |y| = 0.2 m the follower holding the cable beyond a clip is sent 0.25 m across
    # the robot's mid-plane, where its IK gives out: the benchmark measures the region an
    # operator's board is promised (robot x ≤ 0.36 m, |y| ≤ 0.20 m), all of it.
    ys: list[float] = []
    for tier in (1, 2, 3, 4):
        for seed in range(6):
            board = random_board(tier, seed)
            for f in board.fixtures:
                x, y, _ = board.placement.robot_from_board([*board.grid.xy_of_hole(f.hole), 0.0])
                assert REGION_X_M[0] - 1e-9 <= x <= REGION_X_M[1] + 1e-9, (tier, seed, f)
                assert REGION_Y_M[0] - 1e-9 <= y <= REGION_Y_M[1] + 1e-9, (tier, seed, f)
                ys.append(y)
    assert min(ys) < -0.15 and max(ys) > 0.15


def test_random_boards_are_reproducible_and_differ_by_seed() -> None:
    assert board_to_json(random_board(3, 5)) == board_to_json(random_board(3, 5))
    assert board_to_json(random_board(3, 5)) != board_to_json(random_board(3, 6))
    statics = {load_board(n).fixtures for n in static_board_names()}
    assert random_board(2, 0).fixtures not in statics


def test_some_routes_end_at_a_connector_whose_socket_faces_the_route() -> None:
    ended = 0
    for seed in range(12):
        board = random_board(2, seed)
        route = board.route()
        last = board.fixtures.by_id(route.items[-1].fixture_id)
        if last.type is not FixtureType.CONNECTOR:
            continue
        ended += 1
        prev = board.xy_of(route.items[-2].fixture_id) - board.xy_of(last.id)
        facing = math.degrees(math.atan2(prev[1], prev[0])) - (last.yaw_deg or 0.0)
        assert abs((facing + 180.0) % 360.0 - 180.0) <= 22.5 + 1e-9
    assert 1 <= ended <= 8


def test_a_bad_tier_is_refused() -> None:
    with pytest.raises(ParamError, match="tier 5"):
        random_board(5, 0)


def test_the_command_writes_a_board_the_simulator_can_load(tmp_path: Path) -> None:
    assert main(["--tier", "2", "--seed", "1", "--out", str(tmp_path)]) == 0
    board = load_board(tmp_path / "board.json")
    assert board.name == "random_t2_s1"
    assert main(["--tier", "7", "--out", str(tmp_path)]) == 2


def test_the_bench_names_drawn_boards_so_a_worker_can_draw_them_again() -> None:
    from craft_ui.bench.sweep import random_boards
    from craft_ui.bench.trial import board_of

    picked = random_boards([1, 3], 2)
    assert [(n, t) for n, t, _ in picked] == [
        ("random_t1_s0", 1),
        ("random_t1_s1", 1),
        ("random_t3_s0", 3),
        ("random_t3_s1", 3),
    ]
    for name, tier, score in picked:
        board = board_of(name)
        assert board_to_json(board) == board_to_json(random_board(tier, int(name[-1])))
        assert difficulty(board, board.route()).score == score
    assert board_of("demo_tier2").name == "demo_tier2"
