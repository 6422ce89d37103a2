"""A sweep: which configurations, planners, grippers and trials a bench run holds.

Configurations are the ``static_boards/`` boards whose default route falls in each asked
tier (eq. 8), the first ``configs`` of them per tier, or ``random`` boards per tier drawn by
:func:`craft_ui.bench.boards.random_board` (boards not in the repository, as the paper
samples its configurations). Every configuration runs ``trials`` trials with every planner
and gripper; trial k of a configuration meets the same perturbation whichever planner and
gripper run it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from craft_ui.bench.trial import TrialSpec
from craft_ui.errors import ParamError

if TYPE_CHECKING:
    from craft_ui.robot.sim.harness import LookMode

PLANNERS = ("craft", "baseline")
GRIPPERS = ("craft", "caging")
LOOKS = ("image", "truth")
CONFIG_SCHEMA = "craft_ui.bench/1"


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """What a sweep runs (``config.json``; a results folder holds one)."""

    tiers: tuple[int, ...]
    configs: int
    random: int
    trials: int
    planners: tuple[str, ...]
    grippers: tuple[str, ...]
    seed: int
    perturb: bool = True
    first_board_seed: int = 0
    """Drawn boards are seeds ``first_board_seed`` … ``+ random - 1`` of each tier: a range
    not looked at while developing gives figures on boards the code was never fitted to."""
    look: LookMode = "image"
    """How the simulator looks at the cable (``craft-ui sim --look``): ``image`` as on a real
    board, or ``truth``, its own cable (a diagnostic)."""

    def __post_init__(self) -> None:
        if not self.tiers or any(t not in (1, 2, 3, 4) for t in self.tiers):
            raise ParamError("--tiers: give tiers from 1, 2, 3, 4 (e.g. --tiers 1,2)")
        if self.configs < 1 or self.trials < 1:
            raise ParamError("--configs and --trials must be at least 1")
        if self.random < 0:
            raise ParamError("--random must be at least 1 (or left out for the static boards)")
        if not self.planners or any(p not in PLANNERS for p in self.planners):
            raise ParamError(f"--planner: valid options: {', '.join(PLANNERS)}")
        if not self.grippers or any(g not in GRIPPERS for g in self.grippers):
            raise ParamError(f"--gripper: valid options: {', '.join(GRIPPERS)}")
        if self.seed < 0:
            raise ParamError(f"--seed: {self.seed} is negative; give 0 or more")
        if self.first_board_seed < 0:
            raise ParamError(f"--board-seed: {self.first_board_seed} is negative; give 0 or more")
        if self.first_board_seed and not self.random:
            raise ParamError("--board-seed picks drawn boards: give --random K with it")
        if self.look not in LOOKS:
            raise ParamError(f"--look: valid options: {', '.join(LOOKS)}")

    def to_json(self) -> dict[str, Any]:
        # What the trials depend on, nothing about how they are run (workers, executor).
        d = dataclasses.asdict(self)
        if not d["first_board_seed"]:
            del d["first_board_seed"]  # folders written before the option resume as they were
        if d["look"] == "truth":
            del d["look"]  # folders written before the option looked at the simulator's cable
        return {
            "schema": CONFIG_SCHEMA,
            **{k: list(v) if isinstance(v, tuple) else v for k, v in d.items()},
        }


def split_names(text: str, valid: Sequence[str], what: str) -> tuple[str, ...]:
    """Comma-separated names, each one of ``valid``, in the order given, without repeats."""
    items: list[str] = []
    for t in (t.strip() for t in text.split(",")):
        if not t:
            continue
        if t not in valid:
            raise ParamError(f"--{what}: {t!r} is not valid; valid options: {', '.join(valid)}")
        if t not in items:
            items.append(t)
    if not items:
        raise ParamError(f"--{what}: give at least one of {', '.join(valid)}")
    return tuple(items)


def parse_tiers(text: str) -> tuple[int, ...]:
    out: set[int] = set()
    for t in (t.strip() for t in text.split(",")):
        if not t:
            continue
        if t not in ("1", "2", "3", "4"):
            raise ParamError(f"--tiers: {t!r} is not a tier; valid: 1, 2, 3, 4 (e.g. --tiers 1,2)")
        out.add(int(t))
    if not out:
        raise ParamError("--tiers: give at least one tier, e.g. --tiers 1,2,3,4")
    return tuple(sorted(out))


def select_boards(tiers: Sequence[int], configs: int) -> list[tuple[str, int, float]]:
    """(board name, tier, score) of the first ``configs`` static boards in each tier."""
    from craft_ui.board import load_board, static_board_names
    from craft_ui.planner import difficulty

    by_tier: dict[int, list[tuple[str, int, float]]] = {t: [] for t in tiers}
    for name in static_board_names():
        board = load_board(name)
        if "default" not in board.routes:
            continue
        d = difficulty(board, board.route())
        if d.tier in by_tier and len(by_tier[d.tier]) < configs:
            by_tier[d.tier].append((name, d.tier, d.score))
    return [b for t in tiers for b in by_tier[t]]


def random_boards(
    tiers: Sequence[int], configs: int, first_seed: int = 0
) -> list[tuple[str, int, float]]:
    """(board name, tier, score) of ``configs`` drawn boards per tier, seeds from ``first_seed``."""
    from craft_ui.bench.boards import random_board
    from craft_ui.planner import difficulty

    out: list[tuple[str, int, float]] = []
    for t in tiers:
        for k in range(first_seed, first_seed + configs):
            board = random_board(t, k)
            out.append((board.name, t, difficulty(board, board.route()).score))
    return out


def trial_specs(config: SweepConfig) -> list[TrialSpec]:
    """Every trial of the sweep, configuration by configuration.

    Raises:
        ParamError: no static board in the asked tiers.
    """
    boards = (
        random_boards(config.tiers, config.random, config.first_board_seed)
        if config.random
        else select_boards(config.tiers, config.configs)
    )
    if not boards:
        tiers = ",".join(map(str, config.tiers))
        raise ParamError(f"no static board has a default route in tiers {tiers}; try --random 2")
    return [
        TrialSpec(
            name, None, tier, score, planner, gripper, k, config.seed, config.perturb, config.look
        )
        for name, tier, score in boards
        for k in range(config.trials)
        for planner in config.planners
        for gripper in config.grippers
    ]


def longest_first(specs: Sequence[TrialSpec]) -> list[TrialSpec]:
    """The specs in the order to hand them out: higher tiers and CRAFT (which routes
    further, so runs longer) first, so no long trial is left alone at the end of a sweep."""
    return sorted(specs, key=lambda s: (-s.tier, s.planner != "craft", s.gripper != "craft"))
