"""The board's fixtures as obstacles to the cable a wrap sweeps, and a bucket grid that finds
the ones near a point without visiting every fixture.

Every primitive asks which fixtures stand near the one it wraps; comparing all of them made
planning quadratic in the route's length (775 k distance calls for 1000 fixtures,
``craft_ui.bench.plan_speed``). The grid hands back the fixtures whose cells a square
around the point touches, in the board's order, so a caller that filters them exactly as
it filtered the whole list gets the same fixtures in the same order.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import NamedTuple

from craft_ui.board import Board

XY = tuple[float, float]

CELL_M = 0.1
"""Side of a grid cell: about the reach of one wrap's orbit on a real board."""


class Footprint(NamedTuple):
    """A fixture as an obstacle to the cable an arc sweeps: its bounding circle on the board
    (centre ``xy_board_m``, ``radius_m``) and its height."""

    fixture_id: int
    xy_board_m: XY
    radius_m: float
    height_m: float


def board_footprints(board: Board) -> list[Footprint]:
    """Every fixture's footprint, in the board's order (a U/Y-clip's bounding circle holds
    its slot's length; pegs and C-clips have length 0)."""
    return [
        Footprint(
            f.id,
            (float(xy[0]), float(xy[1])),
            math.hypot(g.radius_m, g.length_m / 2.0),
            g.height_m,
        )
        for f in board.fixtures
        for g, xy in [(board.fixture_geometry[f.type], board.grid.xy_of_hole(f.hole))]
    ]


class FootprintGrid:
    """Footprints bucketed by :data:`CELL_M` cells of their centres."""

    def __init__(self, footprints: Iterable[Footprint]) -> None:
        self._all = list(footprints)
        self._cells: dict[tuple[int, int], list[int]] = {}
        for k, f in enumerate(self._all):
            self._cells.setdefault(self._cell(f.xy_board_m), []).append(k)
        self.max_radius_m = max((f.radius_m for f in self._all), default=0.0)

    @staticmethod
    def _cell(xy: XY) -> tuple[int, int]:
        return (math.floor(xy[0] / CELL_M), math.floor(xy[1] / CELL_M))

    def near(self, xy: XY, reach_m: float) -> list[Footprint]:
        """The footprints whose centres may lie within ``reach_m`` of ``xy`` (a superset:
        every one within it, and others in the same cells), in the board's order."""
        r = reach_m + 1e-9  # a centre on the square's edge stays in
        i0, j0 = self._cell((xy[0] - r, xy[1] - r))
        i1, j1 = self._cell((xy[0] + r, xy[1] + r))
        if (i1 - i0 + 1) * (j1 - j0 + 1) >= len(self._cells):
            return list(self._all)  # the square covers about every cell: no lookup
        hits: list[int] = []
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                hits.extend(self._cells.get((i, j), ()))
        hits.sort()
        return [self._all[k] for k in hits]
