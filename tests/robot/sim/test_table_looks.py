"""A long cable lies beyond the plate, on the table (tier4_long's 2.2 m cable at seed 0):
the simulated camera sees the table around the board and the tracer follows the cable
there."""

from __future__ import annotations

import numpy as np
import pytest

from craft_ui.annotate import TraceOptions, trace_cable
from craft_ui.annotate.shapes import plate_rect_m
from craft_ui.board import load_board
from craft_ui.robot.looks import grasp_offset, sim_capture
from craft_ui.robot.sim.scene import build_scene


@pytest.mark.slow
def test_the_trace_follows_the_cable_off_the_plate_onto_the_table() -> None:
    board = load_board("tier4_long")
    sc = build_scene(board, 0)
    truth = sc.cable_xyz()
    lo, hi = plate_rect_m(board)
    off_plate = np.any((truth[:, :2] < lo) | (truth[:, :2] > hi), axis=1)
    first_off = int(np.argmax(off_plate))
    assert off_plate.any() and first_off > 0
    rgb, camera = sim_capture(sc, board, size_px=(1600, 1200), margin_m=0.25)()

    plate_only = trace_cable(rgb, board, camera, options=TraceOptions(table_m=0.0))
    on_table = trace_cable(rgb, board, camera)
    seen = on_table.points_board_m
    beyond = np.any((seen < lo) | (seen > hi), axis=1)
    # The plate-only trace ends at the plate's edge; the default one goes on along the table.
    assert not np.any(
        np.any(
            (plate_only.points_board_m < lo - 0.005) | (plate_only.points_board_m > hi + 0.005),
            axis=1,
        )
    )
    assert on_table.length_m > plate_only.length_m + 0.3
    assert beyond.sum() * TraceOptions().spacing_m > 0.3
    # And it is the cable: every traced point off the plate lies on the true one.
    d = [grasp_offset(truth, p, 0.0).off_cable_m for p in seen[beyond][::10]]
    assert max(d) < 0.004
