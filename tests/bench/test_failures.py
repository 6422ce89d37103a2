"""The bench's reading of a failure text: each text the simulator writes falls in the
category a person reading it would give."""

from __future__ import annotations

import pytest

from craft_ui.bench.failures import FailureCategory, classify_failure

C = FailureCategory


@pytest.mark.parametrize(
    ("reason", "category"),
    [
        ("step 12 (right arm, G2): the right gripper dropped the cable", C.DROPPED),
        (
            "step 4 (left arm, G1): the gripper closed on nothing: no cable in its jaws at (0.210, 0.130) m",
            C.GRASP,
        ),
        (
            "step 30 (right arm, fetch): the cable 0.05 m from its free end is 0.09 m from where the "
            "plan expects it (0.300, 0.200) m, beyond the 0.06 m searched",
            C.GRASP,
        ),
        ("step 5 (left arm, G1): no free cable vertex to pinch", C.GRASP),
        (
            "step 9 (right arm, G1): target (0.500, 0.100, 0.050) m is out of the right arm's reach "
            "(IK error 12.0 mm, 3.0°)",
            C.UNREACHABLE,
        ),
        (
            "step 9 (left arm, G1): the left arm cannot follow the path (joint 7 at its limit; TCP "
            "40 mm off its command, tool yaw +419°)",
            C.UNREACHABLE,
        ),
        (
            "step 2 (left arm, G1): target (0.9, 0.1, 0.0) m (board frame) is outside the workspace",
            C.UNREACHABLE,
        ),
        (
            "item 3 (fixture 3) not routed: the cable passes the fixture on the wrong side",
            C.NOT_ROUTED,
        ),
        (
            "item 2 (fixture 5) not routed: the cable rests on top of the walls, not in the slot",
            C.NOT_ROUTED,
        ),
        ("item 4 (fixture 4) not routed: the cable caught on fixture 3", C.CAUGHT),
        (
            "item 6: planning the free end from the cable as it lies: the trace was lost at 0.4 m",
            C.PERCEPTION,
        ),
        ("the route ended with items not routed", C.NOT_ROUTED),
        ("the scene of board 'x' does not compile: bad XML", C.OTHER),
    ],
)
def test_a_failure_text_gets_its_category(reason: str, category: FailureCategory) -> None:
    assert classify_failure(reason) is category


def test_a_run_that_did_not_fail_has_no_category() -> None:
    assert classify_failure(None) is None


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
