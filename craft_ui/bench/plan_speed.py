"""Planning speed: ``python -m craft_ui.bench.plan_speed`` (``make bench``).

Prints the median wall time of :func:`craft_ui.planner.build_plan` (the CRAFT planner, the
cable already traced) over several repeats for

* the 10-fixture boards in ``static_boards/`` (their default routes; a generated 10-fixture
  board if there are none), target < 5 ms;
* synthetic routes of 100 and 1000 fixtures on a generated 200 × 200-hole board, and the
  ratio of their per-fixture times (1000 vs 100), which is about 1 when planning grows
  linearly with the route.

The synthetic board is far larger than a YuMi's reach, so it carries a workspace box wide
enough for all of it; everything else is as on a real board.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from craft_ui.board import (
    Arrangement,
    Board,
    Fixture,
    FixtureType,
    Grid,
    Route,
    Workspace,
    load_board,
    parse_route,
    static_board_names,
)
from craft_ui.errors import CraftError
from craft_ui.planner import PlannerParams, build_plan, default_cable_lay

LATTICE_HOLES = 6
"""Spacing of the synthetic fixtures, in holes (7.5 cm at 12.5 mm pitch), jittered by ±1."""


def synthetic_board(n_fixtures: int, *, seed: int = 0, nx: int = 200, ny: int = 200) -> Board:
    """A board with ``n_fixtures`` fixtures after F0 on a jittered lattice, and its default
    route visiting them all in boustrophedon order (pegs, C-clips, U-clips, random signs).

    Raises:
        ValueError: the grid cannot hold that many fixtures.
    """
    rng = np.random.default_rng(seed)
    cols = range(4, nx - 2, LATTICE_HOLES)
    rows = range(4, ny - 2, LATTICE_HOLES)
    if len(cols) * len(rows) < n_fixtures:
        raise ValueError(f"a {nx}×{ny} grid holds at most {len(cols) * len(rows)} fixtures")
    fixtures = [Fixture(0, FixtureType.CONNECTOR, (1, 1), 0.0)]
    items = ["0"]
    for r, j in enumerate(rows):
        for i in cols if r % 2 == 0 else reversed(cols):
            fid = len(fixtures)
            if fid > n_fixtures:
                break
            hole = (i + int(rng.integers(-1, 2)), j + int(rng.integers(-1, 2)))
            kind = rng.choice(["peg", "peg", "peg", "c_clip", "u_clip"])
            if kind == "u_clip":
                fixtures.append(Fixture(fid, FixtureType.U_CLIP, hole, 15.0 * rng.integers(0, 12)))
                items.append(str(fid))
            else:
                yaw = None if kind == "peg" else 0.0
                fixtures.append(Fixture(fid, FixtureType(kind), hole, yaw))
                items.append(("+" if rng.random() < 0.5 else "-") + str(fid))
    route = ", ".join(items)
    return Board(
        name=f"synthetic_{n_fixtures}",
        grid=Grid(nx, ny, 0.0125),
        fixtures=Arrangement(tuple(fixtures)),
        routes={"default": route},
        workspace=Workspace(x_m=(-10.0, 10.0), y_m=(-10.0, 10.0), z_m=(0.0, 0.30)),
    )


def median_plan_time_s(
    board: Board,
    route: Route,
    cable: npt.NDArray[np.float64],
    repeats: int,
    params: PlannerParams = PlannerParams(),  # noqa: B008
) -> float:
    """Median wall time of one ``build_plan`` call (one warm-up call first)."""
    build_plan(board, route, cable, params)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        build_plan(board, route, cable, params)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def ten_fixture_boards() -> list[Board]:
    """The static boards whose default route visits 10 fixtures after F0."""
    out = []
    for name in static_board_names():
        try:
            board = load_board(name)
            if len(board.route().items) - 1 == 10:
                out.append(board)
        except CraftError:
            continue
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m craft_ui.bench.plan_speed", description=__doc__)
    ap.add_argument("--repeats", type=int, default=200, help="repeats for 10-fixture boards")
    ap.add_argument("--big-repeats", type=int, default=15, help="repeats for 100/1000 fixtures")
    args = ap.parse_args(argv)
    out = sys.stdout
    boards = ten_fixture_boards()
    source = "static_boards/"
    if not boards:
        boards, source = [synthetic_board(10)], "generated (no 10-fixture static board)"
    print(
        f"CRAFT planner, median of {args.repeats} runs, 10-fixture boards from {source}:", file=out
    )
    small = []
    for board in boards:
        route = board.route()
        t = median_plan_time_s(board, route, default_cable_lay(board), args.repeats)
        small.append(t)
        steps = len(build_plan(board, route, default_cable_lay(board)).steps)
        print(f"  {board.name:24s} {steps:4d} steps  {t * 1e3:7.3f} ms", file=out)
    worst = max(small)
    print(
        f"  slowest: {worst * 1e3:.3f} ms (target < 5 ms: {'met' if worst < 5e-3 else 'MISSED'})",
        file=out,
    )
    print(f"synthetic routes on a 200×200 board, median of {args.big_repeats} runs:", file=out)
    per_fixture = {}
    for n in (100, 1000):
        board = synthetic_board(n)
        route = parse_route(board.routes["default"], board.fixtures)
        t = median_plan_time_s(board, route, default_cable_lay(board), args.big_repeats)
        per_fixture[n] = t / n
        print(f"  {n:5d} fixtures  {t * 1e3:9.3f} ms  ({t / n * 1e6:.1f} µs per fixture)", file=out)
    ratio = per_fixture[1000] / per_fixture[100]
    print(f"per-fixture time ratio 1000/100: {ratio:.2f} (1.0 = linear growth)", file=out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
