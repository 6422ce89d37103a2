"""Calibration without clicks against the truth: ``python -m craft_ui.bench.grid_eval``.

Renders the static boards with a cable (allowed onto the table as in the simulator, so
every board fits one) and their fixtures, tilted 0–30°, under a lighting
gradient and noise (and a grey plate on every other image), finds the hole grid
(:func:`craft_ui.annotate.grid.detect_grid`) and prints, per image, the fit's reprojection
error and its board-frame error at every hole of the board: the true pixel of each hole
mapped back through the fitted homography, against the hole's position, mm (mean and
worst; ``--holes`` prints every hole's).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Sequence

import numpy as np

from craft_ui.annotate import RenderOptions, render_overhead
from craft_ui.annotate.grid import detect_grid
from craft_ui.annotate.render import SIM_LAY_MARGINS_M
from craft_ui.board import Board, Camera, load_board, static_board_names
from craft_ui.errors import CraftError


def board_error_mm(board: Board, H_pixel_from_board: np.ndarray, truth: Camera) -> np.ndarray:
    """(nx·ny,) board-frame error of a fitted homography at every hole, mm."""
    xy = board.grid.holes_xy()
    uv = truth.pixel_from_board(xy)
    hom = np.c_[uv, np.ones(len(uv))] @ np.linalg.inv(H_pixel_from_board).T
    return 1000.0 * np.linalg.norm(hom[:, :2] / hom[:, 2:3] - xy, axis=1)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m craft_ui.bench.grid_eval", description=(__doc__ or "").split("\n\n")[0]
    )
    p.add_argument("--images", type=int, default=8)
    p.add_argument("--board", action="append", default=[], help="board (default: static boards)")
    p.add_argument("--holes", action="store_true", help="print the error at every hole")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    try:
        boards = [load_board(n).with_(camera=None) for n in (args.board or static_board_names())]
    except CraftError as err:
        sys.stderr.write(f"grid_eval: error: {err}\n")
        return 2
    rows = []
    for k in range(args.images):
        board = boards[k % len(boards)]
        opt = RenderOptions(
            seed=k,
            tilt_deg=(0.0, 10.0, 20.0, 30.0)[k % 4],
            lighting=0.5,
            noise=4.0,
            plate_rgb=(0.6, 0.62, 0.66) if k % 2 else None,
        )
        r = None
        for seed in (k, k + 100, k + 200):  # a crowded board may not fit every lay
            try:
                r = render_overhead(
                    board, dataclasses.replace(opt, seed=seed), lay_margins_m=SIM_LAY_MARGINS_M
                )
                break
            except CraftError as err:
                sys.stderr.write(f"skipping {board.name} seed {seed}: {err}\n")
        if r is None:
            continue
        t0 = time.perf_counter()
        try:
            fit = detect_grid(r.image_rgb, board)
        except CraftError as err:
            rows.append(
                {"board": board.name, "seed": k, "tilt_deg": opt.tilt_deg, "error": str(err)}
            )
            continue
        dt = time.perf_counter() - t0
        err_mm = board_error_mm(board, fit.H_pixel_from_board, r.truth.camera)
        row = {
            "board": board.name,
            "seed": r.truth.seed,
            "tilt_deg": opt.tilt_deg,
            "holes": board.grid.nx * board.grid.ny,
            "matched": len(fit.holes),
            "reprojection_error_px": fit.reprojection_error_px,
            "board_error_mean_mm": float(err_mm.mean()),
            "board_error_max_mm": float(err_mm.max()),
            "time_s": dt,
        }
        if args.holes:
            g = board.grid
            ij = np.rint(g.holes_xy() / g.pitch_m).astype(int) + 1
            row["per_hole_mm"] = {
                f"{i},{j}": round(float(e), 4) for (i, j), e in zip(ij, err_mm, strict=True)
            }
        rows.append(row)
    if args.json:
        print(json.dumps(rows))
        return 0
    print("hole-grid calibration on renders (fixtures, a cable, lighting 0.5, noise 4):")
    for row in rows:
        if "error" in row:
            print(
                f"  {row['board']:>13s} seed {row['seed']} tilt {row['tilt_deg']:2.0f}°: FAILED {row['error']}"
            )
            continue
        print(
            f"  {row['board']:>13s} seed {row['seed']} tilt {row['tilt_deg']:2.0f}°: "
            f"{row['matched']:4d}/{row['holes']} holes matched, reprojection "
            f"{row['reprojection_error_px']:.3f} px RMS; board-frame error at every hole "
            f"mean {row['board_error_mean_mm']:.3f} mm, worst {row['board_error_max_mm']:.3f} mm "
            f"({row['time_s']:.1f} s)"
        )
        if args.holes:
            for hole, e in row["per_hole_mm"].items():
                print(f"    hole ({hole}): {e:.3f} mm")
    ok = [r for r in rows if "error" not in r]
    if ok:
        print(
            f"all: {len(ok)}/{len(rows)} fitted; worst board-frame error at any hole "
            f"{max(r['board_error_max_mm'] for r in ok):.3f} mm"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
