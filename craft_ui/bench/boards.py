"""Random routing configurations per tier, as the paper samples them for Table II.

``random_board(tier, seed)`` draws a board that is not in ``static_boards/``: a connector F0
on the board's edge, then fixtures of every type at random holes, at least
:data:`MIN_SPACING_HOLES` apart, within :data:`REGION_X_M` × :data:`REGION_Y_M` of the robot
frame at the default placement (the region both YuMi arms reach with room for the
overshoot), and a
route through them, nearest first from F0 and not crossing itself, whose wrap signs follow
the path's turns (the side a person routing it by hand would take, with some turns taken the
long way round on the higher tiers); some routes end at a connector that takes the free end.
A draw is kept when eq. 8 puts its route in the asked tier and the CRAFT planner plans it;
the same (tier, seed) always gives the same board.

``python -m craft_ui.bench.boards --tier 3 --seed 7 --out DIR`` writes one as
``DIR/board.json`` (``craft-ui sim DIR --json`` runs it).
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path

import numpy as np

from craft_ui.board import Board, Grid, Placement, board_from_dict, save_board
from craft_ui.errors import CraftError, ParamError

MIN_SPACING_HOLES = 7
"""Fixtures are at least this many holes (8.75 cm at the default pitch) apart."""

REGION_X_M = (0.10, 0.36)
REGION_Y_M = (-0.20, 0.20)
"""Where fixtures are drawn, robot frame: the region an operator's board is promised to work
in (x ≤ 0.36 m, |y| ≤ 0.20 m at the default placement). Past |y| = 0.2 m a follower holding
the cable beyond a clip is sent 0.25 m across the robot's mid-plane, where its arm's IK
gives out."""

_PLACEMENT = Placement()
_GRID = Grid()


def _holes_within(lo_m: float, hi_m: float, origin_m: float) -> tuple[int, int]:
    """The first and last hole index (1-based) whose centre lies in [lo_m, hi_m]."""
    first = math.ceil((lo_m - origin_m) / _GRID.pitch_m - 1e-9) + 1
    last = math.floor((hi_m - origin_m) / _GRID.pitch_m + 1e-9) + 1
    return first, last


COLUMNS = (2, _holes_within(*REGION_X_M, _PLACEMENT.xyz_m[0])[1])
"""Hole columns fixtures after F0 may take (F0 may sit on column 1, the board's near edge)."""

ROWS = _holes_within(*REGION_Y_M, _PLACEMENT.xyz_m[1])
"""Hole rows fixtures may take."""

ITEMS = {1: (2, 3), 2: (3, 4), 3: (4, 6), 4: (6, 9)}
"""Route items after F0 per tier (inclusive range)."""

LONG_WAY_P = {1: 0.0, 2: 0.15, 3: 0.3, 4: 0.45}
"""Chance that a wrap is taken the long way round (against the path's turn)."""

MAX_TURNING_DEG = 960.0
"""Routes turn at most this much in all (the paper's hardest configuration turns 930°)."""

END_CONNECTOR_P = 0.25
"""Chance that a route ends at a connector that takes the cable's free end (the paper's other
end point besides the Y-clip), instead of at its last peg or C-clip."""

MAX_TRIES = 4000


class _Redraw(Exception):
    """Internal: the draw is not a usable configuration."""


def _crosses_itself(path: list[tuple[int, int]]) -> bool:
    """Whether two non-adjacent segments of a polyline cross."""

    def ccw(a: tuple[int, int], b: tuple[int, int], c: tuple[int, int]) -> int:
        v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        return (v > 0) - (v < 0)

    segs = list(itertools.pairwise(path))
    for i, (a, b) in enumerate(segs):
        for c, d in segs[i + 2 :]:
            if ccw(a, b, c) * ccw(a, b, d) < 0 and ccw(c, d, a) * ccw(c, d, b) < 0:
                return True
    return False


def _fixture_types(rng: np.random.Generator, n: int, tier: int) -> list[str]:
    """Mostly pegs; clips appear from tier 1 on, more on the higher tiers (a Y-clip is
    turned into a U-clip by the caller unless it is the last item)."""
    p_clip = (0.15, 0.25, 0.3, 0.3)[tier - 1]
    out: list[str] = []
    for _ in range(n):
        r = rng.random()
        if r < p_clip:
            out.append(str(rng.choice(["u_clip", "y_clip"])))
        elif r < p_clip + 0.2:
            out.append("c_clip")
        else:
            out.append("peg")
    return out


def _draw(
    rng: np.random.Generator, end_rng: np.random.Generator, tier: int, seed: int
) -> dict[str, object]:
    n = int(rng.integers(ITEMS[tier][0], ITEMS[tier][1] + 1))
    # F0 on the board's near edge or the region's right-hand one; its socket is turned
    # toward F1 below (as it is mounted).
    if rng.random() < 0.5:
        f0 = (1, int(rng.integers(ROWS[0], ROWS[1] + 1)))
    else:
        f0 = (int(rng.integers(COLUMNS[0], COLUMNS[1] + 1)), ROWS[0])
    spots: list[tuple[int, int]] = []
    while len(spots) < n:
        h = (
            int(rng.integers(COLUMNS[0], COLUMNS[1] + 1)),
            int(rng.integers(ROWS[0], ROWS[1] + 1)),
        )
        if all(math.dist(h, o) >= MIN_SPACING_HOLES for o in [f0, *spots]):
            spots.append(h)
    # The route visits them nearest first from F0 (a person lays a route out so, not as a
    # tangle); a path that still crosses itself is drawn again.
    holes: list[tuple[int, int]] = [f0]
    while spots:
        spots.sort(key=lambda h: math.dist(h, holes[-1]))
        holes.append(spots.pop(0))
    if _crosses_itself(holes):
        raise _Redraw
    to_f1 = math.degrees(math.atan2(holes[1][1] - f0[1], holes[1][0] - f0[0]))
    f0_yaw = float(round(to_f1 / 45.0) * 45.0 % 360.0)
    types = _fixture_types(rng, n, tier)
    # A Y-clip takes the free end, so only the last item may be one.
    types = ["u_clip" if t == "y_clip" and k < n - 1 else t for k, t in enumerate(types)]
    # Drawn apart, so the rest of a board is the same whichever end it gets.
    if end_rng.random() < END_CONNECTOR_P and types[-1] in ("peg", "c_clip"):
        types[-1] = "connector"
    fixtures: list[dict[str, object]] = [
        {"id": 0, "type": "connector", "hole": list(f0), "yaw_deg": f0_yaw}
    ]
    for k, (h, t) in enumerate(zip(holes[1:], types, strict=True), start=1):
        f: dict[str, object] = {"id": k, "type": t, "hole": list(h)}
        if t in ("u_clip", "y_clip"):
            # Slot along the path through the clip (the way a person would mount it).
            a = np.subtract(h, holes[k - 1])
            b = np.subtract(holes[k + 1], h) if k + 1 < len(holes) else a
            d = a / np.linalg.norm(a) + b / np.linalg.norm(b)
            yaw = math.degrees(math.atan2(d[1], d[0])) if np.linalg.norm(d) > 1e-6 else 0.0
            f["yaw_deg"] = float(round(yaw / 15.0) * 15.0 % 360.0)
        elif t == "c_clip":
            f["yaw_deg"] = float(rng.choice([0.0, 90.0, 180.0, 270.0]))
        elif t == "connector":
            # Its socket faces the fixture before it, where the cable comes from.
            a = np.subtract(holes[k - 1], h)
            f["yaw_deg"] = float(round(math.degrees(math.atan2(a[1], a[0])) / 45.0) * 45.0 % 360.0)
        fixtures.append(f)
    items = ["0"]
    for k in range(1, n + 1):
        t = types[k - 1]
        if t in ("u_clip", "y_clip", "connector"):
            items.append(str(k))
            continue
        a = np.subtract(holes[k], holes[k - 1])
        b = np.subtract(holes[k + 1], holes[k]) if k < n else a
        cross = float(a[0] * b[1] - a[1] * b[0])
        sign = "+" if cross < 0 else "-"  # the inside of the turn
        if rng.random() < LONG_WAY_P[tier]:
            sign = "-" if sign == "+" else "+"
        items.append(f"{sign}{k}")
    path_m = sum(math.dist(holes[k], holes[k + 1]) for k in range(n)) * _GRID.pitch_m
    cable_m = round(min(max(1.6 * path_m + 0.6, 1.2), 2.5), 1)
    return {
        "schema": "craft_ui.board/1",
        "name": f"random_t{tier}_s{seed}",
        "grid": {"nx": _GRID.nx, "ny": _GRID.ny, "pitch_m": _GRID.pitch_m},
        "placement": {"xyz_m": list(_PLACEMENT.xyz_m), "yaw_deg": _PLACEMENT.yaw_deg},
        "cable": {"length_m": cable_m, "radius_m": 0.0025},
        "fixtures": fixtures,
        "routes": {"default": ", ".join(items)},
    }


def random_board(tier: int, seed: int) -> Board:
    """A random board whose default route is in ``tier`` (1–4) and that CRAFT can plan.

    Raises:
        ParamError: a tier outside 1–4, or no such board found (should not happen).
    """
    from craft_ui.planner import build_plan_for_board, difficulty

    if tier not in ITEMS:
        raise ParamError(f"tier {tier} is not a tier; valid: 1, 2, 3, 4")
    rng = np.random.default_rng([tier, seed, 20261214])
    end_rng = np.random.default_rng([tier, seed, 20261217])
    for _ in range(MAX_TRIES):
        try:
            board = board_from_dict(_draw(rng, end_rng, tier, seed))
            route = board.route()
            d = difficulty(board, route)
            if d.tier != tier or d.turning_deg > MAX_TURNING_DEG:
                continue
            build_plan_for_board(board, route)
        except (CraftError, _Redraw):
            continue
        return board
    raise ParamError(f"no tier-{tier} board found for seed {seed} in {MAX_TRIES} draws")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m craft_ui.bench.boards", description=__doc__)
    parser.add_argument("--tier", type=int, required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True, metavar="DIR")
    args = parser.parse_args(argv)
    try:
        board = random_board(args.tier, args.seed)
        path = save_board(board, Path(args.out) / "board.json")
    except CraftError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {path}: route {board.routes['default']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
