"""``craft-ui bench``: the simulated Table II (completion ratio and execution time per tier,
CRAFT vs the baseline) and Table III (planner × gripper ablation).

Configurations are the ``static_boards/`` boards whose default route falls in each requested
tier (eq. 8), the first ``--configs`` of them per tier, or with ``--random`` that many boards
per tier drawn by :func:`craft_ui.bench.boards.random_board` (seeds 0, 1, …; boards that are
not in the repository, as the paper samples its configurations); each is run ``--trials``
times with cable-lay seeds 0, 1, …. Every (board, seed, planner, gripper) run is one process task, so
``--jobs`` spreads them over cores. Results go to ``--out`` as ``runs.csv``, ``runs.json``
and ``tables.md``; the tables are printed too, with the real-time factor and physics
steps per second.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import logging
import statistics
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from craft_ui.board import Board
from craft_ui.errors import CraftError, ParamError

log = logging.getLogger("craft_ui.bench")

PLANNERS = ("craft", "baseline")
GRIPPERS = ("craft", "caging")


@dataclasses.dataclass(frozen=True)
class BenchRun:
    """One simulated run of the benchmark."""

    board: str
    tier: int
    score: float
    seed: int
    planner: str
    gripper: str
    completion_ratio: float
    execution_time_s: float
    wall_time_s: float
    sim_time_s: float
    physics_steps: int
    failure: str | None
    cpu_time_s: float = 0.0

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else 0.0

    @property
    def steps_per_s(self) -> float:
        return self.physics_steps / self.wall_time_s if self.wall_time_s > 0 else 0.0

    @property
    def cpu_real_time_factor(self) -> float:
        """Simulated seconds per CPU second (the figure a dedicated core would give)."""
        return self.sim_time_s / self.cpu_time_s if self.cpu_time_s > 0 else 0.0


def _split(text: str, valid: Sequence[str], what: str) -> list[str]:
    items = [t.strip() for t in text.split(",") if t.strip()]
    for t in items:
        if t not in valid:
            raise ParamError(f"--{what}: {t!r} is not valid; valid options: {', '.join(valid)}")
    if not items:
        raise ParamError(f"--{what}: give at least one of {', '.join(valid)}")
    return items


def _tiers(text: str) -> list[int]:
    out: list[int] = []
    for t in text.split(","):
        t = t.strip()
        if not t:
            continue
        if t not in ("1", "2", "3", "4"):
            raise ParamError(f"--tiers: {t!r} is not a tier; valid: 1, 2, 3, 4 (e.g. --tiers 1,2)")
        out.append(int(t))
    if not out:
        raise ParamError("--tiers: give at least one tier, e.g. --tiers 1,2,3,4")
    return sorted(set(out))


def select_boards(tiers: Sequence[int], configs: int) -> list[tuple[str, int, float]]:
    """(board name, tier, score) of the first ``configs`` static boards in each tier."""
    from craft_ui.board import load_board, static_board_names
    from craft_ui.planner import difficulty

    by_tier: dict[int, list[tuple[str, int, float]]] = {t: [] for t in tiers}
    for name in static_board_names():
        board = load_board(name)
        if "default" not in board.routes:
            continue
        d = difficulty(board, board.route())
        if d.tier in by_tier and len(by_tier[d.tier]) < configs:
            by_tier[d.tier].append((name, d.tier, d.score))
    return [b for t in tiers for b in by_tier[t]]


RANDOM_PREFIX = "random_t"
"""Names of drawn boards: ``random_t{tier}_s{seed}`` (what :func:`random_board` names them)."""


def random_boards(tiers: Sequence[int], configs: int) -> list[tuple[str, int, float]]:
    """(board name, tier, score) of ``configs`` drawn boards per tier."""
    from craft_ui.bench.boards import random_board
    from craft_ui.planner import difficulty

    out: list[tuple[str, int, float]] = []
    for t in tiers:
        for k in range(configs):
            board = random_board(t, k)
            out.append((board.name, t, difficulty(board, board.route()).score))
    return out


def _board_of(name: str) -> Board:
    from craft_ui.bench.boards import random_board
    from craft_ui.board import load_board

    if name.startswith(RANDOM_PREFIX):
        tier, seed = name[len(RANDOM_PREFIX) :].split("_s")
        return random_board(int(tier), int(seed))
    return load_board(name)


def _run_one(task: tuple[str, int, float, int, str, str]) -> BenchRun:
    from craft_ui.robot.sim.harness import simulate_route

    name, tier, score, seed, planner, gripper = task
    board = _board_of(name)
    try:
        run = simulate_route(board, None, planner=planner, seed=seed, gripper=gripper)
    except CraftError as err:
        return BenchRun(name, tier, score, seed, planner, gripper, 0.0, 0.0, 0.0, 0.0, 0, str(err))
    return BenchRun(
        name,
        tier,
        score,
        seed,
        planner,
        gripper,
        run.completion_ratio,
        run.execution_time_s,
        run.wall_time_s,
        run.sim_time_s,
        run.physics_steps,
        run.failure,
        run.cpu_time_s,
    )


def _mean(xs: Sequence[float]) -> float:
    return statistics.fmean(xs) if xs else float("nan")


def tables_markdown(runs: Sequence[BenchRun], tiers: Sequence[int]) -> str:
    """Table II (per tier, per planner; CRAFT gripper) and Table III (planner × gripper)."""
    lines = ["## Table II (simulated): completion ratio and execution time per tier", ""]
    planners = sorted({r.planner for r in runs}, key=PLANNERS.index)
    grippers = sorted({r.gripper for r in runs}, key=GRIPPERS.index)
    g0 = "craft" if "craft" in grippers else grippers[0]
    header = "| tier | configs × trials |" + "".join(
        f" {p}: completion | {p}: time [s] |" for p in planners
    )
    lines += [header, "|---|---|" + "---|---|" * len(planners)]
    for t in tiers:
        row = [r for r in runs if r.tier == t and r.gripper == g0]
        if not row:
            continue
        n = len({(r.board, r.seed) for r in row})
        cells = f"| {t} | {n} |"
        for p in planners:
            rs = [r for r in row if r.planner == p]
            cells += f" {_mean([r.completion_ratio for r in rs]):.2f} | {_mean([r.execution_time_s for r in rs]):.1f} |"
        lines.append(cells)
    lines += ["", f"(gripper: {g0})", "", "## Table III (simulated): planner × gripper", ""]
    lines += ["| planner | gripper | runs | completion | time [s] |", "|---|---|---|---|---|"]
    for p in planners:
        for g in grippers:
            rs = [r for r in runs if r.planner == p and r.gripper == g]
            if rs:
                lines.append(
                    f"| {p} | {g} | {len(rs)} | {_mean([r.completion_ratio for r in rs]):.2f} | "
                    f"{_mean([r.execution_time_s for r in rs]):.1f} |"
                )
    ok = [r for r in runs if r.wall_time_s > 0]
    if ok:
        rtf = statistics.median(r.real_time_factor for r in ok)
        cpu_rtf = statistics.median(r.cpu_real_time_factor for r in ok)
        sps = statistics.median(r.steps_per_s for r in ok)
        slow = max(ok, key=lambda r: r.wall_time_s)
        lines += [
            "",
            f"Speed (median over {len(ok)} runs): real-time factor {rtf:.2f} by wall clock, "
            f"{cpu_rtf:.2f} per CPU second; {sps:.0f} physics steps/s by wall clock. "
            f"Slowest run: {slow.board} {slow.planner}/{slow.gripper}, {slow.wall_time_s:.1f} s wall, "
            f"{slow.cpu_time_s:.1f} s CPU.",
        ]
    fails = [r for r in runs if r.failure]
    if fails:
        lines += ["", "Failures:", ""]
        for r in fails:
            lines.append(f"- {r.board} seed {r.seed} {r.planner}/{r.gripper}: {r.failure}")
    return "\n".join(lines) + "\n"


def run_bench(args: argparse.Namespace, print_json: Callable[[Any], None]) -> int:
    """``craft-ui bench``: see the module docstring."""
    tiers = _tiers(args.tiers)
    planners = _split(args.planner, PLANNERS, "planner")
    grippers = _split(args.gripper, GRIPPERS, "gripper")
    if args.configs < 1 or args.trials < 1 or args.jobs < 1:
        raise ParamError("--configs, --trials and --jobs must be at least 1")
    random_k = getattr(args, "random", 0) or 0
    if random_k < 0:
        raise ParamError("--random must be at least 1 (or left out for the static boards)")
    boards = random_boards(tiers, random_k) if random_k else select_boards(tiers, args.configs)
    if not boards:
        raise ParamError(f"no static board has a default route in tiers {args.tiers}")
    tasks = [
        (name, tier, score, seed, planner, gripper)
        for name, tier, score in boards
        for seed in range(args.trials)
        for planner in planners
        for gripper in grippers
    ]
    log.info("bench: %d runs on %d boards with %d jobs", len(tasks), len(boards), args.jobs)
    if args.jobs == 1:
        runs = [_run_one(t) for t in tasks]
    else:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            runs = list(pool.map(_run_one, tasks))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = [
        dataclasses.asdict(r)
        | {
            "real_time_factor": r.real_time_factor,
            "cpu_real_time_factor": r.cpu_real_time_factor,
            "steps_per_s": r.steps_per_s,
        }
        for r in runs
    ]
    with (out / "runs.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (out / "runs.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    md = tables_markdown(runs, tiers)
    (out / "tables.md").write_text(md, encoding="utf-8")
    if args.json:
        print_json({"runs": rows, "tables_md": md})
    else:
        print(md, end="")
        print(f"results: {out / 'runs.csv'}, {out / 'tables.md'}")
    return 0
