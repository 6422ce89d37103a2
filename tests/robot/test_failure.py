"""The failure taxonomy: every reason the backends and the runner write falls in one category."""

from __future__ import annotations

import pytest

from craft_ui.robot.failure import (
    FailureCategory,
    FailureFacts,
    FailureStage,
    classify_failure,
    classify_reason,
)

C = FailureCategory

# Reasons as the simulated backend and the runner write them (first failures of drawn boards).
STEP_REASONS = [
    ("step 6 (left arm, GF): the left gripper dropped the cable", C.DROPPED),
    (
        "step 31 (right arm, Gt3): the gripper closed on nothing: no cable in its jaws at "
        "(0.112, 0.205) m",
        C.GRASP,
    ),
    ("step 4 (left arm, G0): no free cable vertex to pinch", C.GRASP),
    (
        "step 40 (left arm, end): the cable 0.03 m from its free end is 0.21 m from where the "
        "plan expects it (0.101, 0.300) m, beyond the 0.10 m searched",
        C.GRASP,
    ),
    (
        "step 18 (right arm, G5): the right arm cannot follow the path (joint 6 and joint 7 "
        "at their limits; TCP 23 mm off its command, tool yaw +212°)",
        C.UNREACHABLE,
    ),
    (
        "step 9 (left arm, pull): the left arm cannot follow the path (out of reach or at a "
        "singularity; TCP 12 mm off its command, tool yaw -40°)",
        C.UNREACHABLE,
    ),
    (
        "step 2 (right arm, G1): target (0.300, 0.120, 0.030) m is out of the right arm's "
        "reach (IK error 14.0 mm, 3.1°)",
        C.UNREACHABLE,
    ),
    (
        "step 2 (right arm, G1): target (0.300, 0.120, 0.030) m (board frame) is outside the "
        "workspace",
        C.UNREACHABLE,
    ),
    ("step 7 (left arm, G2): the cable caught on fixture 3 and tore out of the cage", C.CAUGHT),
    ("internal error in the backend: KeyError('x')", C.OTHER),
]


@pytest.mark.parametrize(("reason", "category"), STEP_REASONS)
def test_step_reasons(reason: str, category: FailureCategory) -> None:
    assert classify_failure(FailureFacts(FailureStage.STEP, reason)) is category


@pytest.mark.parametrize(
    "detail",
    [
        "the cable sweeps only 32° around the fixture",
        "the cable passes the fixture on the wrong side",
        "the cable passes the fixture without touching it (26 mm away)",
        "the cable does not come near the fixture",
        "the cable is not seated in the slot: 6.6 mm outside it",
        # A check's detail that happens to mention a grasp or a limit is still a check.
        "the cable dropped out of the slot",
    ],
)
def test_a_failed_check_is_not_routed(detail: str) -> None:
    facts = FailureFacts(FailureStage.CHECK, f"item 2 (fixture 4) not routed: {detail}")
    assert classify_failure(facts) is C.NOT_ROUTED


def test_a_check_that_names_a_snag_is_caught() -> None:
    facts = FailureFacts(
        FailureStage.CHECK, "item 3 (fixture 2) not routed: the cable is caught on fixture 5"
    )
    assert classify_failure(facts) is C.CAUGHT


def test_the_stage_decides_over_the_text() -> None:
    # A failed look is perception lost whatever its message says.
    look = FailureFacts(FailureStage.LOOK, "no cable in the image near the grasp point")
    assert classify_failure(look) is C.PERCEPTION
    # STOP is not a failure of the method.
    stopped = FailureFacts(FailureStage.STEP, "stopped", stopped=True)
    assert classify_failure(stopped) is C.OTHER
    # A step does not look: a reason that mentions a trace is not perception's.
    assert classify_failure(FailureFacts(FailureStage.STEP, "traced badly")) is C.OTHER


def test_planning_errors() -> None:
    reach = (
        "item 5: planning the free end from the cable as it lies: fixture 5 (connector, route "
        "item 5): the left gripper's end waypoint (0.4, 0.1, 0.05) m is outside the robot's "
        "reach; move the fixture away from the edge of the reach envelope"
    )
    assert classify_failure(FailureFacts(FailureStage.PLAN, reach)) is C.UNREACHABLE
    # The planner checks each waypoint against the arm that takes it, at its jaws' yaw.
    per_arm = (
        "fixture 1 (U-clip, route item 1): the left gripper's G0 waypoint (0.310, 0.078, "
        "0.038) m is outside the left arm's reach with the jaws at 9°; move the fixture"
    )
    assert classify_failure(FailureFacts(FailureStage.PLAN, per_arm)) is C.UNREACHABLE
    short = "G_L grasps the cable 0.900 m from F0, but the traced cable is only 0.400 m long"
    assert classify_failure(FailureFacts(FailureStage.PLAN, short)) is C.PERCEPTION
    assert classify_failure(FailureFacts(FailureStage.PLAN, "not routed")) is C.OTHER


def test_unknown_reasons_are_other() -> None:
    assert classify_reason("something new went wrong") is C.OTHER
    assert classify_reason("") is C.OTHER


def test_every_category_has_a_distinct_json_value() -> None:
    values = [c.value for c in FailureCategory]
    assert len(set(values)) == len(values) == 7
