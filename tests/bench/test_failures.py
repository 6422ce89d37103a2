"""The bench counts failures under the run's own categories (craft_ui.robot.failure), beside
the failure modes the paper names."""

from __future__ import annotations

from craft_ui.bench.failures import PAPER_FIG8
from craft_ui.robot.failure import FailureCategory


def test_every_category_has_a_label_and_a_stable_value() -> None:
    assert [c.value for c in FailureCategory] == [
        "caught_on_fixture",
        "dropped",
        "wrong_or_empty_grasp",
        "unreachable_or_joint_limit",
        "perception_lost",
        "not_routed",
        "other",
    ]
    labels = [c.label for c in FailureCategory]
    assert all(labels) and len(set(labels)) == len(labels)
    assert FailureCategory.CAUGHT.label == "caught on a fixture"


def test_the_paper_s_three_failure_modes_are_ours() -> None:
    assert set(PAPER_FIG8) == {
        FailureCategory.CAUGHT,
        FailureCategory.DROPPED,
        FailureCategory.GRASP,
    }
