"""What varies from one trial of a configuration to the next, as the paper's physical trials
vary: the cable's initial lay, each fixture's hole (by up to one), the gripper's friction.

A trial's perturbation is drawn from (the sweep's seed, the board, the route, the trial's
index) alone, so the same ``--seed`` gives the same trials on any machine, and the CRAFT and
baseline planners and both grippers meet the same perturbed boards and lays (paired trials).
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from typing import Any

import numpy as np

from craft_ui.board import Board, Fixture
from craft_ui.errors import BoardError, CraftError

FRICTION_SCALE_RANGE = (0.8, 1.25)
"""The gripper's jaw friction is its nominal one (CRAFT rollers 0.05, plain caging jaws 0.8)
times a factor drawn uniformly from this range."""

SHIFTS = ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))
"""A fixture stays or moves to one of its four neighbouring holes (one pitch), each alike
likely; a move the board does not allow is left out (the fixture stays)."""

SHIFT_CLEARANCE_CABLE_RADII = 4.0
"""A shifted fixture keeps at least this many cable radii between its footprint and any
other's (room for the cable to pass), or the room it had, if that was less."""


@dataclasses.dataclass(frozen=True)
class Perturbation:
    """One trial's departure from its nominal configuration.

    Attributes:
        lay_seed: seed of the cable's random initial lay (``random_cable_lay``).
        fixture_shifts: (fixture id, Δcolumn, Δrow) of every fixture that moved by one hole
            (one of :data:`SHIFTS`).
        gripper_friction_scale: factor on the gripper's nominal jaw friction.
    """

    lay_seed: int
    fixture_shifts: tuple[tuple[int, int, int], ...] = ()
    gripper_friction_scale: float = 1.0

    def to_json(self) -> dict[str, Any]:
        return {
            "lay_seed": self.lay_seed,
            "fixture_shifts": [list(s) for s in self.fixture_shifts],
            "gripper_friction_scale": self.gripper_friction_scale,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Perturbation:
        return cls(
            lay_seed=int(data["lay_seed"]),
            fixture_shifts=tuple(
                (int(a), int(b), int(c)) for a, b, c in data.get("fixture_shifts", [])
            ),
            gripper_friction_scale=float(data.get("gripper_friction_scale", 1.0)),
        )


def trial_rng(seed: int, board: str, route: str | None, trial: int) -> np.random.Generator:
    """The random stream of one trial (crc32, not ``hash``: the same in every process)."""
    tag = zlib.crc32(f"{board}|{route or 'default'}".encode())
    return np.random.default_rng([seed, tag, trial])


def draw_perturbation(
    board: Board, route: str | None, *, seed: int, trial: int, perturb: bool = True
) -> Perturbation:
    """The perturbation of trial ``trial`` of a configuration under sweep seed ``seed``.

    With ``perturb`` off only the lay varies (seed ``seed + trial``; ``--seed 0`` then gives
    the lays the bench ran before it perturbed boards).
    """
    if not perturb:
        return Perturbation(lay_seed=seed + trial)
    rng = trial_rng(seed, board.name, route, trial)
    lay_seed = int(rng.integers(0, 2**31 - 1))
    scale = float(rng.uniform(*FRICTION_SCALE_RANGE))
    wanted = [(f.id, *SHIFTS[int(rng.integers(len(SHIFTS)))]) for f in board.fixtures]
    return Perturbation(lay_seed, _allowed_shifts(board, route, wanted), round(scale, 6))


def perturbed_board(board: Board, p: Perturbation) -> Board:
    """The board with the perturbation's fixture shifts applied (validated as any board is).

    Raises:
        BoardError: a shift puts a fixture off the grid or onto another's hole.
    """
    for fid, dc, dr in p.fixture_shifts:
        board = _shifted(board, board.fixtures.by_id(fid), dc, dr)
    return board


def _shifted(board: Board, f: Fixture, dc: int, dr: int) -> Board:
    moved = f.with_(hole=(f.hole[0] + dc, f.hole[1] + dr))
    return board.with_(fixtures=board.fixtures.replace(moved))


def _allowed_shifts(
    board: Board, route: str | None, wanted: list[tuple[int, int, int]]
) -> tuple[tuple[int, int, int], ...]:
    """The wanted shifts the board allows, taken one fixture at a time in id order: a shift
    is kept when the board stays valid (on the grid, one fixture per hole), the fixture keeps
    its room from the others, and the CRAFT planner still plans the route with every step
    in reach (so a shift never turns a configuration into one the robot cannot reach)."""
    from craft_ui.planner import build_plan_for_board

    kept: list[tuple[int, int, int]] = []
    current = board
    for fid, dc, dr in wanted:
        if dc == 0 and dr == 0:
            continue
        f = current.fixtures.by_id(fid)
        try:
            candidate = _shifted(current, f, dc, dr)
        except BoardError:
            continue
        if not _keeps_room(current, candidate, fid):
            continue
        try:
            plan = build_plan_for_board(candidate, candidate.route(route))
        except CraftError:
            continue
        if not all(candidate.in_reach(s.pose.xyz) for s in plan.steps):
            continue
        kept.append((fid, dc, dr))
        current = candidate
    return tuple(kept)


def _keeps_room(before: Board, after: Board, fid: int) -> bool:
    min_gap = SHIFT_CLEARANCE_CABLE_RADII * before.cable.radius_m
    for other in after.fixtures:
        if other.id == fid:
            continue
        reach = after.geometry_of(fid).radius_m + after.geometry_of(other.id).radius_m
        gap_after = math.dist(after.xy_of(fid), after.xy_of(other.id)) - reach
        gap_before = math.dist(before.xy_of(fid), before.xy_of(other.id)) - reach
        if gap_after < min(min_gap, gap_before) - 1e-9:
            return False
    return True
