"""The ``craft-ui`` command.

Every subcommand takes BOARD as a board.json path, a folder holding one, or a name in
``static_boards/``; no BOARD means the default board. ``--json`` prints exactly one JSON
object on stdout (logs go to stderr). Bad input exits with status 2 and a one-line error
that says what to fix, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from craft_ui.errors import CraftError

if TYPE_CHECKING:
    from craft_ui.bench.cli import BenchOptions
    from craft_ui.planner.params import PlannerParams

log = logging.getLogger("craft_ui")

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line with exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _print_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(obj, indent=None, separators=(", ", ": ")) + "\n")
    sys.stdout.flush()


def _add_board(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "board",
        nargs="?",
        default=None,
        metavar="BOARD",
        help="board.json path, folder, or static board name (default: the default board)",
    )


def _add_route(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--route",
        "-r",
        default=None,
        help="route text like '0, -1, +2, 3' or a route name from the board file (default: 'default')",
    )


def _add_planner(p: argparse.ArgumentParser) -> None:
    p.add_argument("--planner", choices=("craft", "baseline"), default="craft")
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a planner parameter (Table I), e.g. --param omega=2; repeatable",
    )


# --------------------------------------------------------------------------------------
# Commands


def cmd_schema(args: argparse.Namespace) -> int:
    from craft_ui.board import board_json_schema

    text = json.dumps(board_json_schema(), indent=2) + "\n"
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return 0


def cmd_score(args: argparse.Namespace) -> int:
    from craft_ui.board import load_board
    from craft_ui.planner import difficulty

    board = load_board(args.board)
    route = board.route(args.route)
    d = difficulty(board, route)
    if args.json:
        _print_json(d.to_json())
        return 0
    print(f"board {board.name}   route {route}")
    print(f"S = {d.score:.3f}   tier {d.tier}")
    print(
        f"  fixtures: N_u = {d.n_unimanual}, N_b = {d.n_bimanual}  ->  w1·(N_u + η·N_b)/N = {d.fixture_term:.3f}"
    )
    print(f"  turning:  Σθ_r = {d.turning_deg:.1f}°  ->  w2·Σθ_r/θ_max = {d.turning_term:.3f}")
    for item, theta in zip(route.items[1:-1], d.turning_per_item_deg[1:-1], strict=True):
        print(f"    {item!s:>5}: θ_r = {theta:.1f}°")
    return 0


def _planner_params(pairs: list[str]) -> PlannerParams:
    """The planner's parameters with the ``--param NAME=VALUE`` overrides, parsed here once
    for every command that plans (a bad one: ParamError, exit 2)."""
    from craft_ui.planner.params import PlannerParams, parse_param_overrides

    overrides = parse_param_overrides(pairs)
    return PlannerParams().with_(**overrides) if overrides else PlannerParams()


def cmd_plan(args: argparse.Namespace) -> int:
    from craft_ui.board import load_board
    from craft_ui.planner import build_plan_for_board

    board = load_board(args.board)
    route = board.route(args.route)
    params = _planner_params(args.param)
    plan = build_plan_for_board(board, route, params=params, planner=args.planner)
    if args.json:
        _print_json(plan.to_json())
        return 0
    d = plan.difficulty
    print(f"board {board.name}   route {plan.route}   planner {plan.planner}")
    print(f"S = {d.score:.3f} (tier {d.tier}), {len(plan.steps)} steps")
    for s in plan.steps:
        p = s.pose
        print(
            f"{s.index:4d}  {s.arm:5s} {s.role:6s} {s.primitive:10s} F{s.fixture:<3d} {s.phase:5s} "
            f"{s.action:7s} x={p.x_m:+.3f} y={p.y_m:+.3f} z={p.z_m:+.3f} yaw={p.yaw_deg:+7.1f}° "
            f"v={s.speed_m_s:.2f}"
        )
    for note in plan.notes:
        print(f"note: {note}")
    return 0


def cmd_trace(args: argparse.Namespace) -> int:
    from craft_ui.annotate.cli import TraceCommandOptions, run_trace

    options = TraceCommandOptions(
        board=args.board, image=args.image, tracer=args.tracer, json=args.json
    )
    return run_trace(options, print_json=_print_json)


def cmd_calibrate(args: argparse.Namespace) -> int:
    from craft_ui.annotate.cli import CalibrateCommandOptions, run_calibrate

    options = CalibrateCommandOptions(
        image=args.image, board=args.board, output=args.output, json=args.json
    )
    return run_calibrate(options, print_json=_print_json)


def cmd_render(args: argparse.Namespace) -> int:
    from craft_ui.annotate.cli import RenderCommandOptions, run_render
    from craft_ui.annotate.render import RenderOptions

    options = RenderCommandOptions(
        output=args.output,
        board=args.board,
        render=RenderOptions(
            seed=args.seed,
            width_px=args.width,
            height_px=args.height,
            tilt_deg=args.tilt_deg,
            lighting=args.lighting,
            noise=args.noise,
            blur_px=args.blur,
            distractor=args.distractor,
        ),
        engine=args.engine,
        json=args.json,
    )
    if options.engine == "mujoco":
        from craft_ui.bench.sim_render import render_with_simulator

        return run_render(options, print_json=_print_json, simulator=render_with_simulator)
    return run_render(options, print_json=_print_json)


def cmd_sim(args: argparse.Namespace) -> int:
    from craft_ui.robot.sim.cli import SimOptions, run_sim

    options = SimOptions(
        board=args.board,
        route=args.route,
        planner=args.planner,
        params=_planner_params(args.param),
        seed=args.seed,
        gripper=args.gripper,
        video=args.video,
        overhead=args.overhead,
        json=args.json,
        look=args.look,
        tracer=args.tracer,
    )
    return run_sim(options, print_json=_print_json)


def cmd_run(args: argparse.Namespace) -> int:
    from craft_ui.robot.run_cli import RunOptions, run_run

    options = RunOptions(
        backend=args.backend,
        board=args.board,
        route=args.route,
        planner=args.planner,
        params=_planner_params(args.param),
        controller=args.controller,
        egm_ports=args.egm_ports,
        egm_watchdog_ms=args.egm_watchdog_ms,
        camera=args.camera,
        seed=args.seed,
        look=args.look,
        tracer=args.tracer,
        timeout_s=args.timeout_s,
        speed_scale=args.speed_scale,
        steps=args.steps,
        json=args.json,
    )
    return run_run(options, print_json=_print_json)


def cmd_serve(args: argparse.Namespace) -> int:
    from craft_ui.app.cli import ServeOptions, run_serve

    options = ServeOptions(
        board=args.board,
        backend=args.backend,
        host=args.host,
        port=args.port,
        token=args.token,
        controller=args.controller,
        camera=args.camera,
        tracer=args.tracer,
    )
    return run_serve(options)


def cmd_preview(args: argparse.Namespace) -> int:
    from craft_ui.app.cli import PreviewOptions, run_preview

    options = PreviewOptions(
        output=args.output,
        board=args.board,
        route=args.route,
        planner=args.planner,
        params=_planner_params(args.param),
        rehearse=args.rehearse,
    )
    return run_preview(options)


def cmd_bench(args: argparse.Namespace) -> int:
    from craft_ui.bench.cli import BenchReportOptions, run_bench, run_bench_report

    if args.bench_command == "report":
        report = BenchReportOptions(dir=args.dir, json=args.json or args.report_json)
        return run_bench_report(report, print_json=_print_json)
    return run_bench(bench_options(args), print_json=_print_json)


def bench_options(args: argparse.Namespace) -> BenchOptions:
    """The options of ``craft-ui bench`` (a sweep, not ``report``) from its parsed arguments."""
    from craft_ui.bench.cli import BenchOptions

    return BenchOptions(
        tiers=args.tiers,
        configs=args.configs,
        random=args.random,
        trials=args.trials,
        planner=args.planner,
        gripper=args.gripper,
        board_seed=args.board_seed,
        seed=args.seed,
        quick=args.quick,
        perturb=not args.no_perturb,
        look=args.look,
        workers=args.workers,
        executor=args.executor,
        address=args.address,
        out=args.out,
        json=args.json,
    )


# --------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``craft-ui`` (exposed for tests and docs)."""
    parser = _Parser(prog="craft-ui", description="Cable-routing workbench (CRAFT).")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages to stderr")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("serve", help="open the operator GUI in the browser")
    _add_board(p)
    p.add_argument("--backend", choices=("sim", "real", "none"), default="none")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8080)
    p.add_argument(
        "--token",
        default=None,
        help="secret a browser must give to take control (required beyond loopback); "
        "'auto' generates one and prints it with the address",
    )
    p.add_argument(
        "--controller", default="127.0.0.1", help="YuMi controller address (real backend)"
    )
    p.add_argument(
        "--camera",
        default=None,
        metavar="DEVICE|FOLDER",
        help="real backend: overhead camera, an OpenCV device index or URL (read with the "
        "board's calibration), or a folder of images; its live image shows in the Execution tab",
    )
    p.add_argument(
        "--tracer",
        choices=("auto", "learned", "classical"),
        default="classical",
        help="how photos are traced: classical threshold, learned network (needs the "
        "'learned' extra), or auto (learned where torch is installed)",
    )
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("score", help="difficulty S of a route (eq. 8) and its tier")
    _add_board(p)
    _add_route(p)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_score)

    p = sub.add_parser("plan", help="plan the gripper steps for a route")
    _add_board(p)
    _add_route(p)
    p.add_argument("--json", action="store_true")
    _add_planner(p)
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("trace", help="trace the cable from F0 in the overhead image")
    _add_board(p)
    p.add_argument("--image", default=None, help="PNG to trace (default: the board's image)")
    p.add_argument(
        "--tracer",
        choices=("auto", "learned", "classical"),
        default="auto",
        help="learned network (needs the 'learned' extra), classical threshold, or auto "
        "(learned where torch is installed)",
    )
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_trace)

    p = sub.add_parser(
        "calibrate", help="fit the camera from the board's hole grid in an image (no clicks)"
    )
    _add_board(p)
    p.add_argument("--image", required=True, help="PNG or JPEG of the board from the camera")
    p.add_argument(
        "-o",
        "--output",
        default=None,
        metavar="BOARD_JSON",
        help="write the board file with the camera",
    )
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser("sim", help="run a route in the MuJoCo simulation")
    _add_board(p)
    _add_route(p)
    p.add_argument("--json", action="store_true")
    _add_planner(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--gripper",
        choices=("craft", "caging"),
        default="craft",
        help="roller (low-friction) CRAFT gripper or a plain caging gripper",
    )
    p.add_argument(
        "--video",
        default=None,
        metavar="PATH",
        help="write the run as a video (.mp4/.gif) or an image sequence folder",
    )
    p.add_argument(
        "--overhead",
        default=None,
        metavar="PNG",
        help="write an overhead render of the final state",
    )
    p.add_argument(
        "--look",
        choices=("image", "truth"),
        default="image",
        help="image (the default): trace the overhead camera's image (arms masked) before the "
        "initial grasps, each clip's follower grasp and the free end, as on a real board; "
        "truth: a diagnostic, not a run as on a robot: read the simulator's own cable and keep "
        "planned grasps (perfect perception)",
    )
    p.add_argument(
        "--tracer",
        choices=("classical", "learned", "auto"),
        default=None,
        help="with --look image: what traces the images, classical threshold (the default), "
        "learned network (needs the 'learned' extra) or auto (learned where torch is installed)",
    )
    p.set_defaults(func=cmd_sim)

    p = sub.add_parser(
        "run", help="execute a route through the supervisor on the sim or the real robot"
    )
    _add_board(p)
    _add_route(p)
    _add_planner(p)
    from craft_ui.robot.run_cli import add_run_arguments

    add_run_arguments(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("render", help="render a synthetic overhead image of the board")
    _add_board(p)
    p.add_argument("-o", "--output", required=True, metavar="PNG")
    p.add_argument("--seed", type=int, default=0, help="seed of the cable's random lay")
    p.add_argument("--width", type=int, default=1280)
    p.add_argument("--height", type=int, default=720)
    p.add_argument("--tilt-deg", type=float, default=0.0, help="camera tilt from straight down")
    p.add_argument("--lighting", type=float, default=0.0, help="lighting gradient strength, 0–1")
    p.add_argument("--noise", type=float, default=0.0, help="pixel noise sigma, 0–255 scale")
    p.add_argument("--blur", type=float, default=0.0, help="Gaussian blur sigma, pixels")
    p.add_argument("--distractor", action="store_true", help="add a distractor object")
    p.add_argument("--engine", choices=("auto", "mujoco", "opencv"), default="auto")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("preview", help="write the pre-run plan preview as an image")
    _add_board(p)
    _add_route(p)
    _add_planner(p)
    p.add_argument("-o", "--output", required=True, metavar="PNG")
    p.add_argument(
        "--rehearse",
        action="store_true",
        help="run the plan in the simulator first (the one runner, the cable where the plan "
        "has it), print the prediction and write it into the image; exit 1 if it fails",
    )
    p.set_defaults(func=cmd_preview)

    p = sub.add_parser("bench", help="the simulated benchmark (Table II / III); `bench report DIR`")
    from craft_ui.bench.args import add_arguments as add_bench_arguments

    add_bench_arguments(p)
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("schema", help="print the JSON Schema of the board file")
    p.add_argument("-o", "--output", default=None)
    p.set_defaults(func=cmd_schema)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``craft-ui`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        stream=sys.stderr,
        format="%(levelname)s %(name)s: %(message)s",
    )
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except CraftError as err:
        sys.stderr.write(f"craft-ui {args.command}: error: {_one_line(str(err))}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("craft-ui: interrupted\n")
        return 130


def _one_line(text: str) -> str:
    return " ".join(text.split())


if __name__ == "__main__":
    raise SystemExit(main())
