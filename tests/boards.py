"""Small hand-built boards for tests."""

from __future__ import annotations

from craft_ui.board import Arrangement, Board, Fixture, FixtureType, Grid, Placement, Workspace

FixtureSpec = tuple[int, str, tuple[int, int], float | None]

TEST_PLACEMENT = Placement((0.15, -0.24, 0.0), 0.0)
TEST_WORKSPACE = Workspace(x_m=(0.08, 0.62), y_m=(-0.52, 0.52), z_m=(0.0, 0.30))
"""Hand-built test boards sit in a wider box than the YuMi's true reach (the board
defaults), so tests of the planner's geometry are not clipped by the reach limit; tests
of that limit rely on this box's edges."""


def make_board(
    fixtures: list[FixtureSpec],
    *,
    nx: int = 30,
    ny: int = 40,
    pitch_m: float = 0.0125,
    routes: dict[str, str] | None = None,
    placement: Placement = TEST_PLACEMENT,
    workspace: Workspace = TEST_WORKSPACE,
) -> Board:
    """A board from (id, type, hole, yaw_deg) tuples."""
    return Board(
        name="test",
        grid=Grid(nx, ny, pitch_m),
        fixtures=Arrangement(
            tuple(Fixture(i, FixtureType(t), hole, yaw) for i, t, hole, yaw in fixtures)
        ),
        routes=routes or {},
        placement=placement,
        workspace=workspace,
    )
