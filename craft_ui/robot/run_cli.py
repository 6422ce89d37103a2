"""``craft-ui run``: plan a route and execute it through the supervisor on the sim or the real robot.

The one runner (:func:`craft_ui.robot.runner.run_route`): connect, look at the cable where
the backend can (the simulator's looks, the same as ``craft-ui sim``'s with the same
``--seed`` and ``--look``; the real robot's overhead camera), plan, move to the ready pose,
preflight, run, and print the result (``--json``: the object ``craft-ui sim --json`` prints
plus ``steps_done`` and ``steps_total``). Bad input and controller faults exit 2 with one
line; Ctrl+C stops the robot and exits 130.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from craft_ui.board import Board, load_board
from craft_ui.errors import CraftError
from craft_ui.planner.params import PlannerParams
from craft_ui.robot.backend import Backend, BackendError
from craft_ui.robot.runner import Perception, Runner, RunResult, camera_perception, run_route

if TYPE_CHECKING:
    from craft_ui.robot.looks import Tracer
    from craft_ui.robot.sim.harness import LookMode

log = logging.getLogger("craft_ui.run")

EXIT_FAULT = 2


class RunCliError(CraftError):
    """Bad input to ``craft-ui run`` or a controller that cannot run it (one line)."""


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """What ``craft-ui run`` was asked for (:func:`add_run_arguments` has each flag's help).

    Attributes:
        backend: ``sim`` or ``real``.
        board: board.json path, folder or static board name; None for the default board.
        route: route text or name; None for the board's default route.
        planner: ``craft`` or ``baseline``.
        params: the planner's parameters.
        controller: the YuMi controller's RWS address, ``HOST[:PORT]`` (real backend).
        egm_ports: the local UDP ports ROB_L and ROB_R send to, ``LEFT,RIGHT`` (real backend).
        egm_watchdog_ms: no EGM packet for this long is a controller fault (real backend).
        camera: the overhead camera, a device index or URL or a folder of images (real
            backend); None: none.
        seed: seed of the cable's lay (sim backend).
        look: how the simulator looks at the cable, ``image`` or ``truth`` (sim backend;
            None: image).
        tracer: what traces the overhead images, a name of
            :func:`craft_ui.annotate.make_tracer`; None: classical.
        timeout_s: stop the run after this long.
        speed_scale: every step's speed and the real robot's joint speeds scaled by this.
        steps: run only the plan's first this many steps; None: all.
        json: print the result's JSON instead of the text summary.
    """

    backend: str
    board: str | None = None
    route: str | None = None
    planner: str = "craft"
    params: PlannerParams = dataclasses.field(default_factory=PlannerParams)
    controller: str = "192.168.125.1"
    egm_ports: str = "6511,6512"
    egm_watchdog_ms: float = 500.0
    camera: str | None = None
    seed: int = 0
    look: LookMode | None = None
    tracer: str | None = None
    timeout_s: float = 3600.0
    speed_scale: float = 1.0
    steps: int | None = None
    json: bool = False


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``craft-ui run`` (BOARD and --route are added by the caller)."""
    p.add_argument("--backend", choices=("sim", "real"), required=True)
    p.add_argument(
        "--controller",
        default="192.168.125.1",
        metavar="HOST[:PORT]",
        help="YuMi controller's RWS address (real backend; default 192.168.125.1:80)",
    )
    p.add_argument(
        "--egm-ports",
        default="6511,6512",
        metavar="LEFT,RIGHT",
        help="real backend: local UDP ports the UdpUc devices ROB_L and ROB_R send to",
    )
    p.add_argument(
        "--egm-watchdog-ms",
        type=float,
        default=500.0,
        metavar="MS",
        help="real backend: no EGM packet for this long is a controller fault (halts both arms)",
    )
    p.add_argument(
        "--camera",
        default=None,
        metavar="DEVICE|FOLDER",
        help="real backend: overhead camera, an OpenCV device index or URL, or a folder of "
        "images (read with their truth files or the board's calibration); default: none",
    )
    p.add_argument("--seed", type=int, default=0, help="sim backend: seed of the cable's lay")
    p.add_argument(
        "--look",
        choices=("image", "truth"),
        default=None,
        help="sim backend: how the simulator looks at the cable, as `craft-ui sim --look` "
        "(default image; truth is a diagnostic); the real robot looks through --camera",
    )
    p.add_argument(
        "--tracer",
        choices=("classical", "learned", "auto"),
        default=None,
        help="what traces the overhead images (--camera's, or the simulator's with --look "
        "image): classical threshold (the default), learned network (the 'learned' extra) or "
        "auto (learned where torch is installed)",
    )
    p.add_argument("--timeout-s", type=float, default=3600.0, help="stop the run after this long")
    p.add_argument(
        "--speed-scale",
        type=float,
        default=1.0,
        metavar="F",
        help="scale every step's speed and the real robot's joint speeds by F in (0, 1] "
        "(a first run: 0.25)",
    )
    p.add_argument(
        "--steps",
        type=int,
        default=None,
        metavar="N",
        help="run only the plan's first N steps (a first run on a real robot)",
    )
    p.add_argument("--json", action="store_true")


def _real_backend(board: Board, options: RunOptions) -> tuple[Backend, Perception]:
    from craft_ui.robot.real import YuMiBackend, YuMiConfig
    from craft_ui.robot.real.camera import open_overhead_view

    if options.tracer is not None and options.camera is None:
        raise RunCliError("--tracer traces the overhead camera's images: give --camera too")
    view = (
        None
        if options.camera is None
        else open_overhead_view(board, options.camera, tracer=_tracer(options))
    )
    backend = YuMiBackend(
        board,
        YuMiConfig.from_address(
            options.controller,
            egm_ports=_egm_ports(options.egm_ports),
            watchdog_s=options.egm_watchdog_ms / 1000.0,
            joint_speed_fraction=YuMiConfig.joint_speed_fraction * options.speed_scale,
            ready_speed_fraction=YuMiConfig.ready_speed_fraction * options.speed_scale,
        ),
        view=view,
    )
    return backend, (Perception() if view is None else camera_perception(view))


def _egm_ports(text: str) -> dict[str, int]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or not all(p.isdigit() and 1 <= int(p) <= 65535 for p in parts):
        raise RunCliError(f"--egm-ports {text!r}: give two ports, left then right, e.g. 6511,6512")
    return {"left": int(parts[0]), "right": int(parts[1])}


def _sim_backend(board: Board, options: RunOptions) -> tuple[Backend, Perception]:
    from craft_ui.robot.sim.harness import sim_run_setup

    if options.camera is not None:
        raise RunCliError("--camera is for the real backend; the simulator renders its own view")
    look = options.look or "image"
    if options.tracer is not None and look != "image":
        raise RunCliError("--tracer traces the simulator's images: give --look image too")
    return sim_run_setup(
        board, options.route, seed=options.seed, look=look, tracer=_tracer(options)
    )


def _tracer(options: RunOptions) -> Tracer | None:
    """The looks' tracer that ``--tracer`` names (None: not given)."""
    if options.tracer is None:
        return None
    from craft_ui.annotate.tracers import make_tracer

    return make_tracer(options.tracer).trace


def _log_event(e: Any) -> None:
    if e.reason:
        where = f"step {e.step_index}: " if e.step_index is not None else ""
        log.info("%s: %s%s", e.kind.value, where, e.reason)


def run_run(options: RunOptions, print_json: Callable[[Any], None]) -> int:
    """``craft-ui run``: see the module docstring."""
    board = load_board(options.board)
    board.route(options.route)  # a bad route is bad input before anything connects
    if not options.timeout_s > 0:
        raise RunCliError(f"--timeout-s must be > 0, got {options.timeout_s}")
    if not options.egm_watchdog_ms > 0:
        raise RunCliError(f"--egm-watchdog-ms must be > 0, got {options.egm_watchdog_ms}")
    if not 0 < options.speed_scale <= 1:
        raise RunCliError(f"--speed-scale must be in (0, 1], got {options.speed_scale}")
    if options.steps is not None and options.steps < 1:
        raise RunCliError(f"--steps must be ≥ 1, got {options.steps}")
    if options.backend == "real" and options.look is not None:
        raise RunCliError("--look is for the sim backend; the real robot looks through --camera")
    make = _real_backend if options.backend == "real" else _sim_backend
    backend, perception = make(board, options)
    runners: list[Runner] = []
    try:
        try:
            backend.connect()
        except BackendError as err:
            raise RunCliError(f"{options.backend} backend not connected: {err}") from None

        def on_runner(runner: Runner) -> None:
            runners.append(runner)
            runner.subscribe(_log_event)

        try:
            result = run_route(
                board,
                options.route,
                backend,
                perception,
                planner=options.planner,
                params=options.params,
                timeout_s=options.timeout_s,
                max_steps=options.steps,
                speed_scale=options.speed_scale,
                on_runner=on_runner,
            )
        except KeyboardInterrupt:
            for r in runners:
                r.stop("interrupted (Ctrl+C)")
            raise
        except BackendError as err:
            raise RunCliError(str(err)) from None
    finally:
        backend.close()
    if options.json:
        print_json(result.to_json())
    else:
        _print_text(board, options, result)
    if result.fault is not None:
        sys.stderr.write(f"craft-ui run: error: {' '.join(result.fault.split())}\n")
        return EXIT_FAULT
    return 0


def _print_text(board: Board, options: RunOptions, r: RunResult) -> None:
    marks = " ".join("?" if ok is None else ("✓" if ok else "✗") for ok in r.routed)
    print(f"board {board.name}   backend {options.backend}   state {r.state.value}")
    print(f"routed: {marks}   (? nothing could look)")
    print(
        f"completion ratio {'?' if r.completion_ratio is None else f'{r.completion_ratio:.2f}'}   steps {r.steps_done}/{r.steps_total}   "
        f"execution {r.execution_time_s:.1f} s   wall {r.wall_time_s:.1f} s"
        + (f"   move to ready {r.ready_s:.1f} s" if r.ready_s else "")
    )
    if r.failure:
        print(f"failure: {r.failure}")
