"""The bench's reading of why a trial stopped: one of the failure categories of DESIGN.md.

The simulated run reports its failure as text only; until the runner reports a category of
its own, :func:`classify_failure` reads one from that text. It is the bench's reading, kept
pure and in one place so that the runner's category can replace it at the trial seam
(:func:`craft_ui.bench.trial.run_trial`).
"""

from __future__ import annotations

import enum
import re


class FailureCategory(enum.StrEnum):
    """Why a trial stopped before the end of its route (the paper's Fig. 8, widened)."""

    CAUGHT = "caught_on_fixture"
    DROPPED = "dropped"
    GRASP = "wrong_or_empty_grasp"
    UNREACHABLE = "unreachable_or_joint_limit"
    PERCEPTION = "perception_lost"
    NOT_ROUTED = "not_routed"
    OTHER = "other"

    @property
    def label(self) -> str:
        return _LABELS[self]


_LABELS = {
    FailureCategory.CAUGHT: "caught on a fixture",
    FailureCategory.DROPPED: "dropped",
    FailureCategory.GRASP: "wrong or empty grasp",
    FailureCategory.UNREACHABLE: "unreachable or joint limit",
    FailureCategory.PERCEPTION: "perception lost",
    FailureCategory.NOT_ROUTED: "not routed",
    FailureCategory.OTHER: "other",
}

PAPER_FIG8 = {
    FailureCategory.CAUGHT: "the cable tail gets tangled in the fixtures",
    FailureCategory.DROPPED: "the low-friction caging gripper drops the cable",
    FailureCategory.GRASP: "the grasp point is not identified correctly (bimanual)",
}
"""The three CRAFT failure modes the paper names (Sec. V-3, Fig. 8), by our category."""

# First match wins: a routed check that fails because the cable snagged is "caught", not
# "not routed"; a free-end replan that fails because the trace was lost is "perception".
_RULES: tuple[tuple[FailureCategory, re.Pattern[str]], ...] = (
    (FailureCategory.CAUGHT, re.compile(r"caught|snag|tangle", re.I)),
    (FailureCategory.DROPPED, re.compile(r"dropped the cable|cable slipped out", re.I)),
    (
        FailureCategory.PERCEPTION,
        re.compile(r"perception|trace (is |was )?lost|lost the cable|ambiguous|not seen", re.I),
    ),
    (
        FailureCategory.GRASP,
        re.compile(
            r"closed on nothing|no cable in its jaws|no free cable vertex|"
            r"from where the plan expects it|grasp",
            re.I,
        ),
    ),
    (
        FailureCategory.UNREACHABLE,
        re.compile(
            r"out of the \w+ arm's reach|outside the workspace|at (its|their) limits?|"
            r"cannot follow the path|singularity|ik error",
            re.I,
        ),
    ),
    (FailureCategory.NOT_ROUTED, re.compile(r"not routed", re.I)),
)


def classify_failure(reason: str | None) -> FailureCategory | None:
    """The category of a failure text; None for a run that did not fail."""
    if reason is None:
        return None
    for category, pattern in _RULES:
        if pattern.search(reason):
            return category
    return FailureCategory.OTHER
