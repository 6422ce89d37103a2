"""The minimum-jerk profile both backends move with."""

from __future__ import annotations

import numpy as np
import pytest

from craft_ui.robot.profile import MIN_JERK_PEAK_TO_MEAN, min_jerk


def test_min_jerk_rises_from_rest_to_rest_and_clamps() -> None:
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == 1.0 and min_jerk(0.5) == pytest.approx(0.5)
    assert min_jerk(-0.2) == 0.0 and min_jerk(1.3) == 1.0
    s = np.linspace(0.0, 1.0, 2001)
    u = min_jerk(s)
    assert np.all(np.diff(u) >= 0.0)
    rate = np.gradient(u, s)
    assert rate[0] == pytest.approx(0.0, abs=1e-5) and rate[-1] == pytest.approx(0.0, abs=1e-5)
    assert float(np.max(rate)) == pytest.approx(MIN_JERK_PEAK_TO_MEAN, rel=1e-4)


def test_min_jerk_gives_the_same_numbers_for_an_array_and_for_each_element() -> None:
    s = np.linspace(-0.1, 1.1, 37)
    np.testing.assert_array_equal(min_jerk(s), [min_jerk(float(v)) for v in s])
