"""Learned against classical tracer: ``python -m craft_ui.bench.tracer_eval``.

Renders held-out overhead images (lay seeds from 0 up; the learned tracer's training
images use seeds from ``TRAIN_SEED_BASE``) of the static boards under named conditions,
traces each with both tracers and prints, per condition and tracer:

- traced: the fraction of images whose trace is "complete";
- coverage: the mean fraction of the true cable length the trace follows (within
  ``--tol-mm``; an image with no trace counts 0), as in :mod:`craft_ui.bench.perception`;
- grasp error: mean and worst distance of G_F and G_L from the true grasps at the same arc
  lengths, mm (a grasp the trace does not reach counts as infinite);
- time: median over the images of the fastest of ``--repeat`` traces of each 1280×720
  image, wall and CPU (all threads) ms.

Conditions: dark (the default cable), grey (cable ≈ 135/255 on a ≈ 205/255 plate), white,
colour (saturated), distractors (a loose piece of the same cable, a screwdriver and two
objects), shadows (a cast shadow and a lighting gradient), noise (σ 10 and a blur),
near_touch (the dark cable with its tail folded back alongside itself, 1–4 mm apart:
:func:`~craft_ui.annotate.learned.data.near_touching_lay`), taut (the dark cable in straight
stretches with rounded corners, as one pulled taut between fixtures lies:
:func:`~craft_ui.annotate.learned.data.taut_lay`).

Image k of a condition is of board k mod (number of boards), so with ``--images`` a
multiple of 8 every static board has as many; its lay is the first seed from
``--first-seed`` + k up whose
cable lies wholly on the plate (the tracer looks at the plate only; a long cable that
fits the board only by spilling onto the table is skipped), the same lay under every
condition. The camera tilt cycles through 0, 10, 20, 30° over the images, shifted by
one per condition so that no board always has the same tilt.
"""

from __future__ import annotations

import argparse
import colorsys
import dataclasses
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from craft_ui.annotate import RenderOptions, render_overhead
from craft_ui.annotate.learned.data import (
    TRAIN_SEED_BASE,
    near_touching_lay,
    plate_lay,
    taut_lay,
)
from craft_ui.annotate.render import Rendering
from craft_ui.annotate.trace import TraceResult
from craft_ui.annotate.tracers import Tracer, make_tracer
from craft_ui.bench.perception import score_trace
from craft_ui.board import Board, load_board, static_board_names
from craft_ui.errors import CraftError

GREY_CABLE = (135 / 255, 135 / 255, 138 / 255)
GREY_PLATE = (205 / 255, 205 / 255, 208 / 255)
WHITE_CABLE = (0.95, 0.95, 0.94)


def _colour(seed: int) -> tuple[float, float, float]:
    hue = (0.0, 0.6, 0.33, 0.12, 0.8)[seed % 5]  # red, blue, green, orange, purple
    return colorsys.hsv_to_rgb(hue, 0.8, 0.75)


CONDITIONS: dict[str, Callable[[int], dict[str, object]]] = {
    "dark": lambda s: {},
    "grey": lambda s: {"cable_rgb": GREY_CABLE, "plate_rgb": GREY_PLATE},
    "white": lambda s: {"cable_rgb": WHITE_CABLE},
    "colour": lambda s: {"cable_rgb": _colour(s)},
    "distractors": lambda s: {"loose_cables": 1, "distractor": True, "objects": 2},
    "shadows": lambda s: {"shadow": 0.5, "lighting": 0.5},
    "noise": lambda s: {"noise": 10.0, "blur_px": 1.0},
    "near_touch": lambda s: {},
    "taut": lambda s: {},
}


@dataclasses.dataclass(frozen=True)
class Score:
    """One image traced by one tracer."""

    condition: str
    tracer: str
    board: str
    seed: int
    status: str
    coverage: float
    grasp_errors_mm: tuple[float, ...]
    trace_s: float
    trace_cpu_s: float


def _trace(
    tracer: Tracer, rendering: Rendering, board: Board, repeat: int
) -> tuple[TraceResult | None, float, float]:
    """The trace (None where the tracer found no cable), and the fastest wall and CPU
    times of ``repeat`` runs (the machine may be shared; a slow repeat lost the CPU)."""
    best, best_cpu = math.inf, math.inf
    result: TraceResult | None = None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            result = tracer.trace(rendering.image_rgb, board, rendering.truth.camera)
        except CraftError:
            result = None
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return result, best, best_cpu


LAYS: dict[str, Callable[[Board, int], tuple[npt.NDArray[np.float64], int]]] = {
    "near_touch": lambda board, seed: (near_touching_lay(board, seed), seed),
    "taut": lambda board, seed: (taut_lay(board, seed), seed),
}
"""Conditions whose cable is not the plain random lay: (lay, seed) of (board, image seed)."""

TILTS_DEG = (0.0, 10.0, 20.0, 30.0)


def run(
    conditions: Sequence[str],
    n_images: int,
    boards: Sequence[Board],
    tracers: Sequence[Tracer],
    tol_m: float,
    repeat: int,
    verbose: bool = False,
    first_seed: int = 0,
) -> list[Score]:
    scores: list[Score] = []
    lays: dict[tuple[str, str, int], tuple[npt.NDArray[np.float64], int] | None] = {}
    for ci, cond in enumerate(conditions):
        for k in range(n_images):
            board = boards[k % len(boards)].with_(camera=None)
            lay_of = LAYS.get(cond, plate_lay)
            key = (cond if cond in LAYS else "", board.name, k)
            if key not in lays:
                try:
                    lays[key] = lay_of(board, first_seed + k)
                except CraftError as err:
                    sys.stderr.write(f"tracer_eval: {cond} {board.name} image {k}: {err}\n")
                    lays[key] = None
            found = lays[key]
            if found is None:
                continue
            lay, seed = found
            extra = CONDITIONS[cond](seed)
            tilt = TILTS_DEG[(k + ci) % len(TILTS_DEG)]
            opt = RenderOptions(seed=seed, tilt_deg=tilt, **extra)  # type: ignore[arg-type]
            try:
                rendering = render_overhead(board, opt, centreline_board_m=lay)
            except CraftError as err:
                sys.stderr.write(f"tracer_eval: {cond} {board.name} image {k}: {err}\n")
                continue
            for tracer in tracers:
                result, dt, dt_cpu = _trace(tracer, rendering, board, repeat)
                cov, errs = score_trace(board, rendering, result, tol_m)
                s = Score(
                    cond,
                    tracer.name,
                    board.name,
                    opt.seed,
                    result.status if result is not None else "no trace",
                    cov,
                    errs,
                    dt,
                    dt_cpu,
                )
                scores.append(s)
                if verbose:
                    sys.stderr.write(
                        f"{cond:>11s} {tracer.name:>9s} {board.name:>13s} seed {opt.seed:3d} "
                        f"tilt {opt.tilt_deg:2.0f}: {s.status:9s} cov {100 * cov:6.2f}% grasp "
                        f"{' '.join(f'{e:.2f}' for e in errs)} mm {1000 * dt:.0f} ms\n"
                    )
    return scores


@dataclasses.dataclass(frozen=True)
class Row:
    """The figures of one condition and tracer."""

    condition: str
    tracer: str
    images: int
    traced: float
    coverage_mean: float
    coverage_min: float
    grasp_error_mean_mm: float
    grasp_error_max_mm: float
    time_ms_median: float
    cpu_ms_median: float


def rows(scores: Sequence[Score]) -> list[Row]:
    out = []
    keys = list(dict.fromkeys((s.condition, s.tracer) for s in scores))
    for cond, tr in keys:
        ss = [s for s in scores if s.condition == cond and s.tracer == tr]
        errs = [e for s in ss for e in s.grasp_errors_mm]
        out.append(
            Row(
                condition=cond,
                tracer=tr,
                images=len(ss),
                traced=sum(s.status == "complete" for s in ss) / len(ss),
                coverage_mean=statistics.fmean(s.coverage for s in ss),
                coverage_min=min(s.coverage for s in ss),
                grasp_error_mean_mm=statistics.fmean(errs) if errs else math.nan,
                grasp_error_max_mm=max(errs) if errs else math.nan,
                time_ms_median=1000.0 * statistics.median(s.trace_s for s in ss),
                cpu_ms_median=1000.0 * statistics.median(s.trace_cpu_s for s in ss),
            )
        )
    return out


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m craft_ui.bench.tracer_eval", description=(__doc__ or "").split("\n\n")[0]
    )
    p.add_argument("--images", type=int, default=8, help="images per condition")
    p.add_argument(
        "--first-seed",
        type=int,
        default=0,
        help="image k's lay seed from this + k (below the training seeds, 1000000)",
    )
    p.add_argument(
        "--condition",
        action="append",
        default=[],
        choices=sorted(CONDITIONS),
        help="condition (repeatable; default: all)",
    )
    p.add_argument("--board", action="append", default=[], help="board (default: static boards)")
    p.add_argument("--tracer", action="append", default=[], choices=("learned", "classical"))
    p.add_argument("--weights", default=None, help="learned weights file (default: shipped)")
    p.add_argument("--tol-mm", type=float, default=3.0, help="coverage tolerance, mm")
    p.add_argument("--repeat", type=int, default=2, help="fastest of this many traces counts")
    p.add_argument("--json", action="store_true")
    p.add_argument("--verbose", action="store_true", help="one line per image on stderr")
    args = p.parse_args(argv)
    if not 0 <= args.first_seed < TRAIN_SEED_BASE - 1000:
        sys.stderr.write(
            f"tracer_eval: error: --first-seed must be in [0, {TRAIN_SEED_BASE - 1000}) "
            f"(the training images' seeds start at {TRAIN_SEED_BASE})\n"
        )
        return 2
    try:
        boards = [load_board(n) for n in (args.board or static_board_names())]
        names = args.tracer or ["learned", "classical"]
        tracers = [make_tracer(n, weights=args.weights if n == "learned" else None) for n in names]
    except CraftError as err:
        sys.stderr.write(f"tracer_eval: error: {err}\n")
        return 2
    conds = args.condition or list(CONDITIONS)
    scores = run(
        conds,
        args.images,
        boards,
        tracers,
        args.tol_mm / 1000.0,
        args.repeat,
        args.verbose,
        args.first_seed,
    )
    table = rows(scores)
    if args.json:
        print(json.dumps([dataclasses.asdict(r) for r in table]))
        return 0
    print(
        f"tracer evaluation: {args.images} held-out 1280×720 images per condition "
        f"(image k: board k mod {len(boards)}, lay seed from {args.first_seed} + k, tilt 0–30°), "
        "boards: "
        f"{', '.join(b.name for b in boards)}"
    )
    print(
        f"{'condition':>11s} {'tracer':>9s} {'traced':>7s} {'coverage':>9s} {'(worst)':>8s} "
        f"{'grasp mean':>11s} {'worst':>8s} {'wall':>8s} {'CPU':>8s}"
    )
    for r in table:
        print(
            f"{r.condition:>11s} {r.tracer:>9s} {100 * r.traced:6.0f}% {100 * r.coverage_mean:8.2f}% "
            f"{100 * r.coverage_min:7.1f}% {r.grasp_error_mean_mm:8.2f} mm {r.grasp_error_max_mm:5.1f} mm "
            f"{r.time_ms_median:5.0f} ms {r.cpu_ms_median:5.0f} ms"
        )
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    print(
        f"targets: coverage ≥ 98 %, grasp ≤ 2 mm mean / ≤ 5 mm worst, ≤ 100 ms per image; "
        f"load average {load:.1f} on {os.cpu_count()} cores (times grow with it)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
