"""The free-end grasp where the cable's end has come to rest beyond the arm's reach."""

from __future__ import annotations

import numpy as np
import pytest

from craft_ui.robot.sim.grasp import END_BACK_STEP_M, end_grasp_point


def _straight_cable(length_m: float = 0.6) -> np.ndarray:
    """A cable along +x at rest on the board, its free end (the last vertex) at x = length."""
    x = np.linspace(0.0, length_m, 121)
    return np.stack([x, np.zeros_like(x), np.full_like(x, 0.002)], axis=1)


def test_an_end_out_of_reach_is_taken_further_in_at_the_first_point_the_arm_reaches() -> None:
    cable = _straight_cable()
    expected = np.array([0.55, 0.0, 0.002])
    reach_x_m = 0.47

    target, yaw = end_grasp_point(
        cable, expected, 0.05, capture_m=0.004, reaches=lambda t, _y: float(t[0]) <= reach_x_m
    )

    assert target[0] <= reach_x_m
    assert target[0] == pytest.approx(reach_x_m, abs=END_BACK_STEP_M)
    assert yaw == pytest.approx(0.0, abs=1e-6)  # still pointing toward the end


def test_an_end_in_reach_is_taken_where_the_plan_says() -> None:
    cable = _straight_cable()
    target, _ = end_grasp_point(
        cable, np.array([0.55, 0.0, 0.002]), 0.05, capture_m=0.004, reaches=lambda _t, _y: True
    )
    assert target[0] == pytest.approx(0.55, abs=1e-6)
