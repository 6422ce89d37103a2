"""Dimensions derived from a fixture type's :class:`~craft_ui.board.FixtureGeometry` that both
the scene builder and the routed checks use (no MuJoCo here)."""

from __future__ import annotations

from craft_ui.board import FixtureGeometry

C_CLIP_POST_FRACTION = 0.4
"""A C-clip's post radius as a fraction of its ring radius."""

C_CLIP_RING_THICKNESS_M = 0.004
"""Vertical thickness of a C-clip's ring; the cable passes under it."""


def c_clip_post_radius(g: FixtureGeometry) -> float:
    """Radius of the post a C-clip's cable wraps around, metres."""
    return C_CLIP_POST_FRACTION * g.radius_m


def c_clip_ring_underside(g: FixtureGeometry) -> float:
    """Height of the underside of a C-clip's ring above the board, metres."""
    return g.height_m - C_CLIP_RING_THICKNESS_M


def wall_thickness(g: FixtureGeometry) -> float:
    """Thickness of each wall of a U/Y-clip or socket (the footprint across is 2·radius)."""
    return max(g.radius_m - g.slot_width_m / 2.0, 0.002)
