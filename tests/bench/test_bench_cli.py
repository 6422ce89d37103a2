"""``craft-ui bench`` as a user meets it: the options resolve to one sweep (``--quick`` a
preset that explicit options override), progress goes to stderr and not under ``--json``,
and another configuration in a used folder is refused with one line and exit status 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import craft_ui.bench.cli as bench_cli
from craft_ui.bench.results import CONFIG, RESULTS
from craft_ui.bench.sweep import SweepConfig, trial_specs
from craft_ui.cli import bench_options, build_parser, main
from tests.bench.fake_trial import fake_trial


def _config(*argv: str) -> SweepConfig:
    return bench_cli.sweep_config(bench_options(build_parser().parse_args(["bench", *argv])))


def test_quick_is_one_static_board_per_tier_both_planners_and_grippers() -> None:
    quick = _config("--quick", "--seed", "4")
    specs = trial_specs(quick)
    assert len(specs) == 16
    assert sorted({s.tier for s in specs}) == [1, 2, 3, 4]
    assert {(s.planner, s.gripper) for s in specs} == {
        ("craft", "craft"),
        ("craft", "caging"),
        ("baseline", "craft"),
        ("baseline", "caging"),
    }
    assert {s.seed for s in specs} == {4}
    assert _config("--quick", "--tiers", "2", "--trials", "3").tiers == (2,)
    assert _config("--quick", "--trials", "3").trials == 3


def test_the_old_options_still_pick_the_same_sweep() -> None:
    c = _config(
        "--tiers",
        "1,3",
        "--configs",
        "1",
        "--trials",
        "2",
        "--planner",
        "craft",
        "--gripper",
        "caging",
    )
    specs = trial_specs(c)
    assert [(s.board, s.trial, s.planner, s.gripper) for s in specs] == [
        ("tier1_clip", 0, "craft", "caging"),
        ("tier1_clip", 1, "craft", "caging"),
        ("tier3_loop", 0, "craft", "caging"),
        ("tier3_loop", 1, "craft", "caging"),
    ]
    r = _config("--random", "2", "--tiers", "4", "--planner", "baseline")
    assert [s.board for s in trial_specs(r)] == ["random_t4_s0", "random_t4_s1"]
    later = _config("--random", "2", "--board-seed", "2004", "--tiers", "4")
    assert [s.board for s in trial_specs(later)][::2] == ["random_t4_s2004", "random_t4_s2005"]
    assert "first_board_seed" not in r.to_json()  # older results folders still resume
    assert later.to_json()["first_board_seed"] == 2004
    assert build_parser().parse_args(["bench", "--jobs", "3"]).workers == 3


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--tiers", "5"], "--tiers: '5' is not a tier"),
        (["--planner", "fast"], "--planner: 'fast' is not valid"),
        (["--gripper", "magnet"], "--gripper: 'magnet' is not valid"),
        (["--trials", "0"], "--trials must be at least 1"),
        (["--seed", "-1"], "--seed: -1 is negative"),
        (["--board-seed", "3"], "--board-seed picks drawn boards"),
        (["--workers", "0"], "--workers: 0 is not a count"),
        (["--address", "h:1"], "--address is for --executor ray"),
    ],
)
def test_bad_options_get_one_line_and_status_2(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", *argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.fixture
def cheap(monkeypatch: pytest.MonkeyPatch) -> None:
    """Trials through the fake at the seam (in this process: --workers 1)."""
    monkeypatch.setattr(bench_cli, "run_trial", fake_trial)


ARGS = ["bench", "--tiers", "1,2", "--configs", "1", "--trials", "2", "--workers", "1"]


def test_a_sweep_shows_progress_on_stderr_and_prints_its_report(
    cheap: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main([*ARGS, "--out", str(out)]) == 0
    cap = capsys.readouterr()
    assert "8/8" in cap.err and "completion so far" in cap.err
    assert "## Table II" in cap.out and (out / "report.md").read_text() in cap.out
    assert len((out / RESULTS).read_text().splitlines()) == 8


def test_json_prints_one_object_and_no_progress(
    cheap: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main([*ARGS, "--out", str(out), "--json"]) == 0
    cap = capsys.readouterr()
    obj = json.loads(cap.out)
    assert obj["ran"] == 8 and obj["resumed"] == 0 and obj["trials"] == 8
    assert {row["tier"] for row in obj["table2"]} == {1, 2}
    assert "trial/s" not in cap.err and "completion so far" not in cap.err
    # Rerun: everything is there already.
    assert main([*ARGS, "--out", str(out), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["ran"] == 0 and again["resumed"] == 8 and again["table2"] == obj["table2"]


def test_another_configuration_in_a_used_folder_is_refused_in_one_line(
    cheap: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main([*ARGS, "--out", str(out), "--json"]) == 0
    capsys.readouterr()
    config = (out / CONFIG).read_text()
    assert main([*ARGS, "--seed", "3", "--out", str(out), "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.count("\n") == 1
    assert "another configuration (seed 0 → 3)" in cap.err and "use another --out" in cap.err
    assert (out / CONFIG).read_text() == config
