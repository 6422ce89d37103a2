"""The paper's failure modes (Sec. V-3, Fig. 8) beside the run's own failure categories
(:class:`craft_ui.robot.failure.FailureCategory`, which every simulated run reports)."""

from __future__ import annotations

from craft_ui.robot.failure import FailureCategory

PAPER_FIG8 = {
    FailureCategory.CAUGHT: "the cable tail gets tangled in the fixtures",
    FailureCategory.DROPPED: "the low-friction caging gripper drops the cable",
    FailureCategory.GRASP: "the grasp point is not identified correctly (bimanual)",
}
"""The three CRAFT failure modes the paper names (Sec. V-3, Fig. 8), by our category."""
