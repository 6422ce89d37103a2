"""``craft-ui sim``: plan a route on the simulated board and execute it through the one
runner, the paper's protocol (:func:`craft_ui.robot.sim.harness.simulate`). Prints the
DESIGN.md JSON with ``--json`` (:meth:`~craft_ui.robot.runner.RunResult.to_json`).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

from craft_ui.board import load_board
from craft_ui.errors import CraftError
from craft_ui.planner.params import PlannerParams
from craft_ui.robot.sim.backend import SimBackend
from craft_ui.robot.sim.harness import LookMode, VideoWriter, simulate
from craft_ui.robot.sim.render import render_overhead

log = logging.getLogger("craft_ui.sim")


@dataclasses.dataclass(frozen=True)
class SimOptions:
    """What ``craft-ui sim`` was asked for.

    Attributes:
        board: board.json path, folder or static board name; None for the default board.
        route: route text or name; None for the board's default route.
        planner: ``craft`` or ``baseline``.
        params: the planner's parameters.
        seed: seed of the cable's initial lay.
        gripper: ``craft`` or ``caging``.
        video: where to write the run as a video (.mp4/.gif) or an image folder, or None.
        overhead: where to write an overhead render of the final state (PNG), or None.
        json: print the DESIGN.md JSON instead of the text summary.
        look: ``image`` (traced overhead images, the default) or ``truth`` (the
            simulator's cable, a diagnostic); see :mod:`craft_ui.robot.sim.harness`.
        tracer: what traces the image looks, a name of :func:`craft_ui.annotate.make_tracer`
            (``classical`` if None); only with ``look="image"``.
    """

    board: str | None = None
    route: str | None = None
    planner: str = "craft"
    params: PlannerParams = dataclasses.field(default_factory=PlannerParams)
    seed: int = 0
    gripper: str = "craft"
    video: str | None = None
    overhead: str | None = None
    json: bool = False
    look: LookMode = "image"
    tracer: str | None = None


def run_sim(options: SimOptions, print_json: Callable[[Any], None]) -> int:
    """``craft-ui sim``: see the module docstring."""
    import imageio.v3 as iio

    board = load_board(options.board)
    if options.tracer is not None and options.look != "image":
        raise CraftError("--tracer chooses what traces the image looks: not with --look truth")
    tracer = None
    if options.tracer is not None:
        from craft_ui.annotate.tracers import make_tracer

        tracer = make_tracer(options.tracer).trace
    video = VideoWriter(Path(options.video)) if options.video else None

    def after(backend: SimBackend) -> None:
        if options.overhead:
            rgb, _ = render_overhead(backend, 1280, 960)
            try:
                iio.imwrite(options.overhead, rgb)
            except OSError as err:
                raise CraftError(f"cannot write {options.overhead!r}: {err}") from None

    run = simulate(
        board,
        options.route,
        planner=options.planner,
        params=options.params,
        seed=options.seed,
        gripper=options.gripper,
        frame_sink=video,
        after=after,
        look=options.look,
        tracer=tracer,
    )
    if video is not None:
        out = video.write()
        log.info("video: %s (%d frames)", out, len(video.frames))
    if options.json:
        print_json(run.to_json(steps=False))
        return 0
    marks = " ".join("?" if ok is None else ("✓" if ok else "✗") for ok in run.routed)
    print(
        f"board {board.name}   planner {options.planner}   gripper {options.gripper}   "
        f"seed {options.seed}   look {options.look}"
        + (f" (tracer {options.tracer})" if options.tracer else "")
    )
    print(f"routed: {marks}")
    ratio = "?" if run.completion_ratio is None else f"{run.completion_ratio:.2f}"
    print(
        f"completion ratio {ratio}   execution {run.execution_time_s:.1f} s (sim)   "
        f"wall {run.wall_time_s:.1f} s (CPU {run.cpu_time_s:.1f} s)   "
        f"real-time factor {run.execution_time_s / max(run.wall_time_s, 1e-9):.2f}"
    )
    if run.failure:
        print(f"failure ({run.failure_category}): {run.failure}")
    return 0
