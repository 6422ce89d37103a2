"""``craft-ui bench``: the simulated Table II (completion ratio and execution time per tier,
CRAFT vs the baseline), Table III (planner × gripper) and the failure categories, as a sweep
that can run for hours.

Every finished trial is one line of ``--out DIR/results.jsonl`` (on disk before the next is
recorded); a rerun with the same arguments runs only the trials missing from it, and other
arguments in the same folder are refused. ``--seed`` fixes every trial's perturbation (cable
lay, fixture shifts, gripper friction; :mod:`craft_ui.bench.perturb`). Trials run in
``--workers`` local processes or, with ``--executor ray``, on a Ray cluster. At the end
``DIR/report.md`` and its plots are written (``craft-ui bench report DIR`` redraws them from
``results.jsonl`` alone) and the report is printed.
"""

from __future__ import annotations

import dataclasses
import logging
import statistics
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from craft_ui.bench.args import DEFAULTS, QUICK
from craft_ui.bench.executors import all_cores, make_executor
from craft_ui.bench.report import summarize, write_report
from craft_ui.bench.results import RESULTS, ResultsStore, read_results
from craft_ui.bench.sweep import (
    GRIPPERS,
    PLANNERS,
    SweepConfig,
    longest_first,
    parse_tiers,
    split_names,
    trial_specs,
)
from craft_ui.bench.trial import TrialFn, TrialResult, code_version, run_trial
from craft_ui.errors import ParamError

if TYPE_CHECKING:
    from craft_ui.robot.sim.harness import LookMode

log = logging.getLogger("craft_ui.bench")


@dataclasses.dataclass(frozen=True)
class BenchOptions:
    """What ``craft-ui bench`` was asked for (:func:`craft_ui.bench.args.add_arguments` has
    each flag's help).

    Attributes:
        tiers, configs, random, trials, planner, gripper: the sweep's options as given
            (comma-separated names for tiers, planner and gripper); None: not given, so
            ``--quick`` or :data:`craft_ui.bench.args.DEFAULTS` fills it.
        board_seed: with ``random``: the first seed of the drawn boards of each tier.
        seed: fixes every trial's perturbation.
        quick: the :data:`craft_ui.bench.args.QUICK` preset under what is given.
        perturb: shift the fixtures and the gripper friction between trials, not only the lay.
        look: how the simulator looks at the cable, ``image`` or ``truth`` (a diagnostic).
        workers: parallel trials; None: all cores.
        executor: ``process`` or ``ray``.
        address: the Ray cluster (``ray``); None: a local one.
        out: the results folder.
        json: print one JSON object, no progress bar.
    """

    tiers: str | None = None
    configs: int | None = None
    random: int | None = None
    trials: int | None = None
    planner: str | None = None
    gripper: str | None = None
    board_seed: int = 0
    seed: int = 0
    quick: bool = False
    perturb: bool = True
    look: LookMode = "image"
    workers: int | None = None
    executor: str = "process"
    address: str | None = None
    out: str = "bench-results"
    json: bool = False


@dataclasses.dataclass(frozen=True)
class BenchReportOptions:
    """What ``craft-ui bench report`` was asked for.

    Attributes:
        dir: the results folder to report on.
        json: print one JSON object instead of the report.
    """

    dir: str
    json: bool = False


def sweep_config(options: BenchOptions) -> SweepConfig:
    """The sweep the options ask for (``--quick`` fills what was not given)."""
    base = QUICK if options.quick else DEFAULTS
    given = {
        "tiers": options.tiers,
        "configs": options.configs,
        "random": options.random,
        "trials": options.trials,
        "planner": options.planner,
        "gripper": options.gripper,
    }

    def pick(name: str) -> Any:
        return base[name] if given[name] is None else given[name]

    random_k = pick("random")
    if random_k < 0:
        raise ParamError("--random must be at least 1 (or left out for the static boards)")
    return SweepConfig(
        tiers=parse_tiers(pick("tiers")),
        configs=pick("configs"),
        random=random_k,
        trials=pick("trials"),
        planners=split_names(pick("planner"), PLANNERS, "planner"),
        grippers=split_names(pick("gripper"), GRIPPERS, "gripper"),
        seed=options.seed,
        perturb=options.perturb,
        first_board_seed=options.board_seed,
        look=options.look,
    )


def run_sweep(
    config: SweepConfig,
    out: Path,
    *,
    executor: str = "process",
    workers: int = 1,
    address: str | None = None,
    progress: bool = True,
    trial_fn: TrialFn | None = None,
) -> tuple[list[TrialResult], int]:
    """Run the trials of ``config`` missing from ``out`` and record each as it finishes
    (``trial_fn``: :func:`run_trial` unless another is given).

    Returns:
        (every trial of the sweep in ``out``, how many ran now).

    Raises:
        ParamError: ``out`` holds another sweep, or bad executor settings.
    """
    trial_fn = trial_fn or run_trial
    specs = trial_specs(config)
    ex = make_executor(executor, workers, address)
    with ResultsStore.open(out, config.to_json()) as store:
        pending = longest_first([s for s in specs if s.key not in store.done])
        resumed = len(specs) - len(pending)
        _warn_other_code(store.done.values())
        if resumed:
            log.info(
                "%s: %d of %d trials already done; running the %d left",
                out,
                resumed,
                len(specs),
                len(pending),
            )
        ran = 0
        with _Progress(
            len(specs), [store.done[s.key] for s in specs if s.key in store.done], progress
        ) as bar:
            for result in ex.run(pending, trial_fn):
                store.append(result)
                ran += 1
                bar.add(result)
        results = [store.done[s.key] for s in specs if s.key in store.done]
    return results, ran


def _warn_other_code(done: Iterable[TrialResult]) -> None:
    """Resuming over trials that other code ran mixes them in one report: say so (each line
    keeps the version that ran it)."""
    now = code_version()
    other = Counter((r.version, r.commit) for r in done if (r.version, r.commit) != now)
    for (version, commit), n in sorted(other.items(), key=str):
        log.warning(
            "%d recorded trials ran on craft_ui %s, commit %s (this is %s, commit %s)",
            n,
            version,
            commit,
            now[0],
            now[1],
        )


class _Progress:
    """done / total, completion so far and an ETA on stderr (tqdm)."""

    def __init__(self, total: int, done: list[TrialResult], enabled: bool) -> None:
        self.total = total
        self.ratios = [r.completion_ratio for r in done]
        self.enabled = enabled
        self._bar: Any = None
        self._redirect: Any = None

    def __enter__(self) -> _Progress:
        if self.enabled:
            from tqdm import tqdm
            from tqdm.contrib.logging import logging_redirect_tqdm

            self._bar = tqdm(
                total=self.total,
                initial=len(self.ratios),
                unit="trial",
                desc="bench",
                file=sys.stderr,
                dynamic_ncols=True,
                smoothing=0.05,
            )
            self._redirect = logging_redirect_tqdm()
            self._redirect.__enter__()
            self._postfix()
        return self

    def _postfix(self) -> None:
        if self.ratios:
            self._bar.set_postfix_str(f"completion so far {statistics.fmean(self.ratios):.2f}")

    def add(self, result: TrialResult) -> None:
        self.ratios.append(result.completion_ratio)
        if self._bar is not None:
            self._postfix()
            self._bar.update(1)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._redirect.__exit__(*exc)
            self._bar.close()


def _report(
    out: Path,
    results: list[TrialResult],
    as_json: bool,
    print_json: Callable[[Any], None],
    extra: dict[str, Any],
) -> int:
    path, pngs = write_report(out, results)
    md = path.read_text(encoding="utf-8")
    if as_json:
        s = summarize(results)
        print_json(
            {
                "out": str(out),
                "results": str(out / RESULTS),
                "report": str(path),
                "plots": [str(p) for p in pngs],
                **extra,
                "trials": s.trials,
                "table2": [
                    {
                        "tier": t,
                        "planner": c[0],
                        "gripper": c[1],
                        "trials": cell.trials,
                        "completion": cell.completion.mean,
                        "completion_ci95": [cell.completion.lo, cell.completion.hi],
                        "complete": cell.complete,
                        "execution_time_s": cell.time_s.mean if cell.time_s else None,
                    }
                    for (t, c), cell in sorted(s.by_tier.items())
                ],
                "table3": [
                    {
                        "planner": c[0],
                        "gripper": c[1],
                        "trials": cell.trials,
                        "completion": cell.completion.mean,
                        "complete": cell.complete,
                    }
                    for c, cell in s.by_condition.items()
                ],
                "failures": {
                    f"{c[0]}+{c[1]}": {k.value: v for k, v in sorted(counts.items())}
                    for c, counts in s.failures.items()
                },
                "report_md": md,
            }
        )
    else:
        print(md, end="")
        files = ", ".join(str(p) for p in [out / RESULTS, path, *pngs])
        print(f"files: {files}")
    return 0


def run_bench_report(options: BenchReportOptions, print_json: Callable[[Any], None]) -> int:
    """``craft-ui bench report``: the report of the trials recorded in ``options.dir``."""
    out = Path(options.dir)
    results = read_results(out)
    if not results:
        raise ParamError(f"{out / RESULTS} holds no finished trial yet")
    return _report(out, results, options.json, print_json, {})


def run_bench(options: BenchOptions, print_json: Callable[[Any], None]) -> int:
    """``craft-ui bench``: see the module docstring."""
    config = sweep_config(options)
    workers = options.workers if options.workers is not None else all_cores()
    out = Path(options.out)
    t0 = time.perf_counter()
    try:
        results, ran = run_sweep(
            config,
            out,
            executor=options.executor,
            workers=workers,
            address=options.address,
            progress=not options.json,
        )
    except KeyboardInterrupt:
        log.warning(
            "interrupted: the finished trials are in %s; run the same command to resume",
            out / RESULTS,
        )
        raise
    wall = time.perf_counter() - t0
    log.info("bench: %d trials run in %.0f s (%d recorded before)", ran, wall, len(results) - ran)
    return _report(
        out,
        results,
        options.json,
        print_json,
        {
            "ran": ran,
            "resumed": len(results) - ran,
            "wall_time_s": wall,
            "config": config.to_json(),
        },
    )
