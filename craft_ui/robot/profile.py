"""The minimum-jerk time profile both backends lay over their motions."""

from __future__ import annotations

from typing import overload

import numpy as np
import numpy.typing as npt

MIN_JERK_PEAK_TO_MEAN = 1.875
"""The minimum-jerk profile's peak rate over its mean rate (its slope at s = ½)."""


@overload
def min_jerk(s: float) -> float: ...
@overload
def min_jerk(s: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
def min_jerk(s: float | npt.NDArray[np.float64]) -> float | npt.NDArray[np.float64]:
    """The minimum-jerk profile 10s³ − 15s⁴ + 6s⁵, ``s`` clamped to [0, 1] (a number or an
    array of them)."""
    if isinstance(s, np.ndarray):
        u = np.clip(s, 0.0, 1.0)
        return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
    u = min(max(s, 0.0), 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
