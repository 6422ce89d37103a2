"""Where trials run changes nothing recorded: this process, a process pool and a local Ray
instance with 2 workers give the same results.jsonl lines; one real simulated trial runs
through the seam and resumes as the cheap ones do."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from craft_ui.bench.cli import run_sweep
from craft_ui.bench.executors import ProcessExecutor, make_executor
from craft_ui.bench.results import RESULTS
from craft_ui.bench.sweep import SweepConfig, trial_specs
from craft_ui.bench.trial import TrialResult, TrialSpec, run_trial
from craft_ui.errors import ParamError
from tests.bench.fake_trial import SWEEP, fake_trial

REPO = Path(__file__).resolve().parents[2]
TINY = dataclasses.replace(SWEEP, tiers=(1, 2), configs=1, trials=2)
"""16 trials."""


def _lines(out: Path) -> list[dict[str, object]]:
    return sorted(
        (json.loads(x) for x in (out / RESULTS).read_text().splitlines()),
        key=lambda d: str(d["key"]),
    )


def test_a_process_pool_records_what_one_process_does(tmp_path: Path) -> None:
    run_sweep(TINY, tmp_path / "one", workers=1, progress=False, trial_fn=fake_trial)
    run_sweep(TINY, tmp_path / "pool", workers=2, progress=False, trial_fn=fake_trial)
    assert _lines(tmp_path / "one") == _lines(tmp_path / "pool")
    assert len(_lines(tmp_path / "pool")) == len(trial_specs(TINY)) == 16


def test_bad_executor_settings_are_refused() -> None:
    with pytest.raises(ParamError, match="--workers"):
        ProcessExecutor(0)
    with pytest.raises(ParamError, match="--address is for --executor ray"):
        make_executor("process", 2, "10.0.0.1:6379")
    with pytest.raises(ParamError, match="valid options: process, ray"):
        make_executor("slurm", 2, None)


REAL = SweepConfig(
    tiers=(1,), configs=1, random=0, trials=1, planners=("craft",), grippers=("craft",), seed=11
)
"""One real simulated trial: tier1_clip, CRAFT, perturbed from seed 11."""


def _outcome(d: dict[str, object]) -> dict[str, object]:
    """A line without what the clock measures."""
    timing = {"wall_time_s", "execution_wall_time_s", "cpu_time_s"}
    return {k: v for k, v in d.items() if k not in timing}


@pytest.fixture(scope="module")
def real_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("real")
    results, ran = run_sweep(REAL, out, workers=1, progress=False)
    assert ran == 1 and len(results) == 1
    return out


@pytest.mark.slow
def test_a_real_simulated_trial_is_recorded_and_resumed(real_run: Path) -> None:
    (line,) = _lines(real_run)
    spec = TrialSpec.from_json(line)
    assert (spec.board, spec.planner, spec.gripper, spec.seed) == (
        "tier1_clip",
        "craft",
        "craft",
        11,
    )
    r = TrialResult.from_json(line)
    assert len(r.routed) == 2 and 0.0 <= r.completion_ratio <= 1.0
    assert r.execution_time_s > 0 and r.wall_time_s >= r.execution_wall_time_s > 0
    assert (r.failure_reason is None) == (r.failure_category is None) == r.complete
    assert r.perturbation.lay_seed != 11 and 0.8 <= r.perturbation.gripper_friction_scale <= 1.25
    assert r.version and r.commit
    calls: list[TrialSpec] = []

    def never(s: TrialSpec) -> TrialResult:
        calls.append(s)
        return run_trial(s)

    assert run_sweep(REAL, real_run, progress=False, trial_fn=never)[1] == 0 and calls == []


@pytest.mark.slow
def test_ray_gives_the_results_the_process_pool_gives(
    tmp_path: Path, real_run: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ray = pytest.importorskip("ray")
    # The local Ray workers import the fake trial by name, as the pool's workers do.
    monkeypatch.setenv("PYTHONPATH", str(REPO))
    monkeypatch.setenv("RAY_USAGE_STATS_ENABLED", "0")
    # The executor starts a local instance with 2 CPUs and shuts it down after the sweep.
    run_sweep(
        TINY, tmp_path / "ray", executor="ray", workers=2, progress=False, trial_fn=fake_trial
    )
    assert not ray.is_initialized()
    # An instance already running (as with --address) is used and left running.
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        run_sweep(REAL, tmp_path / "ray_real", executor="ray", workers=2, progress=False)
        # Interrupted after some trials, a Ray sweep resumes like any other.
        half = dataclasses.replace(TINY, seed=TINY.seed + 1)
        done = [s.key for s in trial_specs(half)][:5]
        run_sweep(half, tmp_path / "pool_half", workers=2, progress=False, trial_fn=fake_trial)
        kept = [
            x
            for x in (tmp_path / "pool_half" / RESULTS).read_text().splitlines(keepends=True)
            if json.loads(x)["key"] in done
        ]
        (tmp_path / "pool_half" / RESULTS).write_text("".join(kept))
        _, ran = run_sweep(
            half,
            tmp_path / "pool_half",
            executor="ray",
            workers=2,
            progress=False,
            trial_fn=fake_trial,
        )
        assert ran == 16 - 5
    finally:
        ray.shutdown()
    run_sweep(TINY, tmp_path / "pool", workers=2, progress=False, trial_fn=fake_trial)
    assert _lines(tmp_path / "ray") == _lines(tmp_path / "pool")
    assert [_outcome(d) for d in _lines(tmp_path / "ray_real")] == [
        _outcome(d) for d in _lines(real_run)
    ]
    keys = [d["key"] for d in _lines(tmp_path / "pool_half")]
    assert len(keys) == len(set(keys)) == 16


def test_ray_missing_is_one_line_that_says_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)  # as if it were not installed
    with pytest.raises(ParamError, match=r"pip install 'craft_ui\[ray\]'"):
        make_executor("ray", 2, None)


def test_a_ray_address_where_nothing_listens_is_one_line(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free once closed: nothing listens there
    with pytest.raises(ParamError, match=rf"--address 127.0.0.1:{port}: nothing answers there"):
        run_sweep(
            TINY,
            tmp_path,
            executor="ray",
            address=f"127.0.0.1:{port}",
            progress=False,
            trial_fn=fake_trial,
        )
