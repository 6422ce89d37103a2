"""One whole simulated routing run of a tier-1 board, and the ``craft-ui sim`` command."""

from __future__ import annotations

import json
import time

import pytest

from craft_ui.board import Board, board_from_dict, board_to_dict, load_board
from craft_ui.cli import main
from craft_ui.planner import build_plan_for_board, difficulty
from craft_ui.robot.runner import free_end_replanner
from craft_ui.robot.sim import SimBackend, simulate
from craft_ui.robot.supervisor import EventKind, Supervisor, SupervisorEvent, SupervisorState


@pytest.mark.slow
def test_tier1_board_routes_completely_in_time() -> None:
    board = load_board("tier1_clip")
    assert difficulty(board, board.route()).tier == 1
    t0 = time.perf_counter()
    run = simulate(board, None, planner="craft", seed=0, gripper="craft")
    wall = time.perf_counter() - t0
    assert run.failure is None, run.failure
    assert run.routed == (True, True)
    assert run.completion_ratio == 1.0
    assert run.execution_time_s > 5.0  # the motions took simulated time
    assert wall < 120.0


def _connector_board() -> Board:
    data = board_to_dict(load_board("tier1_pegs"))  # its placement and reach
    data["fixtures"] = [
        {"id": 0, "type": "connector", "hole": [3, 20], "yaw_deg": 0.0},
        {"id": 1, "type": "peg", "hole": [12, 12]},
        {"id": 2, "type": "connector", "hole": [18, 26], "yaw_deg": 90.0},
    ]
    data["cable"]["length_m"] = 0.5
    data["routes"] = {"default": "0, -1, 2"}
    for key in ("image", "camera"):
        data.pop(key, None)
    return board_from_dict(data)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2, 4])
def test_a_route_ending_at_a_connector_plugs_the_free_end_in(seed: int) -> None:
    # The free end is wherever the lay and the route left it, in reach or not: the connector's
    # steps are planned again from the cable as it lies when the route reaches it; an arm
    # takes the end 2.5 cm from it (fetching it closer first if it lies out of reach) and
    # lowers it into the socket, which holds it. (Planned from the first lay alone, seeds 1,
    # 3, 4 and 5 of this board stopped at the end grasp: the end not where it was guessed, or
    # out of reach; seeds 0-5 all plug it in now.)
    board = _connector_board()
    run = simulate(board, "0, -1, 2", planner="craft", seed=seed, gripper="craft")
    assert run.failure is None, run.failure
    assert run.routed == (True, True)


@pytest.mark.slow
def test_the_gui_supervisor_plans_the_free_end_from_the_cable_as_the_sim_sees_it() -> None:
    # Seed 1 of this board fails when the connector is planned from the first lay alone.
    board = _connector_board()
    backend = SimBackend(board, seed=1)
    with backend:
        plan = build_plan_for_board(
            board, board.route(None), initial_cable=backend.cable_xyz()[:, :2]
        )
        sup = Supervisor(backend, board, replan=free_end_replanner(board, backend.settled_cable))
        events: list[SupervisorEvent] = []
        sup.subscribe(events.append)
        sup.load_plan(plan)
        sup.run()
        assert sup.wait(timeout_s=300) is SupervisorState.DONE, sup.snapshot()
        assert sup.snapshot().item_routed == (True, True)
        assert any(e.kind is EventKind.REPLANNED for e in events)
        sup.close()


def test_sim_command_rejects_a_bad_route_with_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["sim", "tier1_clip", "--route", "0, 7", "--json"])
    assert code == 2
    err = capsys.readouterr().err
    assert "no fixture 7" in err and "Traceback" not in err


@pytest.mark.slow
def test_sim_command_prints_the_design_json(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["sim", "tier1_clip", "--route", "0, +1", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {
        "routed",
        "completion_ratio",
        "execution_time_s",
        "wall_time_s",
        "failure",
        "failure_category",
    }
    assert out["failure_category"] is None if out["failure"] is None else out["failure_category"]
    assert len(out["routed"]) == 1 and isinstance(out["routed"][0], bool)
