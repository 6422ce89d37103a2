"""Perception accuracy and speed: ``python -m craft_ui.bench.perception``.

Renders synthetic overhead images of the ready-made boards with varied cable lays (seeds)
and conditions (camera tilt, lighting gradient, noise, blur, a distractor), traces each one
and compares against the renderer's ground truth:

- coverage: the fraction of the true cable length in view that the trace follows (a true
  point counts when the trace passes within ``--tol-mm`` of it);
- initial grasp error: distance between each traced grasp (G_F, G_L at their arc lengths
  along the trace) and the true grasp at the same arc length along the true cable, mm;
- follower grasp (BFS + RANSAC) error: distance from the chosen grasp to the true
  centreline, and its yaw error, for P̃_l points placed a few mm beside the cable;
- time: median wall time of one trace (and of one follower-grasp selection) per image.

Figures are printed as medians/means over all images; render time is not counted.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from craft_ui.annotate import (
    RenderOptions,
    image_grasp_selector,
    render_overhead,
    trace_cable,
    write_rendering,
)
from craft_ui.annotate.render import Rendering
from craft_ui.annotate.shapes import grown_footprint_m
from craft_ui.annotate.trace import TraceResult, grasp_arcs_m, grasp_at
from craft_ui.bench.sim_render import render_with_simulator
from craft_ui.board import Board, load_board, static_board_names
from craft_ui.errors import CraftError
from craft_ui.geometry import arc_lengths, point_at_arc, resample, unit

Array = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class ImageScore:
    """The scores of one rendered image."""

    board: str
    options: RenderOptions
    status: str
    coverage: float
    grasp_errors_mm: tuple[float, ...]
    follower_errors_mm: tuple[float, ...]
    follower_yaw_errors_deg: tuple[float, ...]
    trace_s: float
    trace_cpu_s: float
    select_s: float
    lay_through_f0: bool


def conditions(index: int) -> dict[str, float | bool]:
    """The imaging conditions of image ``index``: a deterministic mix in which every value
    of each factor meets every other factor's values across 48 images."""
    return {
        "tilt_deg": (0.0, 10.0, 20.0, 30.0)[index % 4],
        "lighting": (0.0, 0.35, 0.7)[index % 3],
        "noise": (0.0, 4.0, 8.0)[(index // 4) % 3],
        "blur_px": (0.0, 0.8, 1.5)[(index // 12) % 3],
        "distractor": (index // 2) % 2 == 1,
    }


def _distance_to_polyline(pts: Array, poly: Array) -> Array:
    """Distance from each point to a dense polyline (its vertices, 1 mm apart)."""
    dense = resample(poly, 0.001)
    out = np.empty(len(pts))
    for i in range(0, len(pts), 256):
        chunk = pts[i : i + 256]
        out[i : i + 256] = np.min(
            np.linalg.norm(chunk[:, None, :] - dense[None, :, :], axis=2), axis=1
        )
    return out


def _yaw_error_deg(a: float, b: float) -> float:
    d = (a - b) % math.pi
    return math.degrees(min(d, math.pi - d))


def lay_through_f0(board: Board, line: Array) -> bool:
    """Whether the cable, past its first 4 cm, runs through F0's housing: the lay generator
    keeps the cable off every fixture but F0, so a lay can loop back under the connector,
    which no real cable does (and which hides that stretch from the camera)."""
    s = arc_lengths(line)
    poly = grown_footprint_m(board, 0, board.cable.radius_m).astype(np.float32).reshape(-1, 1, 2)
    return any(
        cv2.pointPolygonTest(poly, (float(p[0]), float(p[1])), False) >= 0 for p in line[s > 0.04]
    )


def score_trace(
    board: Board, rendering: Rendering, result: TraceResult | None, tol_m: float
) -> tuple[float, tuple[float, ...]]:
    """(coverage, grasp errors in mm) of a trace against the rendering's truth; a missing
    trace (None) covers nothing and misses every grasp."""
    truth = rendering.truth
    line = truth.centreline_board_m
    samples = resample(line, 0.002)
    # Only the cable the camera sees can be traced (the simulator's camera frames the hole
    # pattern, and a lay may wander past it); the OpenCV engine's camera sees it all.
    w, h = truth.image_size_px
    uv = truth.camera.pixel_from_board(samples)
    in_view = np.all((uv >= 2.0) & (uv <= np.array([w - 3.0, h - 3.0])), axis=1)
    traced = result is not None and len(result.points_board_m) >= 2
    # The grasps sit at the planner's arc lengths along the traced cable; the truth is
    # taken at the same arc along the true cable.
    s_f, s_l = grasp_arcs_m(board, result.points_board_m if result is not None and traced else line)
    got_f, got_l = (None, None) if result is None else (result.grasp_follow, result.grasp_lead)
    errors: list[float] = []
    for s, got in ((s_f, got_f), (s_l, got_l)):
        want = grasp_at(line, s, 0.006)
        if want is None:
            continue
        errors.append(
            math.inf
            if got is None
            else 1000.0
            * math.hypot(
                got.xy_board_m[0] - want.xy_board_m[0], got.xy_board_m[1] - want.xy_board_m[1]
            )
        )
    if result is None or not traced:
        return 0.0, tuple(errors)
    covered = _distance_to_polyline(samples[in_view], result.points_board_m) <= tol_m
    return (float(np.mean(covered)) if len(covered) else 0.0), tuple(errors)


def score_image(
    board: Board,
    options: RenderOptions,
    tol_m: float,
    save_dir: Path | None,
    engine: str = "opencv",
    repeat: int = 3,
) -> ImageScore:
    rendering = (
        render_with_simulator(board, options)
        if engine == "mujoco"
        else render_overhead(board, options)
    )
    truth = rendering.truth
    cam = truth.camera
    # The fastest of a few repeats: the machine is shared, and a repeat that lost the CPU to
    # another process says nothing about the tracer.
    t0, c0 = time.perf_counter(), time.process_time()
    result = trace_cable(rendering.image_rgb, board, cam)
    trace_s, trace_cpu_s = time.perf_counter() - t0, time.process_time() - c0
    for _ in range(repeat - 1):
        t0, c0 = time.perf_counter(), time.process_time()
        trace_cable(rendering.image_rgb, board, cam)
        trace_s = min(trace_s, time.perf_counter() - t0)
        trace_cpu_s = min(trace_cpu_s, time.process_time() - c0)

    true_line = truth.centreline_board_m
    w, h = truth.image_size_px
    coverage, errors = score_trace(board, rendering, result, tol_m)

    select = image_grasp_selector(rendering.image_rgb, cam, board=board)
    rng = np.random.default_rng(options.seed)
    total = float(arc_lengths(true_line)[-1])
    f_err, f_yaw, sel_times = [], [], []
    queries = 0
    for _ in range(50):
        if queries == 3:
            break
        s = float(rng.uniform(0.1, total - 0.1))
        p, t = point_at_arc(true_line, s)
        u, v = cam.pixel_from_board(p)
        if not (30.0 <= u <= w - 30.0 and 30.0 <= v <= h - 30.0):
            continue
        queries += 1
        n = np.array([-t[1], t[0]]) * float(rng.choice([-1.0, 1.0]))
        p_l = p + n * float(rng.uniform(0.004, 0.012))
        t1 = time.perf_counter()
        g = select(p_l)
        sel_times.append(time.perf_counter() - t1)
        xy = np.array(g.xy_board_m)
        f_err.append(1000.0 * float(_distance_to_polyline(xy[None, :], true_line)[0]))
        # The true tangent where the grasp landed.
        d = np.linalg.norm(resample(true_line, 0.001) - xy, axis=1)
        dense = resample(true_line, 0.001)
        k = int(np.argmin(d))
        tan = unit(dense[min(k + 3, len(dense) - 1)] - dense[max(k - 3, 0)])
        f_yaw.append(_yaw_error_deg(g.jaw_yaw_rad, math.atan2(tan[1], tan[0]) + math.pi / 2.0))

    if save_dir is not None and (coverage < 0.98 or result.status != "complete"):
        save_dir.mkdir(parents=True, exist_ok=True)
        write_rendering(rendering, save_dir / f"{board.name}_seed{options.seed}.png")
    return ImageScore(
        board=board.name,
        options=options,
        status=result.status,
        coverage=coverage,
        grasp_errors_mm=tuple(errors),
        follower_errors_mm=tuple(f_err),
        follower_yaw_errors_deg=tuple(f_yaw),
        trace_s=trace_s,
        trace_cpu_s=trace_cpu_s,
        select_s=statistics.median(sel_times),
        lay_through_f0=lay_through_f0(board, true_line),
    )


def run(
    n_images: int,
    boards: Sequence[Board],
    width: int,
    height: int,
    tol_m: float,
    save_dir: Path | None,
    engine: str = "opencv",
    repeat: int = 3,
) -> list[ImageScore]:
    scores = []
    usable = list(boards)
    failures: dict[str, int] = {}
    i = 0
    while len(scores) < n_images and usable:
        board = usable[i % len(usable)]
        cond = conditions(i)
        if engine == "mujoco":
            cond.update(
                tilt_deg=0.0, distractor=False
            )  # the simulator's camera looks straight down
        opt = RenderOptions(seed=i, width_px=width, height_px=height, **cond)  # type: ignore[arg-type]
        try:
            scores.append(
                score_image(board.with_(camera=None), opt, tol_m, save_dir, engine, repeat)
            )
        except CraftError as err:
            # Typically the board is too crowded for a random lay of its cable with this seed;
            # a board that fails three seeds in a row is dropped.
            sys.stderr.write(f"skipping {board.name} seed {i}: {err}\n")
            failures[board.name] = failures.get(board.name, 0) + 1
            if failures[board.name] >= 3:
                usable.remove(board)
                sys.stderr.write(f"dropping board {board.name}: no lay fits it\n")
        else:
            failures[board.name] = 0
        i += 1
    return scores


@dataclasses.dataclass(frozen=True)
class Summary:
    """The benchmark's figures (fractions 0–1, millimetres, degrees, milliseconds)."""

    images: int
    coverage_mean: float
    coverage_min: float
    grasp_error_mean_mm: float
    grasp_error_max_mm: float
    follower_error_mean_mm: float
    follower_error_max_mm: float
    follower_yaw_error_mean_deg: float
    follower_yaw_error_max_deg: float
    trace_ms_median: float
    trace_cpu_ms_median: float
    select_ms_median: float
    status: dict[str, int]
    lays_through_f0: int
    coverage_mean_valid_lays: float
    coverage_min_valid_lays: float

    def to_json(self) -> dict[str, object]:
        return dataclasses.asdict(self)


def summary(scores: Sequence[ImageScore]) -> Summary:
    """Aggregate the per-image scores."""
    grasp = [e for s in scores for e in s.grasp_errors_mm]
    follow = [e for s in scores for e in s.follower_errors_mm]
    yaw = [e for s in scores for e in s.follower_yaw_errors_deg]
    statuses: dict[str, int] = {}
    for s in scores:
        statuses[s.status] = statuses.get(s.status, 0) + 1
    valid = [s.coverage for s in scores if not s.lay_through_f0]
    return Summary(
        images=len(scores),
        coverage_mean=statistics.fmean(s.coverage for s in scores),
        coverage_min=min(s.coverage for s in scores),
        grasp_error_mean_mm=statistics.fmean(grasp) if grasp else math.nan,
        grasp_error_max_mm=max(grasp) if grasp else math.nan,
        follower_error_mean_mm=statistics.fmean(follow),
        follower_error_max_mm=max(follow),
        follower_yaw_error_mean_deg=statistics.fmean(yaw),
        follower_yaw_error_max_deg=max(yaw),
        trace_ms_median=1000.0 * statistics.median(s.trace_s for s in scores),
        trace_cpu_ms_median=1000.0 * statistics.median(s.trace_cpu_s for s in scores),
        select_ms_median=1000.0 * statistics.median(s.select_s for s in scores),
        status=statuses,
        lays_through_f0=sum(s.lay_through_f0 for s in scores),
        coverage_mean_valid_lays=statistics.fmean(valid) if valid else math.nan,
        coverage_min_valid_lays=min(valid) if valid else math.nan,
    )


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m craft_ui.bench.perception", description=(__doc__ or "").split("\n\n")[0]
    )
    p.add_argument(
        "--images", type=int, default=60, help="number of rendered images (≥ 50 for the report)"
    )
    p.add_argument(
        "--board",
        action="append",
        default=[],
        help="board name or path (repeatable; default: all static boards)",
    )
    p.add_argument("--width", type=int, default=1280)
    p.add_argument("--height", type=int, default=720)
    p.add_argument("--tol-mm", type=float, default=3.0, help="coverage tolerance, mm")
    p.add_argument(
        "--save-failures",
        default=None,
        metavar="DIR",
        help="write images traced below 98 %% coverage here",
    )
    p.add_argument(
        "--engine",
        choices=("opencv", "mujoco"),
        default="opencv",
        help="renderer of the test images (mujoco: the simulator's scene, straight down)",
    )
    p.add_argument(
        "--repeat", type=int, default=3, help="trace each image this many times; the fastest counts"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--verbose", action="store_true", help="one line per image on stderr")
    args = p.parse_args(argv)
    names = args.board or static_board_names()
    boards = [load_board(n) for n in names]
    scores = run(
        args.images,
        boards,
        args.width,
        args.height,
        args.tol_mm / 1000.0,
        Path(args.save_failures) if args.save_failures else None,
        args.engine,
        args.repeat,
    )
    if args.verbose:
        for s in scores:
            o = s.options
            sys.stderr.write(
                f"{s.board:>14s} seed {o.seed:3d} tilt {o.tilt_deg:4.0f} light {o.lighting:.2f} noise {o.noise:4.1f} "
                f"blur {o.blur_px:.1f} distr {int(o.distractor)}: {s.status:9s} cov {100 * s.coverage:6.2f}% "
                f"{'(lay through F0) ' if s.lay_through_f0 else ''}"
                f"grasp {' '.join(f'{e:.2f}' for e in s.grasp_errors_mm)} mm  follow "
                f"{' '.join(f'{e:.2f}' for e in s.follower_errors_mm)} mm  {1000 * s.trace_s:.0f} ms\n"
            )
    summ = summary(scores)
    if args.json:
        print(json.dumps(summ.to_json()))
        return 0
    print(
        f"perception benchmark: {summ.images} images {args.width}×{args.height}, boards: {', '.join(names)}"
    )
    print(
        f"  coverage of the cable length   mean {100 * summ.coverage_mean:.2f} %   worst {100 * summ.coverage_min:.2f} %   (target ≥ 98 %)"
    )
    print(
        f"  initial grasp error (G_F, G_L) mean {summ.grasp_error_mean_mm:.2f} mm   worst {summ.grasp_error_max_mm:.2f} mm   (targets ≤ 2 / ≤ 5 mm)"
    )
    print(
        f"  follower grasp (BFS + RANSAC)  mean {summ.follower_error_mean_mm:.2f} mm   worst {summ.follower_error_max_mm:.2f} mm;  "
        f"yaw mean {summ.follower_yaw_error_mean_deg:.1f}°  worst {summ.follower_yaw_error_max_deg:.1f}°"
    )
    print(
        f"  time per image (fastest of {args.repeat}): trace median {summ.trace_ms_median:.1f} ms wall, {summ.trace_cpu_ms_median:.1f} ms CPU "
        f"(target ≤ 50 ms); follower grasp {summ.select_ms_median:.2f} ms per query"
    )
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    print(
        f"  (load average during the run: {load:.1f} on {os.cpu_count()} cores; wall times grow with it)"
    )
    print(f"  status: {summ.status}")
    print(
        f"  lays that run back through F0's housing (a lay-generator defect; that stretch is hidden): "
        f"{summ.lays_through_f0}; coverage without them mean {100 * summ.coverage_mean_valid_lays:.2f} %, "
        f"worst {100 * summ.coverage_min_valid_lays:.2f} %"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
