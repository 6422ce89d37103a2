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
import logging
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from craft_ui.board import Board, load_board
from craft_ui.errors import CraftError
from craft_ui.planner.params import PlannerParams, parse_param_overrides
from craft_ui.robot.backend import Backend, BackendError
from craft_ui.robot.runner import Perception, Runner, RunResult, camera_perception, run_route

if TYPE_CHECKING:
    from craft_ui.robot.looks import Tracer

log = logging.getLogger("craft_ui.run")

EXIT_FAULT = 2


class RunCliError(CraftError):
    """Bad input to ``craft-ui run`` or a controller that cannot run it (one line)."""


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


def _real_backend(board: Board, args: argparse.Namespace) -> tuple[Backend, Perception]:
    from craft_ui.robot.real import YuMiBackend, YuMiConfig
    from craft_ui.robot.real.camera import open_overhead_view

    if args.tracer is not None and args.camera is None:
        raise RunCliError("--tracer traces the overhead camera's images: give --camera too")
    view = (
        None
        if args.camera is None
        else open_overhead_view(board, args.camera, tracer=_tracer(args))
    )
    backend = YuMiBackend(
        board,
        YuMiConfig.from_address(
            args.controller,
            egm_ports=_egm_ports(args.egm_ports),
            watchdog_s=args.egm_watchdog_ms / 1000.0,
            joint_speed_fraction=YuMiConfig.joint_speed_fraction * args.speed_scale,
            ready_speed_fraction=YuMiConfig.ready_speed_fraction * args.speed_scale,
        ),
        view=view,
    )
    return backend, (Perception() if view is None else camera_perception(view))


def _egm_ports(text: str) -> dict[str, int]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or not all(p.isdigit() and 1 <= int(p) <= 65535 for p in parts):
        raise RunCliError(f"--egm-ports {text!r}: give two ports, left then right, e.g. 6511,6512")
    return {"left": int(parts[0]), "right": int(parts[1])}


def _sim_backend(board: Board, args: argparse.Namespace) -> tuple[Backend, Perception]:
    from craft_ui.robot.sim.harness import sim_run_setup

    if args.camera is not None:
        raise RunCliError("--camera is for the real backend; the simulator renders its own view")
    look = args.look or "image"
    if args.tracer is not None and look != "image":
        raise RunCliError("--tracer traces the simulator's images: give --look image too")
    return sim_run_setup(board, args.route, seed=args.seed, look=look, tracer=_tracer(args))


def _tracer(args: argparse.Namespace) -> Tracer | None:
    """The looks' tracer that ``--tracer`` names (None: not given)."""
    if args.tracer is None:
        return None
    from craft_ui.annotate.tracers import make_tracer

    return make_tracer(args.tracer).trace


def _log_event(e: Any) -> None:
    if e.reason:
        where = f"step {e.step_index}: " if e.step_index is not None else ""
        log.info("%s: %s%s", e.kind.value, where, e.reason)


def run_run(args: argparse.Namespace, print_json: Callable[[Any], None]) -> int:
    """``craft-ui run``: see the module docstring."""
    board = load_board(args.board)
    board.route(args.route)  # a bad route is bad input before anything connects
    overrides = parse_param_overrides(getattr(args, "param", []) or [])
    params = PlannerParams().with_(**overrides) if overrides else PlannerParams()
    if not args.timeout_s > 0:
        raise RunCliError(f"--timeout-s must be > 0, got {args.timeout_s}")
    if not args.egm_watchdog_ms > 0:
        raise RunCliError(f"--egm-watchdog-ms must be > 0, got {args.egm_watchdog_ms}")
    if not 0 < args.speed_scale <= 1:
        raise RunCliError(f"--speed-scale must be in (0, 1], got {args.speed_scale}")
    if args.steps is not None and args.steps < 1:
        raise RunCliError(f"--steps must be ≥ 1, got {args.steps}")
    if args.backend == "real" and args.look is not None:
        raise RunCliError("--look is for the sim backend; the real robot looks through --camera")
    make = _real_backend if args.backend == "real" else _sim_backend
    backend, perception = make(board, args)
    runners: list[Runner] = []
    try:
        try:
            backend.connect()
        except BackendError as err:
            raise RunCliError(f"{args.backend} backend not connected: {err}") from None

        def on_runner(runner: Runner) -> None:
            runners.append(runner)
            runner.subscribe(_log_event)

        try:
            result = run_route(
                board,
                args.route,
                backend,
                perception,
                planner=args.planner,
                params=params,
                timeout_s=args.timeout_s,
                max_steps=args.steps,
                speed_scale=args.speed_scale,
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
    if args.json:
        print_json(result.to_json())
    else:
        _print_text(board, args, result)
    if result.fault is not None:
        sys.stderr.write(f"craft-ui run: error: {' '.join(result.fault.split())}\n")
        return EXIT_FAULT
    return 0


def _print_text(board: Board, args: argparse.Namespace, r: RunResult) -> None:
    marks = " ".join("?" if ok is None else ("✓" if ok else "✗") for ok in r.routed)
    print(f"board {board.name}   backend {args.backend}   state {r.state.value}")
    print(f"routed: {marks}   (? nothing could look)")
    print(
        f"completion ratio {'?' if r.completion_ratio is None else f'{r.completion_ratio:.2f}'}   steps {r.steps_done}/{r.steps_total}   "
        f"execution {r.execution_time_s:.1f} s   wall {r.wall_time_s:.1f} s"
        + (f"   move to ready {r.ready_s:.1f} s" if r.ready_s else "")
    )
    if r.failure:
        print(f"failure: {r.failure}")
