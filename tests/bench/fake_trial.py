"""A cheap, deterministic trial function for the bench's tests, injected at the trial seam
(module level, so worker processes and Ray import it by name), and a driver that runs a
sweep with it (``python -m tests.bench.fake_trial OUT``) for the kill-and-resume test."""

from __future__ import annotations

import os
import sys
import time
import zlib
from pathlib import Path

from craft_ui.bench.perturb import Perturbation
from craft_ui.bench.sweep import SweepConfig
from craft_ui.bench.trial import TrialResult, TrialSpec
from craft_ui.robot.failure import FailureCategory, classify_reason

SLEEP_ENV = "CRAFT_UI_FAKE_TRIAL_SLEEP_S"
"""Seconds each fake trial sleeps (so that a test can kill a sweep in the middle)."""

REASONS = (
    "step 7 (right arm, G1): the right gripper dropped the cable",
    "item 2 (fixture 2) not routed: the cable passes the fixture on the wrong side",
    "step 3 (left arm, G2): the gripper closed on nothing: no cable in its jaws at (0.1, 0.2) m",
    "step 9 (left arm, G1): the left arm cannot follow the path (joint 7 at its limit; TCP 40 mm off its command, tool yaw +300°)",
)


def fake_trial(spec: TrialSpec) -> TrialResult:
    """A result drawn from the spec alone: the same spec always gives the same result."""
    delay = float(os.environ.get(SLEEP_ENV, "0"))
    if delay:
        time.sleep(delay)
    h = zlib.crc32(spec.key.encode()) ^ spec.seed
    n_items = 2 + spec.tier
    better = 2 if spec.planner == "craft" else 0
    done = min(n_items, (h % (n_items + 1)) + better)
    reason = None if done == n_items else REASONS[h % len(REASONS)]
    category: FailureCategory | None = None if reason is None else classify_reason(reason)
    return TrialResult(
        spec=spec,
        perturbation=Perturbation(lay_seed=h % 1000, gripper_friction_scale=0.8 + (h % 45) / 100),
        completion_ratio=done / n_items,
        routed=tuple(k < done for k in range(n_items)),
        failure_category=category,
        failure_reason=reason,
        execution_time_s=10.0 * spec.tier + (h % 7),
        wall_time_s=1.0 + (h % 5) / 10,
        execution_wall_time_s=0.5,
        cpu_time_s=0.4,
        physics_steps=1000 + h % 100,
        version="0.1.0",
        commit="abc",
    )


SWEEP = SweepConfig(
    tiers=(1, 2, 3, 4),
    configs=2,
    random=0,
    trials=3,
    planners=("craft", "baseline"),
    grippers=("craft", "caging"),
    seed=7,
)
"""96 trials on the eight static boards."""


def main(argv: list[str]) -> int:
    from craft_ui.bench.cli import run_sweep

    run_sweep(SWEEP, Path(argv[0]), workers=int(argv[1]), progress=False, trial_fn=fake_trial)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
