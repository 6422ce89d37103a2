"""The report comes from results.jsonl alone: the same lines give the same report.md and
plots, whatever their order; its tables count what the lines hold and carry the paper's
numbers beside ours."""

from __future__ import annotations

import dataclasses
import json
import random
import shutil
import sys
from pathlib import Path

import pytest

from craft_ui.bench.cli import run_sweep
from craft_ui.bench.report import REPORT, report_markdown, summarize, write_report
from craft_ui.bench.results import RESULTS, read_results
from craft_ui.cli import main
from craft_ui.robot.failure import FailureCategory
from tests.bench.fake_trial import SWEEP, fake_trial

PLOTS = ("completion_per_tier.png", "time_per_tier.png", "failure_categories.png")


@pytest.fixture(scope="module")
def swept(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sweep")
    run_sweep(SWEEP, out, progress=False, trial_fn=fake_trial)
    return out


def _copy_results(src: Path, dst: Path, shuffle: bool) -> Path:
    dst.mkdir()
    lines = (src / RESULTS).read_text().splitlines(keepends=True)
    if shuffle:
        random.Random(1).shuffle(lines)
    (dst / RESULTS).write_text("".join(lines))
    return dst


def test_the_same_results_give_the_same_report_and_plots(swept: Path, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    a = _copy_results(swept, tmp_path / "a", shuffle=False)
    b = _copy_results(swept, tmp_path / "b", shuffle=True)
    write_report(a, read_results(a))
    write_report(b, read_results(b))
    assert (a / REPORT).read_bytes() == (b / REPORT).read_bytes()
    for png in PLOTS:
        assert (a / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (a / png).read_bytes() == (b / png).read_bytes(), png
    # Drawn again over the old files: the same bytes.
    before = (a / REPORT).read_bytes()
    write_report(a, read_results(a))
    assert (a / REPORT).read_bytes() == before


def test_the_report_command_redraws_from_results_jsonl_alone(
    swept: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = _copy_results(swept, tmp_path / "only", shuffle=False)
    assert main(["bench", "report", str(out)]) == 0
    printed = capsys.readouterr().out
    md = (out / REPORT).read_text()
    assert md in printed
    assert main(["bench", "report", str(out), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["report_md"] == md and obj["trials"] == 96
    assert main(["bench", "report", str(tmp_path / "nowhere")]) == 2


def test_the_tables_count_what_the_lines_hold(swept: Path) -> None:
    results = read_results(swept)
    s = summarize(results)
    craft = [r for r in results if (r.spec.planner, r.spec.gripper) == ("craft", "craft")]
    cell = s.by_condition[("craft", "craft")]
    assert cell.trials == len(craft) == 24
    assert cell.complete == sum(r.complete for r in craft)
    assert cell.completion.mean == pytest.approx(sum(r.completion_ratio for r in craft) / 24)
    assert cell.completion.lo is not None and cell.completion.hi is not None
    assert 0.0 <= cell.completion.lo <= cell.completion.mean <= cell.completion.hi <= 1.0
    failed = sum(s.failures[("craft", "craft")].values())
    assert failed == 24 - cell.complete
    tier4 = s.by_tier[(4, ("baseline", "caging"))]
    assert tier4.trials == 6 and tier4.configs == 2


def test_the_report_puts_the_papers_numbers_beside_ours(swept: Path, tmp_path: Path) -> None:
    out = _copy_results(swept, tmp_path / "r", shuffle=False)
    path, _ = write_report(out, read_results(out))
    md = path.read_text()
    assert "| completion | CRAFT, paper | 96.7 % | 87.8 % | 81.5 % | 71.9 % |" in md
    assert "| time [s] | baseline, paper | 108 | n/a | n/a | n/a |" in md
    assert "88.3 %" in md and "25.0 %" in md  # Table III
    for cat in FailureCategory:
        assert f"| {cat.label} |" in md
    assert "baseline (MOTORCYCLE 1.0-like) + caging gripper" in md
    assert "(paper: 55/80)" in md


def test_without_matplotlib_the_report_says_so_in_one_line(
    swept: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # as if it were not installed
    out = _copy_results(swept, tmp_path / "noplots", shuffle=False)
    path, pngs = write_report(out, read_results(out))
    md = path.read_text()
    assert pngs == [] and not any((out / p).exists() for p in PLOTS)
    notes = [line for line in md.splitlines() if "matplotlib is not installed" in line]
    assert len(notes) == 1 and "craft_ui[plots]" in notes[0]
    assert "## Plots" not in md
    shutil.rmtree(out)


def test_the_report_says_whether_perception_was_in_the_loop(swept: Path) -> None:
    results = read_results(swept)
    assert {r.spec.look for r in results} == {"image"}  # the sweep's default look
    md = report_markdown(summarize(results))
    assert "Perception is in the loop" in md and "Perception is perfect" not in md
    truth = [
        dataclasses.replace(r, spec=dataclasses.replace(r.spec, look="truth")) for r in results
    ]
    md_truth = report_markdown(summarize(truth))
    assert "Perception is perfect" in md_truth and "Perception is in the loop" not in md_truth
    mixed = truth[: len(truth) // 2] + list(results[len(results) // 2 :])
    assert "mix traced overhead renders" in report_markdown(summarize(mixed))
