"""Triangle meshes of the fixtures, sized from ``board.fixture_geometry``.

Each mesh is in the fixture's own frame: origin on the board top at the hole centre, +x
along the fixture's yaw (slot axis, C-clip opening, connector exit), z up.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import trimesh

from craft_ui.board import FixtureGeometry, FixtureType

FIXTURE_RGB: dict[FixtureType, tuple[int, int, int]] = {
    FixtureType.PEG: (60, 120, 200),
    FixtureType.C_CLIP: (40, 160, 90),
    FixtureType.U_CLIP: (235, 145, 30),
    FixtureType.Y_CLIP: (170, 80, 200),
    FixtureType.CONNECTOR: (70, 70, 75),
}


def _merge(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return cast(trimesh.Trimesh, trimesh.util.concatenate(parts))


def _box(
    extents: tuple[float, float, float], centre: tuple[float, float, float], yaw_rad: float = 0.0
) -> trimesh.Trimesh:
    T = trimesh.transformations.rotation_matrix(yaw_rad, (0, 0, 1))
    T[:3, 3] = centre
    return trimesh.creation.box(extents=extents, transform=T)


def fixture_mesh(t: FixtureType, g: FixtureGeometry) -> trimesh.Trimesh:
    """The fixture's shape: a peg is a cylinder; a C-clip a ring open along +x by the slot
    width; U- and Y-clips two walls either side of a slot along x on a base (the Y-clip's
    walls flare into a mouth at +x); a connector a block with its cable exit at +x."""
    h, r = g.height_m, g.radius_m
    if t is FixtureType.PEG:
        T = np.eye(4)
        T[2, 3] = h / 2.0
        return trimesh.creation.cylinder(radius=r, height=h, sections=32, transform=T)
    if t is FixtureType.C_CLIP:
        wall = 0.35 * r
        r_mid = r - wall / 2.0
        half_gap = math.asin(min(0.95, (g.slot_width_m / 2.0 + wall / 2.0) / r_mid))
        n = 28
        angles = np.linspace(half_gap, 2.0 * math.pi - half_gap, n)
        seg = 2.0 * r_mid * math.sin((angles[1] - angles[0]) / 2.0) * 1.15
        parts = [
            _box((wall, seg, h), (r_mid * math.cos(a), r_mid * math.sin(a), h / 2.0), a)
            for a in angles
        ]
        return _merge(parts)
    if t in (FixtureType.U_CLIP, FixtureType.Y_CLIP):
        length = max(g.length_m, 2.0 * r)
        wall = max((2.0 * r - g.slot_width_m) / 2.0, 0.001)
        y_wall = g.slot_width_m / 2.0 + wall / 2.0
        base_h = 0.25 * h
        parts = [_box((length, 2.0 * r, base_h), (0.0, 0.0, base_h / 2.0))]
        if t is FixtureType.U_CLIP:
            parts += [_box((length, wall, h), (0.0, s * y_wall, h / 2.0)) for s in (1, -1)]
        else:
            straight = 0.6 * length
            x0 = -length / 2.0 + straight / 2.0
            parts += [_box((straight, wall, h), (x0, s * y_wall, h / 2.0)) for s in (1, -1)]
            flare = 0.45 * length
            ang = math.radians(25.0)
            for s in (1, -1):
                cx = -length / 2.0 + straight + 0.5 * flare * math.cos(ang) - 0.002
                cy = s * (y_wall + 0.5 * flare * math.sin(ang))
                parts.append(_box((flare, wall, h), (cx, cy, h / 2.0), s * ang))
        return _merge(parts)
    # Connector: body with the cable exit (a short sleeve) at +x.
    length = max(g.length_m, 2.0 * r)
    body = _box((length, 2.0 * r, h), (0.0, 0.0, h / 2.0))
    T = trimesh.transformations.rotation_matrix(math.pi / 2.0, (0, 1, 0))
    T[:3, 3] = (length / 2.0 + 0.004, 0.0, h / 2.0)
    sleeve = trimesh.creation.cylinder(
        radius=max(g.slot_width_m / 2.0, 0.002), height=0.008, transform=T
    )
    return _merge([body, sleeve])


def ring_mesh(radius_m: float, width_m: float, height_m: float = 0.0008) -> trimesh.Trimesh:
    """A flat ring lying on the board (selection marker)."""
    return trimesh.creation.annulus(
        r_min=radius_m, r_max=radius_m + width_m, height=height_m, sections=48
    )
