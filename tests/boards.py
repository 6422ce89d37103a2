"""Small hand-built boards for tests."""

from __future__ import annotations

from craft_ui.board import Arrangement, Board, Fixture, FixtureType, Grid

FixtureSpec = tuple[int, str, tuple[int, int], float | None]


def make_board(
    fixtures: list[FixtureSpec],
    *,
    nx: int = 30,
    ny: int = 40,
    pitch_m: float = 0.0125,
    routes: dict[str, str] | None = None,
) -> Board:
    """A board from (id, type, hole, yaw_deg) tuples."""
    return Board(
        name="test",
        grid=Grid(nx, ny, pitch_m),
        fixtures=Arrangement(
            tuple(Fixture(i, FixtureType(t), hole, yaw) for i, t, hole, yaw in fixtures)
        ),
        routes=routes or {},
    )
