"""The report's PNG plots (matplotlib, the optional extra ``plots``): completion per tier for
both planners with 95 % confidence intervals, execution time per tier, failure categories;
the paper's physical numbers are drawn beside ours as hollow markers."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

from craft_ui.bench.report import (
    PAPER_TABLE2,
    Cell,
    Condition,
    Stat,
    Summary,
    condition_name,
    table2_rows,
)
from craft_ui.robot.failure import FailureCategory

COLOURS = {"craft": "#1f6fb4", "baseline": "#e07b1a"}
"""One colour per planner; the caging gripper is drawn hatched."""

PAPER_EDGE = {"craft": "#0b2f52", "baseline": "#8a4100"}
"""The paper's numbers: white diamonds edged in a dark shade of the planner's colour."""

DPI = 130


def _bar_style(c: Condition) -> dict[str, Any]:
    """How a condition's bars look in every chart: its planner's colour, hatched for the
    caging gripper."""
    return {
        "color": COLOURS[c[0]],
        "hatch": "//" if c[1] == "caging" else None,
        "edgecolor": "white" if c[1] == "craft" else "#333333",
    }


def available() -> bool:
    return importlib.util.find_spec("matplotlib") is not None


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    plt.rcParams.update(
        {
            "font.size": 10,
            "axes.spines.top": False,
            "axes.spines.right": False,
            "axes.grid": True,
            "axes.grid.axis": "y",
            "grid.alpha": 0.3,
            "svg.hashsalt": "craft_ui",
        }
    )
    return plt


def _err(stat: Stat | None, scale: float) -> tuple[float, float]:
    if stat is None or stat.lo is None or stat.hi is None:
        return (0.0, 0.0)
    return ((stat.mean - stat.lo) * scale, (stat.hi - stat.mean) * scale)


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    # No timestamp in the file: the same results draw the same bytes.
    # "tight": the canvas grows to hold the legends drawn below the axes.
    fig.savefig(path, dpi=DPI, metadata={"Software": None}, bbox_inches="tight", pad_inches=0.15)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def _per_tier(s: Summary, path: Path, what: str) -> Path:
    plt = _pyplot()
    rows = table2_rows(s)
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    width = 0.8 / max(len(rows), 1)
    xs = list(range(len(s.tiers)))
    paper_drawn = False
    for k, (label, paper_key, c) in enumerate(rows):
        off = (k - (len(rows) - 1) / 2) * width
        cells: list[Cell | None] = [s.by_tier.get((t, c)) for t in s.tiers]
        stats = [(x.completion if what == "completion" else x.time_s) if x else None for x in cells]
        scale = 100.0 if what == "completion" else 1.0
        heights = [st.mean * scale if st else 0.0 for st in stats]
        errs = [_err(st, scale) for st in stats]
        bx = [x + off for x in xs]
        ax.bar(
            bx,
            heights,
            width * 0.9,
            **_bar_style(c),
            label=f"{label}, simulated ({c[0]} + {c[1]} gripper)",
        )
        # Error bars only where there is an interval (two trials or more).
        with_ci = [k for k, st in enumerate(stats) if st is not None and st.lo is not None]
        if with_ci:
            ax.errorbar(
                [bx[k] for k in with_ci],
                [heights[k] for k in with_ci],
                yerr=[[errs[k][0] for k in with_ci], [errs[k][1] for k in with_ci]],
                fmt="none",
                ecolor="#222222",
                elinewidth=1.2,
                capsize=4,
                zorder=4,
            )
        for x, st, cell in zip(xs, stats, cells, strict=True):
            if cell is not None and st is None:  # no complete trial to time
                ax.annotate(
                    "n/a",
                    (x + off, 0),
                    xytext=(0, 2),
                    textcoords="offset points",
                    ha="center",
                    va="bottom",
                    fontsize=7,
                    color="#333333",
                )
        paper = [PAPER_TABLE2[paper_key][t][0 if what == "completion" else 1] for t in s.tiers]
        px = [x + off for x, p in zip(xs, paper, strict=True) if p is not None]
        py = [p * scale for p in paper if p is not None]
        if px:
            ax.scatter(
                px,
                py,
                marker="D",
                s=42,
                facecolors="white",
                edgecolors=PAPER_EDGE[c[0]],
                linewidths=1.6,
                zorder=6,
                label=f"{label}, paper (physical)",
            )
            paper_drawn = True
    # How many trials each bar stands for, under its tier (clear of bars and markers).
    counts: list[str] = []
    for t in s.tiers:
        cells = [s.by_tier.get((t, c)) for _, _, c in rows]
        if what == "completion":
            counts.append("n = " + ", ".join(str(x.trials) if x else "0" for x in cells))
        else:
            counts.append(", ".join(f"{x.complete}/{x.trials}" if x else "0/0" for x in cells))
    ax.set_xticks(xs, [f"tier {t}\n{n}" for t, n in zip(s.tiers, counts, strict=True)])
    names = ", ".join(label for label, _, _ in rows)
    ax.set_xlabel(
        f"trials per bar ({names})"
        if what == "completion"
        else f"complete / trials per bar ({names})",
        fontsize=8,
        color="#444444",
    )
    if what == "completion":
        ax.set_ylim(0, 112)
        ax.set_yticks(range(0, 101, 20))
        ax.set_ylabel("completion ratio [%]")
        ax.set_title("Completion per tier (mean, 95 % CI)")
    else:
        ax.set_ylabel("execution time [s]")
        ax.set_title("Execution time per tier, complete trials (mean, 95 % CI)")
        ax.set_ylim(bottom=0)
    if rows or paper_drawn:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize=8, frameon=False)
    return _save(fig, path)


def _failures(s: Summary, path: Path) -> Path:
    plt = _pyplot()
    cats = list(FailureCategory)
    fig, ax = plt.subplots(figsize=(7.0, 5.0))
    n = max(len(s.conditions), 1)
    height = 0.8 / n
    ys = list(range(len(cats)))
    most = 1
    for k, c in enumerate(s.conditions):
        off = (k - (n - 1) / 2) * height
        counts = [s.failures[c].get(cat, 0) for cat in cats]
        most = max(most, *counts)
        by = [y + off for y in ys]
        for y, count in zip(by, counts, strict=True):
            if count:
                ax.annotate(
                    str(count),
                    (count, y),
                    xytext=(3, 0),
                    textcoords="offset points",
                    va="center",
                    fontsize=7,
                )
        ax.barh(
            by,
            counts,
            height * 0.9,
            **_bar_style(c),
            alpha=1.0 if c[1] == "craft" else 0.75,
            label=f"{condition_name(c)} ({s.by_condition[c].complete} of "
            f"{s.by_condition[c].trials} complete)",
        )
    ax.set_yticks(ys, [cat.label for cat in cats])
    ax.set_xlim(0, most * 1.12)
    ax.invert_yaxis()
    ax.grid(True, axis="x", alpha=0.3)
    ax.grid(False, axis="y")
    ax.set_xlabel("failed trials")
    ax.set_title("Why trials stopped (the paper's Fig. 8 categories)")
    ax.xaxis.get_major_locator().set_params(integer=True)
    if s.conditions:
        ax.legend(
            loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=1, fontsize=8, frameon=False
        )
    return _save(fig, path)


def draw_all(s: Summary, out: Path) -> list[Path]:
    """Draw the three plots into ``out``; returns their paths."""
    return [
        _per_tier(s, out / "completion_per_tier.png", "completion"),
        _per_tier(s, out / "time_per_tier.png", "time"),
        _failures(s, out / "failure_categories.png"),
    ]
