"""Tabulate where one YuMi arm reaches the board tool-down, by yaw, for the planner.

``python -m craft_ui.robot.yumi.reach_table [--jobs N]`` solves the simulator's IK (mink on
the model of :mod:`craft_ui.robot.yumi.model`) for the left arm and writes
:mod:`craft_ui.planner.arm_reach_data` (the planner may not run IK or read files; the right
arm is the left mirrored in the robot's x–z plane). A point counts as reached when the
solution from the ready or the home pose converges.

For each robot-frame x of a grid, each table height and each yaw of the jaws modulo a half
turn, the table holds the stretches of y the arm reaches: the grid's y points are solved,
and between two neighbours of which one is reached and one not, the edge is found by
bisection to :data:`EDGE_M` (the reached side kept). The planner interpolates these edges
across x and height, where they move smoothly; across yaw they jump (a joint reaching its
limit takes a whole band of yaws at once), so it needs the edge of both yaws around a pose.
``--jobs`` solves that many rows at once (one process each; the default is the CPU count).
``--check N [--seed S]`` instead compares the table's reading with each arm's IK on N poses
drawn about the edge of its reach across the mid-plane and prints how often they disagree.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import NamedTuple

import numpy as np

from craft_ui.planner.arm_reach import arm_reaches
from craft_ui.planner.plan import Arm
from craft_ui.robot.sim.ik import ArmIk
from craft_ui.robot.yumi.model import READY_RAD, tool_down_rotation

X_M = (0.06, 0.46, 0.025)
Y_M = (-0.40, 0.45, 0.025)
Z_M = (0.0, 0.011, 0.022, 0.033, 0.05, 0.08)
"""The board plane, the heights the planner's inserts and lifts use, its travel height's
neighbourhood, and one above."""
YAW_STEP_DEG = 10
CHECK_Z_M = (0.0, 0.011, 0.022, 0.033, 0.05)
"""The heights ``--check`` draws from: the board, inserts, lifts and travel."""
Y_START_M = 0.10
"""Where a row's walk starts: in the left arm's own half, which it reaches almost everywhere."""
EDGE_M = 1e-3
"""The bisection stops once the reached and the unreached y are this close."""

OUT = Path(__file__).resolve().parents[2] / "planner" / "arm_reach_data.py"


@functools.cache
def _left_ik() -> ArmIk:
    """The left arm's IK, one per process (building the model takes longer than a row)."""
    return ArmIk("left")


def _axis(lo: float, hi: float, step: float) -> list[float]:
    n = round((hi - lo) / step)
    return [lo + step * k for k in range(n + 1)]


def reached(ik: ArmIk, x: float, y: float, z: float, yaw_deg: float) -> bool:
    """Whether the arm's IK converges to the tool-down pose from the ready pose or, failing
    that, the home pose (:meth:`ArmIk.solve` retries from its posture, the home pose)."""
    R = tool_down_rotation(math.radians(yaw_deg))
    return ik.solve(np.array([x, y, z]), R, READY_RAD[ik.arm], max_iters=200).ok


def _edge(ik: ArmIk, x: float, z: float, yaw_deg: float, y_in: float, y_out: float) -> float:
    """The reached y nearest the edge between a reached ``y_in`` and an unreached ``y_out``."""
    while abs(y_out - y_in) > EDGE_M:
        mid = 0.5 * (y_in + y_out)
        if reached(ik, x, mid, z, yaw_deg):
            y_in = mid
        else:
            y_out = mid
    return y_in


def row(x: float, z: float, yaw_deg: float) -> tuple[float, ...]:
    """The reached stretches of y at (x, z, yaw) as flat (start, end) pairs, metres.

    Where the arm reaches :data:`Y_START_M` (its own half), the stretches are walked out
    from there grid point by grid point each way, past a single unreached grid point (the
    IK from the ready pose misses some points between reached ones: another branch) but
    not past two (a pocket the IK reaches beyond that is left out: the table may miss reach,
    not invent it, and the unreached grid points past an edge are the costly ones);
    elsewhere every grid point is solved."""
    ik = _left_ik()
    ys = _axis(*Y_M)
    n = len(ys)
    k0 = min(range(n), key=lambda k: abs(ys[k] - Y_START_M))
    hit = [False] * n
    if reached(ik, x, ys[k0], z, yaw_deg):
        hit[k0] = True
        for step in (-1, 1):
            k = k0
            while 0 <= k + step < n:
                if reached(ik, x, ys[k + step], z, yaw_deg):
                    k += step
                elif 0 <= k + 2 * step < n and reached(ik, x, ys[k + 2 * step], z, yaw_deg):
                    k += 2 * step
                else:
                    break
                hit[k] = True
    else:
        hit = [reached(ik, x, y, z, yaw_deg) for y in ys]
    spans: list[float] = []
    for k, (y, ok) in enumerate(zip(ys, hit, strict=True)):
        if not ok:
            continue
        if k == 0 or not hit[k - 1]:
            spans.append(y if k == 0 else _edge(ik, x, z, yaw_deg, y, ys[k - 1]))
        if k == n - 1 or not hit[k + 1]:
            spans.append(y if k == n - 1 else _edge(ik, x, z, yaw_deg, y, ys[k + 1]))
    return tuple(round(v, 4) for v in spans)


def _row_args(key: tuple[float, float, float]) -> tuple[float, ...]:
    return row(*key)


def tabulate(jobs: int) -> list[tuple[float, ...]]:
    """One row per (z, yaw, x), in that order (x fastest)."""
    keys = [
        (x, z, float(yaw_deg))
        for z in Z_M
        for yaw_deg in range(0, 180, YAW_STEP_DEG)
        for x in _axis(*X_M)
    ]
    rows: list[tuple[float, ...]] = []
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for k, r in enumerate(pool.map(_row_args, keys, chunksize=4)):
            rows.append(r)
            if (k + 1) % 50 == 0:
                print(f"{k + 1}/{len(keys)} rows", file=sys.stderr, flush=True)
    return rows


class CheckCounts(NamedTuple):
    """How the table's reading and the IK agree on a sample of poses."""

    poses: int
    ik_reached: int
    false_accepts: int
    """Poses the table accepts and the IK does not reach."""
    false_refusals: int
    """Poses the IK reaches and the table refuses."""


def check(n: int, seed: int) -> CheckCounts:
    """Compare :func:`~craft_ui.planner.arm_reach.arm_reaches` with each arm's own IK on
    ``n`` poses drawn about the edge of an arm's reach across the mid-plane (robot x
    0.10–0.42 m, 0.14–0.36 m into the other arm's half, any yaw modulo a half turn) at the heights the planner
    uses (the right arm's IK, not the mirror, so that the mirroring is checked too)."""
    rng = np.random.default_rng(seed)
    iks = {arm: ArmIk(arm) for arm in ("left", "right")}
    hit = fa = fr = 0
    for _ in range(n):
        arm: Arm = "left" if rng.random() < 0.5 else "right"
        x = float(rng.uniform(0.10, 0.42))
        across = float(rng.uniform(0.14, 0.36))
        z = float(rng.choice(CHECK_Z_M))
        yaw_deg = float(rng.uniform(0.0, 180.0))
        y, yaw = (-across, yaw_deg) if arm == "left" else (across, -yaw_deg)
        ik_ok = reached(iks[arm], x, y, z, yaw)
        table_ok = arm_reaches(arm, x, y, z, math.radians(yaw))
        hit += ik_ok
        fa += table_ok and not ik_ok
        fr += ik_ok and not table_ok
    return CheckCounts(n, hit, fa, fr)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(
        prog="python -m craft_ui.robot.yumi.reach_table", description=(__doc__ or "").split("\n")[0]
    )
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="processes")
    ap.add_argument(
        "--check",
        type=int,
        metavar="N",
        help="instead of tabulating, compare the table with the IK on N poses about the edge",
    )
    ap.add_argument("--seed", type=int, default=0, help="of --check's poses")
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error("--jobs must be at least 1")
    if args.check is not None:
        if args.check < 1:
            ap.error("--check must be at least 1")
        c = check(args.check, args.seed)
        out = c.poses - c.ik_reached
        print(
            f"{c.poses} poses, {c.ik_reached} reached by the IK; false accepts "
            f"{c.false_accepts}/{out} ({c.false_accepts / max(out, 1):.1%} of the unreached), "
            f"false refusals {c.false_refusals}/{c.ik_reached} "
            f"({c.false_refusals / max(c.ik_reached, 1):.1%} of the reached)"
        )
        return
    write(tabulate(args.jobs))


def write(rows: list[tuple[float, ...]]) -> None:
    """Write the table module the planner reads."""
    body = "\n".join(f"    {r!r}," for r in rows)
    OUT.write_text(
        '"""Where the left YuMi arm reaches tool-down (generated by\n'
        "``python -m craft_ui.robot.yumi.reach_table``; do not edit).\n\n"
        "``SPANS[(iz * N_YAW + iyaw) * N_X + ix]`` holds the robot-frame y stretches (start,\n"
        "end, start, end, …; metres) where the simulator's IK reached (X[ix], y, Z[iz]) with\n"
        "the jaws at yaw iyaw · YAW_STEP_DEG; an end on the grid's edge (Y_M) may go on past it.\n"
        '"""\n\n'
        f"X_M = {X_M!r}\nY_M = {Y_M!r}\nZ_M = {Z_M!r}\nYAW_STEP_DEG = {YAW_STEP_DEG}\n\n"
        f"SPANS: tuple[tuple[float, ...], ...] = (\n{body}\n)\n"
    )


if __name__ == "__main__":
    main()
