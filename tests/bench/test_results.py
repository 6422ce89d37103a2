"""A sweep's results survive: every finished trial is on disk as one line, a rerun runs
only the missing trials, a kill loses no finished trial and repeats none, and another
configuration in the same folder is refused."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from craft_ui.bench.cli import run_sweep
from craft_ui.bench.results import CONFIG, RESULTS, ResultsStore, read_results
from craft_ui.bench.sweep import trial_specs
from craft_ui.bench.trial import TrialResult, TrialSpec
from craft_ui.errors import ParamError
from tests.bench.fake_trial import SLEEP_ENV, SWEEP, fake_trial

REPO = Path(__file__).resolve().parents[2]


def _keys(out: Path) -> list[str]:
    return [json.loads(line)["key"] for line in (out / RESULTS).read_text().splitlines()]


class _Killed(Exception):
    pass


def test_a_sweep_writes_one_line_per_trial_and_its_config(tmp_path: Path) -> None:
    results, ran = run_sweep(SWEEP, tmp_path, progress=False, trial_fn=fake_trial)
    specs = trial_specs(SWEEP)
    assert ran == len(specs) == len(results) == 96
    assert sorted(_keys(tmp_path)) == sorted(s.key for s in specs)
    assert json.loads((tmp_path / CONFIG).read_text()) == SWEEP.to_json()
    line = json.loads((tmp_path / RESULTS).read_text().splitlines()[0])
    for field in (
        "board",
        "route",
        "tier",
        "planner",
        "gripper",
        "seed",
        "perturbation",
        "completion_ratio",
        "routed",
        "routed_items",
        "failure_category",
        "failure_reason",
        "execution_time_s",
        "wall_time_s",
        "version",
        "commit",
    ):
        assert field in line
    assert read_results(tmp_path) == [fake_trial(s) for s in _specs_in_file_order(tmp_path)]


def _specs_in_file_order(out: Path) -> list[TrialSpec]:
    return [TrialSpec.from_json(json.loads(x)) for x in (out / RESULTS).read_text().splitlines()]


def test_a_rerun_runs_only_the_missing_trials(tmp_path: Path) -> None:
    seen: list[str] = []

    def stop_after_ten(spec: TrialSpec) -> TrialResult:
        if len(seen) == 10:
            raise _Killed
        seen.append(spec.key)
        return fake_trial(spec)

    with pytest.raises(_Killed):
        run_sweep(SWEEP, tmp_path, progress=False, trial_fn=stop_after_ten)
    assert _keys(tmp_path) == seen
    again: list[str] = []

    def counting(spec: TrialSpec) -> TrialResult:
        again.append(spec.key)
        return fake_trial(spec)

    results, ran = run_sweep(SWEEP, tmp_path, progress=False, trial_fn=counting)
    assert ran == 86 and not set(again) & set(seen)
    keys = _keys(tmp_path)
    assert len(keys) == len(set(keys)) == 96 and keys[:10] == seen
    assert len(results) == 96
    # A third run finds nothing to do.
    assert run_sweep(SWEEP, tmp_path, progress=False, trial_fn=counting)[1] == 0


def test_a_torn_last_line_is_dropped_and_its_trial_run_again(tmp_path: Path) -> None:
    small = dataclasses.replace(SWEEP, tiers=(1,), trials=1)
    run_sweep(small, tmp_path, progress=False, trial_fn=fake_trial)
    path = tmp_path / RESULTS
    whole = path.read_bytes()
    lines = whole.splitlines(keepends=True)
    # The kill came while the last line was being written.
    path.write_bytes(b"".join(lines[:-1]) + lines[-1][:25])
    assert len(read_results(tmp_path)) == len(lines) - 1
    _, ran = run_sweep(small, tmp_path, progress=False, trial_fn=fake_trial)
    assert ran == 1
    assert sorted(path.read_bytes().splitlines()) == sorted(whole.splitlines())


def test_a_broken_line_in_the_middle_is_named(tmp_path: Path) -> None:
    small = dataclasses.replace(SWEEP, tiers=(1,), trials=1)
    run_sweep(small, tmp_path, progress=False, trial_fn=fake_trial)
    path = tmp_path / RESULTS
    lines = path.read_text().splitlines(keepends=True)
    path.write_text(lines[0] + "{not json\n" + "".join(lines[1:]))
    with pytest.raises(ParamError, match=r"results.jsonl:2: not a trial record"):
        read_results(tmp_path)


def test_another_configuration_in_the_same_folder_is_refused(tmp_path: Path) -> None:
    small = dataclasses.replace(SWEEP, tiers=(1,), trials=1)
    run_sweep(small, tmp_path, progress=False, trial_fn=fake_trial)
    before = (tmp_path / RESULTS).read_bytes()
    with pytest.raises(ParamError, match=r"another configuration \(trials 1 → 2\)"):
        run_sweep(
            dataclasses.replace(small, trials=2), tmp_path, progress=False, trial_fn=fake_trial
        )
    with pytest.raises(ParamError, match=r"seed 7 → 8"):
        run_sweep(dataclasses.replace(small, seed=8), tmp_path, progress=False, trial_fn=fake_trial)
    assert (tmp_path / RESULTS).read_bytes() == before
    (tmp_path / CONFIG).unlink()
    with pytest.raises(ParamError, match=r"has no config\.json"):
        run_sweep(small, tmp_path, progress=False, trial_fn=fake_trial)


def test_two_sweeps_never_write_to_one_folder(tmp_path: Path) -> None:
    config = SWEEP.to_json()
    with ResultsStore.open(tmp_path, config):
        with pytest.raises(ParamError, match="another bench is writing"):
            with ResultsStore.open(tmp_path, config):
                pass


def test_a_killed_sweep_resumes_without_losing_or_repeating_a_trial(tmp_path: Path) -> None:
    """SIGKILL (no clean-up at all) in the middle of a 2-worker sweep, then a rerun."""
    env = {**os.environ, SLEEP_ENV: "0.05", "PYTHONPATH": str(REPO)}
    cmd = [sys.executable, "-m", "tests.bench.fake_trial", str(tmp_path), "2"]
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, start_new_session=True)
    path = tmp_path / RESULTS
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if path.exists() and path.read_bytes().count(b"\n") >= 20:
                break
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    kept = path.read_bytes()
    finished = kept[: kept.rfind(b"\n") + 1].splitlines()
    assert 20 <= len(finished) < 96, "the sweep was not killed in the middle"
    subprocess.run(cmd, cwd=REPO, env={**env, SLEEP_ENV: "0"}, check=True, timeout=300)
    lines = path.read_bytes().splitlines()
    keys = [json.loads(x)["key"] for x in lines]
    assert lines[: len(finished)] == finished  # nothing finished was lost or rewritten
    assert len(keys) == len(set(keys)) == 96  # nothing repeated, nothing missing
    assert sorted(keys) == sorted(s.key for s in trial_specs(SWEEP))
