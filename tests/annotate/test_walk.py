"""The walk along the skeleton: where it starts (the cable's piece at F0's exit) and which
way it takes at a junction."""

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


def _ray(start: np.ndarray, angle_deg: float, length_px: float) -> np.ndarray:
    t = np.arange(0.0, length_px + 0.5)[:, None]
    a = np.radians(angle_deg)
    return start + t * np.array([np.cos(a), np.sin(a)])


def test_the_walk_tries_every_continuation_of_a_junction_not_just_two() -> None:
    """A side lobe beside the cable (the plate's bevel where the cable bends close to the
    edge) offers two short ways at a junction that bend less than the cable's own; the
    walk that takes the first dead-ends, the one that takes the second too, and the third
    is the cable (an image of tier4_long in shadow was lost at 43 % this way)."""
    from craft_ui.annotate.walk import WalkFrom, walk_graph

    stem = _ray(np.array([0.0, 0.0]), 0.0, 100.0)
    junction = stem[-1]
    lobe_a, lobe_b = _ray(junction, 0.0, 20.0), _ray(junction, 30.0, 20.0)
    cable = _ray(junction, 60.0, 300.0)
    g = CleanGraph(
        node_xy=np.array([stem[0], junction, lobe_a[-1], lobe_b[-1], cable[-1]]),
        edges={0: (0, 1, stem), 1: (1, 2, lobe_a), 2: (1, 3, lobe_b), 3: (1, 4, cable)},
    )
    start = WalkFrom(
        g=g,
        start_edge=0,
        start_index=0,
        forward=True,
        exit_px=stem[0],
        width_px=4.0,
        gap_px=5.0,
        max_len_px=1000.0,
        ambiguity_rad=np.radians(15.0),
        occluders=None,
    )
    w = walk_graph(start, want_px=390.0)
    assert w.length_px > 390.0
    assert np.allclose(w.path[-1], cable[-1])
