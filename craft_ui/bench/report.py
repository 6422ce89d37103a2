"""The report of a sweep, from its ``results.jsonl`` alone: Table II (completion and time per
tier, CRAFT and the baseline), Table III (planner × gripper), the failure categories
(the paper's Fig. 8) and the paper's physical numbers beside ours.

:func:`summarize` is pure (results in, a frozen summary out, the same for the same lines in
any order); :func:`report_markdown` formats it; :func:`write_report` writes ``report.md`` and,
when matplotlib is installed, the PNG plots of :mod:`craft_ui.bench.plots`.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from craft_ui.bench.failures import PAPER_FIG8
from craft_ui.bench.perturb import FRICTION_SCALE_RANGE
from craft_ui.bench.trial import TrialResult
from craft_ui.robot.failure import FailureCategory

REPORT = "report.md"

Condition = tuple[str, str]
"""(planner, gripper)."""

CRAFT: Condition = ("craft", "craft")
MOTORCYCLE: Condition = ("baseline", "caging")
"""The paper's baseline as it ran it: the MOTORCYCLE 1.0 algorithm with its own caging
gripper."""

PAPER_TABLE2: dict[str, dict[int, tuple[float, float | None]]] = {
    "craft": {1: (0.967, 48.0), 2: (0.878, 74.0), 3: (0.815, 153.0), 4: (0.719, 164.0)},
    "baseline": {1: (0.532, 108.0), 2: (0.263, None), 3: (0.236, None), 4: (0.181, None)},
}
"""The paper's Table II (physical YuMi, 20 trials per cell): (completion, time [s]) per tier;
None where the approach never routed a configuration completely ("N/A")."""

PAPER_TABLE3: dict[Condition, float] = {
    ("baseline", "caging"): 0.250,
    ("baseline", "craft"): 0.339,
    ("craft", "caging"): 0.667,
    ("craft", "craft"): 0.883,
}
"""The paper's Table III (30 physical trials per condition, on six configurations where
MOTORCYCLE 1.0 failed on the torque limit)."""

PAPER_FULL_ROUTES = (55, 80)
"""CRAFT routed every fixture in 55 of its 80 Table II trials."""

PLANNER_NAMES = {"craft": "CRAFT", "baseline": "baseline (MOTORCYCLE 1.0-like)"}
GRIPPER_NAMES = {"craft": "CRAFT gripper (rollers)", "caging": "caging gripper (plain jaws)"}


@dataclasses.dataclass(frozen=True)
class Stat:
    """Mean of a sample with a 95 % confidence interval (Student's t; None below 2 values)."""

    n: int
    mean: float
    lo: float | None = None
    hi: float | None = None

    @classmethod
    def of(cls, xs: Sequence[float], bounds: tuple[float, float] | None = None) -> Stat | None:
        if not xs:
            return None
        mean = statistics.fmean(xs)
        if len(xs) < 2:
            return cls(len(xs), mean)
        from scipy.stats import t

        half = float(t.ppf(0.975, len(xs) - 1)) * statistics.stdev(xs) / math.sqrt(len(xs))
        lo, hi = mean - half, mean + half
        if bounds is not None:
            lo, hi = max(lo, bounds[0]), min(hi, bounds[1])
        return cls(len(xs), mean, lo, hi)

    def pct(self) -> str:
        ci = (
            f" [{100 * self.lo:.0f}, {100 * self.hi:.0f}]"
            if self.lo is not None and self.hi is not None
            else ""
        )
        return f"{100 * self.mean:.1f} %{ci}"

    def sec(self) -> str:
        ci = (
            f" [{self.lo:.0f}, {self.hi:.0f}]"
            if self.lo is not None and self.hi is not None
            else ""
        )
        return f"{self.mean:.1f}{ci}"


@dataclasses.dataclass(frozen=True)
class Cell:
    """The trials of one condition in one group (a tier, or the whole sweep).

    Attributes:
        trials: how many.
        configs: how many configurations they ran on.
        completion: completion ratio.
        complete: trials that routed every fixture.
        time_s: execution time of the complete trials (the paper's "N/A" when none).
    """

    trials: int
    configs: int
    completion: Stat
    complete: int
    time_s: Stat | None


@dataclasses.dataclass(frozen=True)
class Summary:
    """What the report says, computed from the results alone."""

    trials: int
    tiers: tuple[int, ...]
    conditions: tuple[Condition, ...]
    table2_craft: Condition | None
    table2_baseline: Condition | None
    by_tier: dict[tuple[int, Condition], Cell]
    by_condition: dict[Condition, Cell]
    by_config: dict[tuple[str, Condition], Cell]
    configs: tuple[tuple[str, int, float], ...]
    failures: dict[Condition, dict[FailureCategory, int]]
    seeds: tuple[int, ...]
    perturbed: bool
    looks: tuple[str, ...]
    """How the trials looked at the cable (``image``, ``truth``), each once."""
    mean_fixtures_shifted: float
    friction_scale_range: tuple[float, float] | None
    real_time_factor: float | None
    trial_wall_s: float
    cpu_s: float
    versions: tuple[tuple[str, str | None, int], ...]


def _cell(rs: Sequence[TrialResult]) -> Cell:
    completion = Stat.of([r.completion_ratio for r in rs], (0.0, 1.0))
    assert completion is not None  # a cell is made only for trials that exist
    done = [r for r in rs if r.complete]
    return Cell(
        trials=len(rs),
        configs=len({(r.spec.board, r.spec.route) for r in rs}),
        completion=completion,
        complete=len(done),
        time_s=Stat.of([r.execution_time_s for r in done], (0.0, math.inf)),
    )


def _order(c: Condition) -> tuple[int, int]:
    return (0 if c[0] == "craft" else 1, 0 if c[1] == "craft" else 1)


def summarize(results: Iterable[TrialResult]) -> Summary:
    """The summary of a sweep's results (a trial recorded twice counts once)."""
    unique: dict[str, TrialResult] = {}
    for r in results:
        unique.setdefault(r.key, r)
    rs = [unique[k] for k in sorted(unique)]
    conditions = tuple(sorted({(r.spec.planner, r.spec.gripper) for r in rs}, key=_order))
    tiers = tuple(sorted({r.spec.tier for r in rs}))
    craft = CRAFT if CRAFT in conditions else next((c for c in conditions if c[0] == "craft"), None)
    base = (
        MOTORCYCLE
        if MOTORCYCLE in conditions
        else next((c for c in conditions if c[0] == "baseline"), None)
    )

    def group(pred: Any) -> list[TrialResult]:
        return [r for r in rs if pred(r)]

    by_tier = {
        (t, c): _cell(sel)
        for t in tiers
        for c in conditions
        if (
            sel := group(
                lambda r, t=t, c=c: r.spec.tier == t and (r.spec.planner, r.spec.gripper) == c
            )
        )
    }
    by_condition = {
        c: _cell(group(lambda r, c=c: (r.spec.planner, r.spec.gripper) == c)) for c in conditions
    }
    configs = tuple(
        sorted(
            {(r.spec.board, r.spec.tier, r.spec.score) for r in rs},
            key=lambda x: (x[1], x[2], x[0]),
        )
    )
    by_config = {
        (b, c): _cell(sel)
        for b, _, _ in configs
        for c in conditions
        if (
            sel := group(
                lambda r, b=b, c=c: r.spec.board == b and (r.spec.planner, r.spec.gripper) == c
            )
        )
    }
    failures = {
        c: dict(
            Counter(
                r.failure_category
                for r in rs
                if (r.spec.planner, r.spec.gripper) == c and r.failure_category is not None
            )
        )
        for c in conditions
    }
    timed = [r for r in rs if r.execution_wall_time_s > 0]
    perturbed = any(r.spec.perturb for r in rs)
    scales = [r.perturbation.gripper_friction_scale for r in rs if r.spec.perturb]
    versions = Counter((r.version, r.commit) for r in rs)
    return Summary(
        trials=len(rs),
        tiers=tiers,
        conditions=conditions,
        table2_craft=craft,
        table2_baseline=base,
        by_tier=by_tier,
        by_condition=by_condition,
        by_config=by_config,
        configs=configs,
        failures=failures,
        seeds=tuple(sorted({r.spec.seed for r in rs})),
        perturbed=perturbed,
        looks=tuple(sorted({r.spec.look for r in rs})),
        mean_fixtures_shifted=(
            statistics.fmean(len(r.perturbation.fixture_shifts) for r in rs) if rs else 0.0
        ),
        friction_scale_range=(min(scales), max(scales)) if scales else None,
        real_time_factor=(
            statistics.median(r.execution_time_s / r.execution_wall_time_s for r in timed)
            if timed
            else None
        ),
        trial_wall_s=sum(r.wall_time_s for r in rs),
        cpu_s=sum(r.cpu_time_s for r in rs),
        versions=tuple(sorted(((v, c, n) for (v, c), n in versions.items()), key=str)),
    )


def condition_name(c: Condition) -> str:
    return f"{PLANNER_NAMES[c[0]]} + {GRIPPER_NAMES[c[1]]}"


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.1f} %"


def _time_cell(cell: Cell | None) -> str:
    if cell is None:
        return "—"
    if cell.time_s is None:
        return "n/a"
    return cell.time_s.sec()


def _looks_sentence(looks: Sequence[str]) -> str:
    # The reader must know whether perception was in the loop: a truth look hides its failures.
    if list(looks) == ["image"]:
        return (
            "Perception is in the loop: every grasp taken from the cable comes from a traced "
            "overhead render of the simulated scene (`--look image`)."
        )
    if list(looks) == ["truth"]:
        return (
            "Perception is perfect in these runs: the planner reads the simulator's own cable "
            "(`--look truth`, a diagnostic)."
        )
    return "The trials mix traced overhead renders and the simulator's own cable (`--look image` and `truth`)."


def report_markdown(s: Summary, *, plots: Sequence[str] = (), plots_note: str | None = None) -> str:
    """``report.md``: the summary as tables, the paper's numbers beside ours."""
    out: list[str] = ["# Simulated benchmark (Table II, Table III, failure categories)", ""]
    seeds = ", ".join(map(str, s.seeds))
    n_conf = len(s.configs)
    out.append(
        f"{s.trials} trials on {n_conf} configuration{'s' if n_conf != 1 else ''} "
        f"(tiers {', '.join(map(str, s.tiers))}), seed {seeds}. "
        + (
            "Each trial draws its own cable lay, shifts each fixture by up to one hole where the "
            f"board allows ({s.mean_fixtures_shifted:.1f} fixtures moved per trial on average) and "
            f"scales the gripper's jaw friction by a factor in "
            f"[{FRICTION_SCALE_RANGE[0]:g}, {FRICTION_SCALE_RANGE[1]:g}]"
            + (
                f" (drawn: {s.friction_scale_range[0]:.2f}–{s.friction_scale_range[1]:.2f})"
                if s.friction_scale_range
                else ""
            )
            + "."
            if s.perturbed
            else "Trials differ only in the cable's initial lay (no fixture or friction perturbation)."
        )
    )
    out += [
        "",
        "Completion: fixtures routed up to the first failure over the fixtures after F0 (the "
        "paper's protocol), mean over trials with a 95 % confidence interval (Student's t) in "
        "brackets. Time: simulated robot execution time of the trials that routed every fixture "
        "(n/a: none did), mean [95 % CI]. " + _looks_sentence(s.looks) + " The paper's numbers "
        "are from a physical YuMi.",
        "",
    ]
    out += _table2(s)
    out += _table3(s)
    out += _failures(s)
    out += _per_config(s)
    out += ["## Run", ""]
    if s.real_time_factor is not None:
        out.append(
            f"- Simulation speed: median real-time factor {s.real_time_factor:.2f} (simulated "
            "over wall-clock seconds of the execution)."
        )
    out.append(
        f"- Trial time: {s.trial_wall_s / 60:.1f} min of wall-clock time summed over trials "
        f"(scene, planning and execution), {s.cpu_s / 60:.1f} CPU-min in the executions."
    )
    for v, c, n in s.versions:
        out.append(f"- Code: craft_ui {v or '?'}, commit {c or 'unknown'} ({n} trials).")
    out.append("")
    if plots:
        out += ["## Plots", ""]
        out += [f"![{Path(p).stem.replace('_', ' ')}]({p})" for p in plots]
        out.append("")
    if plots_note:
        out += [plots_note, ""]
    return "\n".join(out)


def table2_rows(s: Summary) -> list[tuple[str, str, Condition]]:
    """Table II's methods as (label, the paper's planner key, the condition that stands
    for it), those the sweep ran."""
    rows: list[tuple[str, str, Condition]] = []
    if s.table2_craft:
        rows.append(("CRAFT", "craft", s.table2_craft))
    if s.table2_baseline:
        rows.append(("baseline", "baseline", s.table2_baseline))
    return rows


def _table2(s: Summary) -> list[str]:
    out = ["## Table II: completion and execution time per tier", ""]
    rows = table2_rows(s)
    if not rows:
        return [*out, "(no trials)", ""]
    tiers = s.tiers
    head = "| metric | method | " + " | ".join(f"tier {t}" for t in tiers) + " |"
    out += [head, "|---|---|" + "---|" * len(tiers)]
    for label, paper_key, c in rows:
        cells = [s.by_tier.get((t, c)) for t in tiers]
        out.append(
            f"| completion | {label}, simulated | "
            + " | ".join(x.completion.pct() if x else "—" for x in cells)
            + " |"
        )
        out.append(
            f"| completion | {label}, paper | "
            + " | ".join(_pct(PAPER_TABLE2[paper_key][t][0]) for t in tiers)
            + " |"
        )
    for label, paper_key, c in rows:
        cells = [s.by_tier.get((t, c)) for t in tiers]
        out.append(
            f"| time [s] | {label}, simulated | " + " | ".join(_time_cell(x) for x in cells) + " |"
        )
        paper = [PAPER_TABLE2[paper_key][t][1] for t in tiers]
        out.append(
            f"| time [s] | {label}, paper | "
            + " | ".join("n/a" if p is None else f"{p:.0f}" for p in paper)
            + " |"
        )
    for label, _, c in rows:
        cells = [s.by_tier.get((t, c)) for t in tiers]
        out.append(
            f"| routed every fixture | {label}, simulated | "
            + " | ".join(f"{x.complete}/{x.trials}" if x else "—" for x in cells)
            + " |"
        )
    out.append("")
    notes = [f"{label}: {condition_name(c)}" for label, _, c in rows]
    if s.table2_baseline and s.table2_baseline != MOTORCYCLE:
        notes.append(
            "no caging-gripper baseline trials in this sweep, so the baseline row is not the paper's pairing"
        )
    craft = s.by_condition.get(s.table2_craft) if s.table2_craft else None
    if craft:
        notes.append(
            f"CRAFT routed every fixture in {craft.complete}/{craft.trials} trials "
            f"(paper: {PAPER_FULL_ROUTES[0]}/{PAPER_FULL_ROUTES[1]})"
        )
    out += ["; ".join(notes) + ".", ""]
    return out


def _table3(s: Summary) -> list[str]:
    out = [
        "## Table III: planner × gripper",
        "",
        "| planner | gripper | trials | completion, simulated | completion, paper | time [s] |",
        "|---|---|---|---|---|---|",
    ]
    for c in s.conditions:
        cell = s.by_condition[c]
        out.append(
            f"| {PLANNER_NAMES[c[0]]} | {GRIPPER_NAMES[c[1]]} | {cell.trials} | "
            f"{cell.completion.pct()} | {_pct(PAPER_TABLE3.get(c))} | {_time_cell(cell)} |"
        )
    out += [
        "",
        "The paper's Table III ran six configurations on which MOTORCYCLE 1.0 had failed (torque "
        "limit); ours pools every configuration of the sweep.",
        "",
    ]
    return out


def _failures(s: Summary) -> list[str]:
    out = ["## Failure categories (the paper's Fig. 8)", ""]
    head = "| category | " + " | ".join(f"{c[0]} + {c[1]}" for c in s.conditions) + " |"
    out += [head, "|---|" + "---|" * len(s.conditions)]
    out.append(
        "| routed every fixture | "
        + " | ".join(str(s.by_condition[c].complete) for c in s.conditions)
        + " |"
    )
    for cat in FailureCategory:
        out.append(
            f"| {cat.label} | "
            + " | ".join(str(s.failures[c].get(cat, 0)) for c in s.conditions)
            + " |"
        )
    out += [
        "",
        "Categories are the bench's reading of each failure's text (`failure_category` in "
        "results.jsonl, beside the text in `failure_reason`). The paper names three CRAFT "
        "failure modes: "
        + "; ".join(f"{text} ({cat.label})" for cat, text in PAPER_FIG8.items())
        + ".",
        "",
    ]
    return out


def _per_config(s: Summary) -> list[str]:
    out = ["## Per configuration", ""]
    head = "| board | tier | S | " + " | ".join(f"{c[0]} + {c[1]}" for c in s.conditions) + " |"
    out += [head, "|---|---|---|" + "---|" * len(s.conditions)]
    for b, t, score in s.configs:
        cells = [s.by_config.get((b, c)) for c in s.conditions]
        out.append(
            f"| {b} | {t} | {score:.3f} | "
            + " | ".join(
                f"{100 * x.completion.mean:.0f} % ({x.complete}/{x.trials})" if x else "—"
                for x in cells
            )
            + " |"
        )
    out += ["", "Cells: mean completion (trials that routed every fixture / trials).", ""]
    return out


def write_report(out: Path, results: Sequence[TrialResult]) -> tuple[Path, list[Path]]:
    """Write ``out/report.md`` and, when matplotlib is installed, its PNG plots.

    Returns:
        (report path, plot paths).
    """
    from craft_ui.bench import plots

    s = summarize(results)
    pngs: list[Path] = []
    note = None
    if plots.available():
        pngs = plots.draw_all(s, out)
    else:
        note = (
            "Plots left out: matplotlib is not installed (`pip install 'craft_ui[plots]'`, then "
            f"`craft-ui bench report {out}`)."
        )
    md = report_markdown(s, plots=[p.name for p in pngs], plots_note=note)
    path = out / REPORT
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text(md, encoding="utf-8")
    tmp.replace(path)
    return path, pngs
