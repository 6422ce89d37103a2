"""The tunnel's symmetric yaw: of a yaw and its half turn, the one nearest a reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from craft_ui.geometry import wrap_pi
from craft_ui.robot.sim.yaw import nearest_equivalent_yaw


@pytest.mark.parametrize("reference", [-7.0, -math.pi, -0.3, 0.0, 1.2, math.pi, 9.5])
def test_the_nearest_equivalent_yaw_is_the_yaw_or_its_half_turn_within_a_quarter_turn(
    reference: float,
) -> None:
    for yaw in np.linspace(-2.0 * math.pi, 2.0 * math.pi, 97):
        near = nearest_equivalent_yaw(float(yaw), reference)
        assert abs(near - reference) <= math.pi / 2 + 1e-12
        # The same jaws' direction: a whole number of half turns from the yaw.
        assert abs(wrap_pi(2.0 * (near - yaw))) < 1e-9


def test_the_nearest_equivalent_yaw_keeps_a_yaw_already_near() -> None:
    assert nearest_equivalent_yaw(0.4, 0.1) == pytest.approx(0.4)
    assert nearest_equivalent_yaw(0.4 + math.pi, 0.1) == pytest.approx(0.4)
    assert nearest_equivalent_yaw(0.4 - 2.0 * math.pi, 0.1) == pytest.approx(0.4)
