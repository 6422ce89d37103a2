"""``craft-ui render``, ``craft-ui trace`` and ``craft-ui calibrate``: the command-line layer
of the perception code."""

from __future__ import annotations

import dataclasses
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
from craft_ui.annotate.trace import camera_for_image
from craft_ui.annotate.tracers import make_tracer
from craft_ui.board import Board, load_board, save_board

log = logging.getLogger("craft_ui.annotate")

PrintJson = Callable[[Any], None]


SimulatorRenderer = Callable[[Board, RenderOptions], Rendering]
"""Renders a board as the simulator sees it (``--engine mujoco``)."""


@dataclasses.dataclass(frozen=True)
class RenderCommandOptions:
    """What ``craft-ui render`` was asked for.

    Attributes:
        output: the image to write (its truth JSON goes beside it).
        board: board.json path, folder or static board name; None for the default board.
        render: what to render (seed, size, camera tilt, lighting, noise, blur, distractor).
        engine: ``mujoco`` (the simulator's renderer), ``opencv`` or ``auto`` (opencv).
        json: print the JSON summary instead of the text line.
    """

    output: str
    board: str | None = None
    render: RenderOptions = dataclasses.field(default_factory=RenderOptions)
    engine: str = "auto"
    json: bool = False


@dataclasses.dataclass(frozen=True)
class TraceCommandOptions:
    """What ``craft-ui trace`` was asked for.

    Attributes:
        board: board.json path, folder or static board name; None for the default board.
        image: the image to trace; None: the board's overhead image.
        tracer: a name of :func:`craft_ui.annotate.tracers.make_tracer`.
        json: print the trace's JSON instead of the text summary.
    """

    board: str | None = None
    image: str | None = None
    tracer: str = "auto"
    json: bool = False


@dataclasses.dataclass(frozen=True)
class CalibrateCommandOptions:
    """What ``craft-ui calibrate`` was asked for.

    Attributes:
        image: the photo of the board from the camera.
        board: board.json path, folder or static board name; None for the default board.
        output: where to write the board file with the fitted camera; None: print only.
        json: print the fit's JSON instead of the text summary.
    """

    image: str
    board: str | None = None
    output: str | None = None
    json: bool = False


def run_render(
    options: RenderCommandOptions,
    print_json: PrintJson,
    simulator: SimulatorRenderer | None = None,
) -> int:
    """Render a synthetic overhead image of BOARD to ``options.output`` (+ its truth JSON).

    ``simulator`` renders ``--engine mujoco``; the caller that composes the command line
    supplies it, since the perception layer depends on the board alone."""
    board = load_board(options.board)
    render = options.render
    check_output_path(options.output)
    engine = "mujoco" if options.engine == "mujoco" else "opencv"
    if engine == "mujoco":
        if simulator is None:
            raise RenderError("the mujoco engine is not available here; use --engine opencv")
        rendering = simulator(board, render)
    else:
        rendering = render_overhead(board, render, lay_margins_m=SIM_LAY_MARGINS_M)
    image_path, truth_path = write_rendering(rendering, Path(options.output))
    truth = rendering.truth
    if render.distractor and truth.distractor_board_m is None:
        log.warning(
            "no free spot for the distractor on board '%s'; rendered without it", board.name
        )
    out = {
        "image": str(image_path),
        "truth": str(truth_path),
        "engine": engine,
        "board": board.name,
        "seed": render.seed,
        "image_size_px": list(truth.image_size_px),
        "camera": "simulator"
        if engine == "mujoco"
        else ("board" if board.camera is not None else "default"),
        "H_pixel_from_board": [list(r) for r in truth.camera.H_pixel_from_board],
        "distractor": truth.distractor_board_m is not None,
    }
    if options.json:
        print_json(out)
        return 0
    w, h = truth.image_size_px
    print(
        f"wrote {image_path} ({w}×{h}, seed {render.seed}, {out['camera']} camera) and {truth_path}"
    )
    return 0


def run_trace(options: TraceCommandOptions, print_json: PrintJson) -> int:
    """Trace the cable from F0 in BOARD's overhead image (or ``--image``)."""
    board = load_board(options.board)
    image_path = Path(options.image) if options.image else board.image_path()
    if image_path is None:
        raise ImageError(f"board '{board.name}' has no overhead image; give one with --image PNG")
    image = load_image(image_path)
    camera = camera_for_image(board, image_path)
    check_image(image, camera.image_size_px, origin=f"image {str(image_path)!r}")
    tracer = make_tracer(options.tracer)
    result = tracer.trace(image, board, camera)
    if options.json:
        print_json(result.to_json())
        return 0
    print(
        f"board {board.name}   image {image_path}   tracer {tracer.name}   status {result.status}   traced "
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


def run_calibrate(options: CalibrateCommandOptions, print_json: PrintJson) -> int:
    """Find BOARD's hole grid in ``options.image``, fit the camera, print it (or write the
    board file with it to ``options.output``)."""
    from craft_ui.annotate.grid import detect_grid

    board = load_board(options.board)
    out_path = Path(options.output) if options.output else None
    if out_path is not None and not out_path.parent.is_dir():
        raise ImageError(f"output folder {str(out_path.parent)!r} does not exist; create it first")
    image = load_image(options.image)
    fit = detect_grid(image, board)
    if out_path is not None:
        save_board(board.with_(camera=fit.camera()), out_path)
    if options.json:
        out = fit.to_json()
        if out_path is not None:
            out["board_file"] = str(out_path)
        print_json(out)
        return 0
    w, h = fit.image_size_px
    print(
        f"board {board.name}   image {options.image} ({w}×{h})   {len(fit.holes)} holes matched "
        f"of {fit.blobs} blobs   reprojection error {fit.reprojection_error_px:.3f} px RMS, "
        f"{fit.calibration.max_px:.3f} px worst"
    )
    print("H_pixel_from_board:")
    for row in fit.H_pixel_from_board:
        print("  " + "  ".join(f"{v:+.6e}" for v in row))
    if out_path is not None:
        print(f"wrote {out_path} with the camera")
    return 0
