"""``craft-ui render`` and ``craft-ui trace``: the command-line layer of the perception code."""

from __future__ import annotations

import argparse
import logging
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from craft_ui.annotate.errors import ImageError, RenderError
from craft_ui.annotate.render import (
    SIM_LAY_MARGINS_M,
    Rendering,
    RenderOptions,
    check_output_path,
    render_overhead,
    write_rendering,
)
from craft_ui.annotate.segment import check_image, load_image
from craft_ui.annotate.trace import camera_for_image, trace_cable
from craft_ui.board import Board, load_board

log = logging.getLogger("craft_ui.annotate")

PrintJson = Callable[[Any], None]


SimulatorRenderer = Callable[[Board, RenderOptions], Rendering]
"""Renders a board as the simulator sees it (``--engine mujoco``)."""


def run_render(
    args: argparse.Namespace,
    print_json: PrintJson,
    simulator: SimulatorRenderer | None = None,
) -> int:
    """Render a synthetic overhead image of BOARD to ``args.output`` (+ its truth JSON).

    ``simulator`` renders ``--engine mujoco``; the caller that composes the command line
    supplies it, since the perception layer depends on the board alone."""
    board = load_board(args.board)
    options = RenderOptions(
        seed=args.seed,
        width_px=args.width,
        height_px=args.height,
        tilt_deg=args.tilt_deg,
        lighting=args.lighting,
        noise=args.noise,
        blur_px=args.blur,
        distractor=args.distractor,
    )
    check_output_path(args.output)
    engine = "mujoco" if args.engine == "mujoco" else "opencv"
    if engine == "mujoco":
        if simulator is None:
            raise RenderError("the mujoco engine is not available here; use --engine opencv")
        rendering = simulator(board, options)
    else:
        rendering = render_overhead(board, options, lay_margins_m=SIM_LAY_MARGINS_M)
    image_path, truth_path = write_rendering(rendering, Path(args.output))
    truth = rendering.truth
    if args.distractor and truth.distractor_board_m is None:
        log.warning(
            "no free spot for the distractor on board '%s'; rendered without it", board.name
        )
    out = {
        "image": str(image_path),
        "truth": str(truth_path),
        "engine": engine,
        "board": board.name,
        "seed": options.seed,
        "image_size_px": list(truth.image_size_px),
        "camera": "simulator"
        if engine == "mujoco"
        else ("board" if board.camera is not None else "default"),
        "H_pixel_from_board": [list(r) for r in truth.camera.H_pixel_from_board],
        "distractor": truth.distractor_board_m is not None,
    }
    if args.json:
        print_json(out)
        return 0
    w, h = truth.image_size_px
    print(
        f"wrote {image_path} ({w}×{h}, seed {options.seed}, {out['camera']} camera) and {truth_path}"
    )
    return 0


def run_trace(args: argparse.Namespace, print_json: PrintJson) -> int:
    """Trace the cable from F0 in BOARD's overhead image (or ``--image``)."""
    board = load_board(args.board)
    image_path = Path(args.image) if args.image else board.image_path()
    if image_path is None:
        raise ImageError(f"board '{board.name}' has no overhead image; give one with --image PNG")
    image = load_image(image_path)
    camera = camera_for_image(board, image_path)
    check_image(image, camera.image_size_px, origin=f"image {str(image_path)!r}")
    result = trace_cable(image, board, camera)
    if args.json:
        print_json(result.to_json())
        return 0
    print(
        f"board {board.name}   image {image_path}   status {result.status}   traced "
        f"{result.length_m:.3f} m of {result.expected_length_m:.3f} m"
    )
    if result.lost_at_m is not None:
        print(f"  lost at {result.lost_at_m:.3f} m along the cable")
    for s in result.ambiguous_at_m:
        print(f"  ambiguous junction at {s:.3f} m")
    if result.gaps_bridged:
        print(f"  {result.gaps_bridged} gap(s) in the cable bridged (occlusion or dropout)")
    for name, g in (("G_F (follow)", result.grasp_follow), ("G_L (lead)", result.grasp_lead)):
        if g is None:
            print(f"  {name}: beyond the traced cable")
        else:
            print(
                f"  {name}: x={g.xy_board_m[0]:+.4f} m y={g.xy_board_m[1]:+.4f} m "
                f"jaw yaw={math.degrees(g.jaw_yaw_rad):+.1f}° at {g.arc_m or 0.0:.3f} m"
            )
    return 0
