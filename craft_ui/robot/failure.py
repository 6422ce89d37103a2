"""Why a routing run failed, in the paper's terms (Fig. 8): one :class:`FailureCategory` per
failed run, assigned by :func:`classify_failure` from what the runner and the backend report.

The runner knows *where* the run stopped (:class:`FailureStage`: planning, a look at the
cable, a step, an item's routed check), which decides most runs without reading any text: a
failed routed check is an item not routed, a failed look is perception lost. Within a step
(and a planning error) only the backend's one-line reason says what happened, so those are
classified by the rules in :data:`_TEXT_RULES`, first match wins, each tested on the messages
the backends write. A reason no rule knows is ``other``: a new failure mode shows up in the
counts instead of being filed under a wrong name.
"""

from __future__ import annotations

import enum
import re
from typing import NamedTuple


class FailureCategory(enum.StrEnum):
    """The kinds of failure a run is counted under (the paper's Fig. 8, and those only a
    simulated or camera-driven run can name)."""

    CAUGHT = "caught_on_fixture"
    """The cable snagged on a fixture, holding the gripper or the cable back."""
    DROPPED = "dropped"
    """A gripper that held the cable lost it."""
    GRASP = "wrong_or_empty_grasp"
    """A grasp closed on nothing, or on the cable somewhere other than where it was meant."""
    UNREACHABLE = "unreachable_or_joint_limit"
    """A waypoint out of an arm's reach, or a path that ran an arm into a joint limit."""
    PERCEPTION = "perception_lost"
    """A look at the cable failed: no trace, or no grasp point found on it."""
    NOT_ROUTED = "not_routed"
    """Every step ran, but an item's routed check failed (wrong side, too little wrap, not
    seated)."""
    OTHER = "other"
    """Anything else (stopped by the operator, an internal error, an unknown reason)."""

    @property
    def label(self) -> str:
        """The category in words, as a report or the operator reads it."""
        return self.value.replace("_", " ").replace("on fixture", "on a fixture")


class FailureStage(enum.StrEnum):
    """Where in a run the failure happened."""

    PLAN = "plan"
    """Planning (or planning again from a newer view of the cable)."""
    LOOK = "look"
    """A look at the cable before a grasp (render or photo, trace, grasp point)."""
    STEP = "step"
    """The backend executing a step."""
    CHECK = "check"
    """An item's routed check after its last step."""


class FailureFacts(NamedTuple):
    """What a runner knows of a failure.

    Attributes:
        stage: where the run stopped.
        reason: the one-line reason (the backend's step failure, the check's detail, the
            planner's or the tracer's error).
        stopped: the operator (or STOP) interrupted the step.
    """

    stage: FailureStage
    reason: str
    stopped: bool = False


_TEXT_RULES: tuple[tuple[re.Pattern[str], FailureCategory], ...] = tuple(
    (re.compile(pattern, re.IGNORECASE), category)
    for pattern, category in (
        # The cable held back by a fixture (tangled, hooked): before "dropped", since a
        # snag that pulls the cable out of the jaws is the snag's fault.
        (r"\b(caught|catch(es)?|snag(ged|s)?|hooked|tangled)\b on", FailureCategory.CAUGHT),
        (r"dropped the cable|lost the cable|slipped out", FailureCategory.DROPPED),
        (
            r"closed on nothing|no cable in its jaws|no free cable vertex|"
            r"from its free end is .* from where the plan expects it|wrong grasp|"
            r"grasp(ed)? the wrong",
            FailureCategory.GRASP,
        ),
        (
            r"joint \S+ (and joint \S+ )?at (its|their) limits?|cannot follow the path|"
            r"out of the (left|right) arm's reach|outside the (robot's|(left|right) arm's) reach|outside the workspace|"
            r"\bIK\b|unreachable|leaves the robot's reach|joint limit",
            FailureCategory.UNREACHABLE,
        ),
        (
            r"\b(trac(e|ed|ing)|look(ed)?|perception|not (seen|visible)|no cable pixel)\b",
            FailureCategory.PERCEPTION,
        ),
        (
            r"not routed|wrong side|sweeps only|without touching|not seated|"
            r"does not come near|not in the socket",
            FailureCategory.NOT_ROUTED,
        ),
    )
)


def classify_reason(reason: str) -> FailureCategory:
    """The category of a one-line failure reason by :data:`_TEXT_RULES` (``other`` where no
    rule matches)."""
    for pattern, category in _TEXT_RULES:
        if pattern.search(reason):
            return category
    return FailureCategory.OTHER


def classify_failure(facts: FailureFacts) -> FailureCategory:
    """The one category of a failed run.

    The stage decides where it can: STOP is ``other``; a failed look is perception lost; a
    routed check that failed is an item not routed unless its detail says the cable caught
    on another fixture. A step or planning failure is classified by its reason's text, except
    that a step's reason never reads as perception lost (a step does not look) and a
    planning error never as an item not routed (nothing was routed by it); a planning error
    about the traced cable is perception's.
    """
    if facts.stopped:
        return FailureCategory.OTHER
    if facts.stage is FailureStage.LOOK:
        return FailureCategory.PERCEPTION
    category = classify_reason(facts.reason)
    if facts.stage is FailureStage.CHECK:
        return category if category is FailureCategory.CAUGHT else FailureCategory.NOT_ROUTED
    if facts.stage is FailureStage.STEP and category is FailureCategory.PERCEPTION:
        return FailureCategory.OTHER
    if facts.stage is FailureStage.PLAN and category is FailureCategory.NOT_ROUTED:
        return FailureCategory.OTHER
    return category
