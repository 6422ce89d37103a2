"""`craft-ui plan --json` prints one `craft_ui.plan/1` object in the shape docs/contracts.md gives."""

from __future__ import annotations

import json

import pytest

from craft_ui.board import static_board_names
from craft_ui.cli import main
from craft_ui.planner.plan import ACTIONS, ARMS, PLAN_SCHEMA

STEP_KEYS = {"index", "arm", "role", "primitive", "fixture", "phase", "action", "pose", "speed_m_s"}
POSE_KEYS = {"x_m", "y_m", "z_m", "yaw_deg"}


@pytest.mark.parametrize("planner", ["craft", "baseline"])
def test_plan_json_shape(planner: str, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["plan", "demo_tier2", "--json", "--planner", planner])
    out, _ = capsys.readouterr()
    assert rc == 0
    assert out.count("\n") == 1
    d = json.loads(out)
    assert d["schema"] == PLAN_SCHEMA == "craft_ui.plan/1"
    assert d["route"] == "0, -1, +2, 3"
    assert d["planner"] == planner
    assert set(d["difficulty"]) == {"score", "tier", "n_unimanual", "n_bimanual", "turning_deg"}
    assert isinstance(d["notes"], list)
    steps = d["steps"]
    assert steps and [s["index"] for s in steps] == list(range(len(steps)))
    for s in steps:
        assert STEP_KEYS <= set(s)
        assert s["arm"] in ARMS and s["role"] in ("lead", "follow") and s["action"] in ACTIONS
        assert s["primitive"] in ("initial", "unimanual", "bimanual", "hand_swap", "baseline")
        assert isinstance(s["fixture"], int) and isinstance(s["phase"], str)
        assert set(s["pose"]) == POSE_KEYS
        assert all(isinstance(v, float) for v in s["pose"].values())
        assert isinstance(s["speed_m_s"], float) and s["speed_m_s"] > 0
    assert [s["fixture"] for s in steps if s["completes_item"]] == [1, 2, 3]


def test_plan_json_with_param_and_text(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "demo_tier2", "--json", "--param", "omega=2"]) == 0
    d = json.loads(capsys.readouterr().out)
    lifts = sorted({round(s["pose"]["z_m"], 9) for s in d["steps"] if s["phase"] == "G1"})
    assert lifts == pytest.approx([2 * 0.022, 2 * 0.030, 2 * 0.035])  # ω·h of clip, C-clip, peg
    assert main(["plan", "demo_tier2"]) == 0
    out = capsys.readouterr().out
    assert "planner craft" in out and "hand_swap" in out


def test_plan_route_of_f0_alone_is_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "demo_tier2", "--route", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nothing to route after F0" in err


@pytest.mark.parametrize("name", static_board_names())
def test_every_static_board_plans(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    for planner in ("craft", "baseline"):
        assert main(["plan", name, "--json", "--planner", planner]) == 0
        assert json.loads(capsys.readouterr().out)["steps"]
