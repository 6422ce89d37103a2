"""Where the walk along the skeleton starts: the cable's piece at F0's exit."""

from __future__ import annotations

import numpy as np
import pytest

from craft_ui.annotate import TraceError
from craft_ui.annotate.skeleton import CleanGraph
from craft_ui.annotate.walk import find_start

EXIT_PX = np.array([100.0, 100.0])
AHEAD_PX = np.array([1.0, -1.0])


def _diagonal_from(start_px: float, length_px: float = 80.0) -> CleanGraph:
    """One edge along the exit's diagonal, from ``start_px`` to ``length_px`` out."""
    t = np.arange(start_px, length_px)[:, None]
    chain = EXIT_PX + t * AHEAD_PX / np.sqrt(2.0)
    return CleanGraph(node_xy=np.array([chain[0], chain[-1]]), edges={0: (0, 1, chain)})


def test_a_skeleton_that_starts_beyond_the_radius_counts_where_cable_pixels_join_it() -> None:
    """Thinning shortens a diagonal cable's end by centimetres: the skeleton starts 40 px
    out, past the 30 px radius, with the cable's pixels all the way."""
    g = _diagonal_from(40.0)
    with pytest.raises(TraceError):
        find_start(g, EXIT_PX, AHEAD_PX, 30.0)
    assert find_start(g, EXIT_PX, AHEAD_PX, 30.0, joined=lambda p: True, far_px=90.0) == (
        0,
        0,
        True,
    )
    with pytest.raises(TraceError):  # nothing joins it: another cable, not this one's end
        find_start(g, EXIT_PX, AHEAD_PX, 30.0, joined=lambda p: False, far_px=90.0)
    with pytest.raises(TraceError):  # farther than the reach
        find_start(g, EXIT_PX, AHEAD_PX, 30.0, joined=lambda p: True, far_px=35.0)


def test_a_skeleton_within_the_radius_is_taken_without_asking_for_joins() -> None:
    g = _diagonal_from(10.0)
    assert find_start(g, EXIT_PX, AHEAD_PX, 30.0, joined=lambda p: False, far_px=90.0)[0] == 0
