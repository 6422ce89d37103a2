"""The options of ``craft-ui bench`` (kept free of heavy imports: every ``craft-ui`` command
builds its parser from them)."""

from __future__ import annotations

import argparse
from typing import Any

DEFAULTS: dict[str, Any] = {
    "tiers": "1,2,3,4",
    "configs": 2,
    "random": 0,
    "trials": 1,
    "planner": "craft,baseline",
    "gripper": "craft",
}

QUICK: dict[str, Any] = {
    "tiers": "1,2,3,4",
    "configs": 1,
    "random": 0,
    "trials": 1,
    "planner": "craft,baseline",
    "gripper": "craft,caging",
}
"""``--quick``: the first static board of each tier, one trial, both planners and both
grippers (16 trials, under 10 minutes on 2 cores); options given beside it win."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``craft-ui bench`` and its ``report`` subcommand."""
    p.add_argument(
        "--tiers", default=None, help=f"comma-separated tiers (default {DEFAULTS['tiers']})"
    )
    p.add_argument(
        "--configs",
        type=int,
        default=None,
        metavar="K",
        help=f"static configurations per tier (default {DEFAULTS['configs']})",
    )
    p.add_argument(
        "--random",
        type=int,
        default=None,
        metavar="K",
        help="K boards per tier drawn at random (not in the repository) instead of the static ones",
    )
    p.add_argument(
        "--board-seed",
        type=int,
        default=0,
        metavar="S",
        help="with --random K: draw the boards of seeds S … S+K-1 of each tier (default 0)",
    )
    p.add_argument(
        "--trials",
        type=int,
        default=None,
        metavar="T",
        help=f"trials per configuration (default {DEFAULTS['trials']})",
    )
    p.add_argument(
        "--planner",
        default=None,
        help=f"comma-separated: craft, baseline (default {DEFAULTS['planner']})",
    )
    p.add_argument(
        "--gripper",
        default=None,
        help=f"comma-separated: craft, caging (default {DEFAULTS['gripper']})",
    )
    p.add_argument("--seed", type=int, default=0, metavar="N", help="fixes every trial (default 0)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="preset: one static board per tier, 1 trial, both planners and grippers (16 trials)",
    )
    p.add_argument(
        "--look",
        choices=("image", "truth"),
        default="image",
        help="how the simulator looks at the cable, as `craft-ui sim --look`: image (the "
        "default) traces its overhead camera's images as on a real board; truth, a "
        "diagnostic, reads its own cable (perfect perception)",
    )
    p.add_argument(
        "--no-perturb",
        action="store_true",
        help="trials differ only in the cable lay (no fixture shift, nominal gripper friction)",
    )
    p.add_argument(
        "--workers",
        "--jobs",
        type=int,
        default=None,
        metavar="W",
        help="parallel trials (default: all cores; a local Ray instance gets as many CPUs)",
    )
    p.add_argument(
        "--executor",
        choices=("process", "ray"),
        default="process",
        help="local processes, or a Ray cluster (the extra `ray`)",
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="HOST:PORT",
        help="Ray cluster to send the trials to (--executor ray; default: start a local one)",
    )
    p.add_argument(
        "--out",
        default="bench-results",
        metavar="DIR",
        help="results folder (default bench-results); the same command again resumes it",
    )
    p.add_argument("--json", action="store_true", help="one JSON object on stdout, no progress bar")
    sub = p.add_subparsers(dest="bench_command", metavar="{report}")
    r = sub.add_parser("report", help="write DIR/report.md and its plots from DIR/results.jsonl")
    r.add_argument("dir", metavar="DIR")
    r.add_argument("--json", action="store_true", dest="report_json")
