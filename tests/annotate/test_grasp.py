"""Follower grasp from the image: BFS to the cable, RANSAC line, perpendicular yaw."""

from __future__ import annotations

import math

import numpy as np
import pytest

from craft_ui.annotate import GraspError, Rendering, image_grasp_selector
from craft_ui.annotate.grasp import bfs_nearest, ransac_line
from craft_ui.board import Board
from craft_ui.geometry import Grasp, arc_lengths, point_at_arc

from .conftest import distance_to


@pytest.mark.parametrize("case", ["clean", "hard"])
def test_grasp_lands_on_the_cable_perpendicular(
    board: Board, case: str, request: pytest.FixtureRequest
) -> None:
    r: Rendering = request.getfixturevalue(case)
    select = image_grasp_selector(r.image_rgb, r.truth.camera, board=board)
    line = r.truth.centreline_board_m
    rng = np.random.default_rng(5)
    errors, yaw_errors = [], []
    for s in rng.uniform(0.1, arc_lengths(line)[-1] - 0.1, 12):
        p, t = point_at_arc(line, float(s))
        offset = np.array([-t[1], t[0]]) * rng.choice([-1.0, 1.0]) * rng.uniform(0.004, 0.010)
        g = select(p + offset)
        assert isinstance(g, Grasp) and isinstance(g.xy_board_m, tuple) and g.arc_m is None
        assert isinstance(g.cable_yaw_rad, float)
        assert -math.pi / 2.0 < g.jaw_yaw_rad <= math.pi / 2.0  # folded: the jaws are symmetric
        errors.append(float(distance_to(np.array([g.xy_board_m]), line)[0]))
        d = (g.jaw_yaw_rad - (math.atan2(t[1], t[0]) + math.pi / 2.0)) % math.pi
        yaw_errors.append(math.degrees(min(d, math.pi - d)))
    assert np.mean(errors) < 0.001 and max(errors) < 0.0025
    assert np.median(yaw_errors) < 5.0 and max(yaw_errors) < 20.0


def test_no_cable_nearby_is_an_error(board: Board, clean: Rendering) -> None:
    select = image_grasp_selector(
        clean.image_rgb, clean.truth.camera, board=board, max_search_m=0.01
    )
    far = np.array(board.grid.size_m) / 2.0 + np.array([0.3, 0.0])
    with pytest.raises(GraspError, match="no cable pixel within"):
        select(far)
    with pytest.raises(GraspError, match="finite"):
        select(np.array([np.nan, 0.0]))


def test_bfs_finds_the_euclidean_nearest_pixel() -> None:
    mask = np.zeros((50, 50), np.uint8)
    mask[10, 40] = 255  # chessboard distance 10, Euclidean 14.1 from (30, 20)
    mask[32, 30] = 255  # chessboard 12, Euclidean 12
    assert bfs_nearest(mask, (30, 20), 30) == (30, 32)
    assert bfs_nearest(mask, (0, 49), 5) is None


def test_ransac_ignores_outliers() -> None:
    rng = np.random.default_rng(0)
    t = rng.uniform(-7, 7, 60)
    pts = np.stack([t, 0.5 * t + rng.normal(0, 0.3, 60)], axis=1)
    pts = np.concatenate([pts, rng.uniform(-7, 7, (25, 2))])
    _, direction, frac = ransac_line(pts, 1.0, np.random.default_rng(1))
    assert abs(abs(direction[1] / direction[0]) - 0.5) < 0.05
    assert 0.6 < frac < 0.85
