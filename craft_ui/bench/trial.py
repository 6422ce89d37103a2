"""One benchmark trial: a :class:`TrialSpec` in, a :class:`TrialResult` out.

:func:`run_trial` is the one place the bench runs the robot: it draws the trial's
perturbation, applies it to the board and runs the route in simulation through the one
runner (:mod:`craft_ui.robot.runner`, as ``craft-ui sim`` does). Everything else in the
bench (sweeps, executors, results files, reports) sees only specs and results, so a test
can inject a cheap trial function at this seam.
"""

from __future__ import annotations

import dataclasses
import functools
import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from craft_ui.bench.perturb import Perturbation, draw_perturbation, perturbed_board
from craft_ui.board import Board
from craft_ui.errors import CraftError
from craft_ui.robot.failure import FailureCategory, FailureFacts, FailureStage, classify_failure

if TYPE_CHECKING:
    from craft_ui.robot.sim.harness import LookMode

RANDOM_PREFIX = "random_t"
"""Names of drawn boards: ``random_t{tier}_s{seed}`` (what ``random_board`` names them)."""


@dataclasses.dataclass(frozen=True)
class TrialSpec:
    """What to run: one trial of one configuration with one planner and gripper.

    Attributes:
        board: a ``static_boards/`` name, or ``random_t{tier}_s{k}`` for a drawn board.
        route: route text or name on the board; None for its default route.
        tier: the configuration's tier (eq. 8 on the nominal board).
        score: the configuration's difficulty S (nominal board).
        planner: ``craft`` or ``baseline``.
        gripper: ``craft`` or ``caging``.
        trial: index of this trial of the configuration (0, 1, …).
        seed: the sweep's seed; with ``trial`` it fixes the perturbation.
        perturb: whether fixtures and friction are perturbed (the lay always varies).
        look: how the simulator looks at the cable: ``image`` (traced overhead images, as
            on a real board) or ``truth`` (its own cable, a diagnostic);
            :mod:`craft_ui.robot.sim.harness`.
    """

    board: str
    route: str | None
    tier: int
    score: float
    planner: str
    gripper: str
    trial: int
    seed: int
    perturb: bool = True
    look: LookMode = "image"

    @property
    def key(self) -> str:
        """Identifies the trial within a sweep (what resuming matches on)."""
        return f"{self.board}|{self.route or 'default'}|{self.planner}|{self.gripper}|{self.trial}"

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> TrialSpec:
        # Lines written before the look was recorded ran with the simulator's own cable.
        data = {"look": "truth", **data}
        return cls(**{f.name: data[f.name] for f in dataclasses.fields(cls)})


@dataclasses.dataclass(frozen=True)
class TrialResult:
    """What a trial gave (one line of ``results.jsonl``).

    Attributes:
        spec: the trial that was run.
        perturbation: what was varied.
        completion_ratio: routed items up to the first failure over the items after F0.
        routed: per item after F0, whether it was routed (the paper's protocol: none after
            the first failure).
        failure_category: why it stopped, or None (the run's own category,
            :mod:`craft_ui.robot.failure`).
        failure_reason: the failure text, or None.
        execution_time_s: simulated robot time of the execution.
        wall_time_s: wall-clock time of the whole trial (scene, planning and execution).
        execution_wall_time_s: wall-clock time of the execution alone.
        cpu_time_s: CPU time of the execution.
        physics_steps: simulation steps of the model's timestep the execution spans (its
            robot time over the timestep; where a taut cage steps at half length, those
            periods' extra steps are not counted).
        version: the package version that ran it.
        commit: the git commit it ran from (``-dirty`` when modified), or None.
    """

    spec: TrialSpec
    perturbation: Perturbation
    completion_ratio: float
    routed: tuple[bool, ...]
    failure_category: FailureCategory | None
    failure_reason: str | None
    execution_time_s: float
    wall_time_s: float
    execution_wall_time_s: float = 0.0
    cpu_time_s: float = 0.0
    physics_steps: int = 0
    version: str = ""
    commit: str | None = None

    @property
    def key(self) -> str:
        return self.spec.key

    @property
    def routed_items(self) -> int:
        return sum(self.routed)

    @property
    def complete(self) -> bool:
        return self.completion_ratio >= 1.0 - 1e-9

    def to_json(self) -> dict[str, Any]:
        return {
            "key": self.key,
            **self.spec.to_json(),
            "perturbation": self.perturbation.to_json(),
            "completion_ratio": self.completion_ratio,
            "routed": list(self.routed),
            "routed_items": self.routed_items,
            "n_items": len(self.routed),
            "failure_category": self.failure_category.value if self.failure_category else None,
            "failure_reason": self.failure_reason,
            "execution_time_s": self.execution_time_s,
            "wall_time_s": self.wall_time_s,
            "execution_wall_time_s": self.execution_wall_time_s,
            "cpu_time_s": self.cpu_time_s,
            "physics_steps": self.physics_steps,
            "version": self.version,
            "commit": self.commit,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> TrialResult:
        cat = data.get("failure_category")
        return cls(
            spec=TrialSpec.from_json(data),
            perturbation=Perturbation.from_json(data["perturbation"]),
            completion_ratio=float(data["completion_ratio"]),
            routed=tuple(bool(x) for x in data["routed"]),
            failure_category=FailureCategory(cat) if cat else None,
            failure_reason=data.get("failure_reason"),
            execution_time_s=float(data["execution_time_s"]),
            wall_time_s=float(data["wall_time_s"]),
            execution_wall_time_s=float(data.get("execution_wall_time_s", 0.0)),
            cpu_time_s=float(data.get("cpu_time_s", 0.0)),
            physics_steps=int(data.get("physics_steps", 0)),
            version=str(data.get("version", "")),
            commit=data.get("commit"),
        )


TrialFn = Callable[[TrialSpec], TrialResult]
"""The seam: anything that turns a spec into a result (a test passes a cheap one)."""


def board_of(name: str) -> Board:
    """The nominal board of a configuration name (drawn again for ``random_t…`` names)."""
    from craft_ui.bench.boards import random_board
    from craft_ui.board import load_board

    if name.startswith(RANDOM_PREFIX):
        tier, seed = name[len(RANDOM_PREFIX) :].split("_s")
        return random_board(int(tier), int(seed))
    return load_board(name)


@functools.cache
def code_version() -> tuple[str, str | None]:
    """(package version, git commit or None) of the code this process runs."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        pkg = version("craft_ui")
    except PackageNotFoundError:
        pkg = "unknown"
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "describe", "--always", "--dirty", "--abbrev=12"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return pkg, commit or None


def run_trial(spec: TrialSpec) -> TrialResult:
    """Run one trial in simulation through the one runner, as ``craft-ui sim`` runs a board
    (:func:`craft_ui.robot.sim.harness.simulate`, with the spec's looks), its failure
    category the run's own.

    A board, route or plan the trial cannot run is a failed trial (classified as a planning
    failure), not an error: a sweep of hundreds of trials goes on past one that cannot start.
    """
    from craft_ui.robot.sim.config import SimConfig
    from craft_ui.robot.sim.harness import simulate

    version, commit = code_version()
    wall0 = time.perf_counter()
    n_items = 0
    p = Perturbation(lay_seed=spec.seed + spec.trial)
    try:
        nominal = board_of(spec.board)
        n_items = len(nominal.route(spec.route)) - 1
        p = draw_perturbation(
            nominal, spec.route, seed=spec.seed, trial=spec.trial, perturb=spec.perturb
        )
        board = perturbed_board(nominal, p)
        config = SimConfig(gripper_friction_scale=p.gripper_friction_scale)
        run = simulate(
            board,
            spec.route,
            planner=spec.planner,
            seed=p.lay_seed,
            gripper=spec.gripper,
            config=config,
            look=spec.look,
        )
    except CraftError as err:
        reason = " ".join(str(err).split())
        return TrialResult(
            spec,
            p,
            0.0,
            (False,) * n_items,
            classify_failure(FailureFacts(FailureStage.PLAN, reason)),
            reason,
            0.0,
            time.perf_counter() - wall0,
            version=version,
            commit=commit,
        )
    # The simulator checks every item it reaches, so the ratio is known (None: nothing looked).
    ratio = run.completion_ratio or 0.0
    reason, category = run.failure, run.failure_category
    if reason is None and ratio < 1.0:
        reason, category = "the route ended with items not routed", FailureCategory.NOT_ROUTED
    return TrialResult(
        spec,
        p,
        ratio,
        tuple(r is True for r in run.routed),
        category,
        reason,
        run.execution_time_s,
        time.perf_counter() - wall0,
        execution_wall_time_s=run.wall_time_s,
        cpu_time_s=run.cpu_time_s,
        physics_steps=round(run.execution_time_s / config.timestep_s),
        version=version,
        commit=commit,
    )
