"""The tracer evaluation's images: every board given gets its share, each on a lay that
stays on the plate, and the near-touching condition folds the cable's tail back."""

from __future__ import annotations

import dataclasses

import numpy as np

from craft_ui.annotate.tracers import make_tracer
from craft_ui.bench.tracer_eval import run
from craft_ui.board import Board, CableSpec
from tests.boards import make_board


def _boards() -> list[Board]:
    a = make_board(
        [(0, "connector", (1, 2), 90.0), (1, "peg", (20, 15), None)], routes={"default": "0, -1"}
    )
    b = make_board(
        [(0, "connector", (28, 37), -90.0), (1, "peg", (10, 20), None)], routes={"default": "0, +1"}
    )
    short = CableSpec(length_m=0.9, radius_m=a.cable.radius_m)
    return [
        dataclasses.replace(a, name="a", cable=short),
        dataclasses.replace(b, name="b", cable=short),
    ]


def test_image_k_is_of_board_k_mod_the_boards_under_every_condition() -> None:
    scores = run(["dark", "near_touch"], 2, _boards(), [make_tracer("classical")], 0.003, 1)
    assert [(s.condition, s.board) for s in scores] == [
        ("dark", "a"),
        ("dark", "b"),
        ("near_touch", "a"),
        ("near_touch", "b"),
    ]
    assert all(np.isfinite(s.coverage) for s in scores)
    later = run(["dark"], 2, _boards(), [make_tracer("classical")], 0.003, 1, first_seed=40)
    assert [s.board for s in later] == ["a", "b"] and all(s.seed >= 40 for s in later)
