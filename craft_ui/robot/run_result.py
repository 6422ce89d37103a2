"""The result of one run through the runner (:mod:`craft_ui.robot.runner`): what
``craft-ui sim --json``, ``craft-ui run --json`` and the bench's trials report, written by one
:meth:`RunResult.to_json`."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from craft_ui.robot.failure import FailureCategory, FailureFacts, FailureStage, classify_failure
from craft_ui.robot.supervisor import SupervisorState


@dataclasses.dataclass(frozen=True)
class RunResult:
    """The outcome of one run (the ``craft-ui sim --json`` and ``craft-ui run --json``
    object, :meth:`to_json`).

    Attributes:
        routed: per route item after F0: its routed check; None where the item was reached
            but nothing could look; False for items the run did not reach (the paper's
            protocol: none after the first failure).
        completion_ratio: routed items up to the first failure, over the items after F0;
            None when an item before the first failure was reached but nothing could look.
        execution_time_s: robot time from the first step to the end (simulated time in
            sim), the looks' waits included; the steps' own time where the backend's clock
            cannot be read.
        wall_time_s: wall-clock time from the first step to the end.
        failure: why the run ended early (failed, stopped), or None.
        failure_category: the kind of that failure (:mod:`craft_ui.robot.failure`), or None.
        steps_done: steps that ran to the end.
        steps_total: steps in the plan (as replanned).
        state: the supervisor's final state.
        fault: the controller's fault, when the backend reports one (a real robot).
        ready_s: robot time of the move to the ready pose before the plan (0 if none).
        cpu_time_s: CPU time of this process from the first step to the end (on a shared
            machine the wall time also counts waiting for a core).
    """

    routed: tuple[bool | None, ...]
    completion_ratio: float | None
    execution_time_s: float
    wall_time_s: float
    failure: str | None
    failure_category: FailureCategory | None
    steps_done: int
    steps_total: int
    state: SupervisorState
    fault: str | None = None
    ready_s: float = 0.0
    cpu_time_s: float = 0.0

    def to_json(self, *, steps: bool = True) -> dict[str, Any]:
        """The JSON object (docs/contracts.md): ``craft-ui run --json``'s, or without
        ``steps_done`` and ``steps_total`` (``steps=False``) ``craft-ui sim --json``'s."""
        out: dict[str, Any] = {
            "routed": list(self.routed),
            "completion_ratio": self.completion_ratio,
            "execution_time_s": self.execution_time_s,
            "wall_time_s": self.wall_time_s,
            "failure": self.failure,
            "failure_category": self.failure_category,
        }
        if steps:
            out["steps_done"] = self.steps_done
            out["steps_total"] = self.steps_total
        return out


def run_failure_category(
    routed: Sequence[bool | None], failure: str | None, state: SupervisorState
) -> FailureCategory | None:
    """The category of a run that ended early, from the supervisor's per-item checks
    (``item_routed``: False where a routed check failed, None where none was made): a check
    that came back False is where it stopped, otherwise a step (STOP counts as stopped)."""
    if failure is None:
        return None
    stage = FailureStage.CHECK if False in routed else FailureStage.STEP
    return classify_failure(FailureFacts(stage, failure, state is SupervisorState.STOPPED))


def completion_ratio(routed: Sequence[bool | None]) -> float | None:
    """Routed items up to the first that is not, over the items after F0 (the paper's
    protocol); None where an item before it was reached but nothing could look."""
    ok = 0
    for r in routed:
        if r is None:
            return None
        if not r:
            break
        ok += 1
    return ok / len(routed) if routed else 0.0
