"""The perception benchmarks' one score of a trace (the perception and the tracer
evaluation both use it): coverage of the cable in view and the initial grasps' errors."""

from __future__ import annotations

import dataclasses
import math

from craft_ui.annotate import RenderOptions, render_overhead
from craft_ui.annotate.tracers import make_tracer
from craft_ui.bench.perception import score_trace
from craft_ui.board import load_board


def test_a_trace_scores_on_the_true_cable_and_a_missing_or_cut_one_scores_less() -> None:
    board = load_board("tier1_clip")
    rendering = render_overhead(board, RenderOptions(seed=2, width_px=960, height_px=540))
    result = make_tracer("classical").trace(rendering.image_rgb, board, rendering.truth.camera)
    coverage, errors = score_trace(board, rendering, result, 0.003)
    assert coverage > 0.9, coverage
    assert len(errors) == 2 and all(e < 3.0 for e in errors), errors
    # Half the trace covers about half the cable.
    half = dataclasses.replace(
        result, points_board_m=result.points_board_m[: len(result.points_board_m) // 2]
    )
    half_coverage, _ = score_trace(board, rendering, half, 0.003)
    assert 0.3 < half_coverage < 0.7, half_coverage
    # No trace covers nothing and misses every grasp.
    none_coverage, none_errors = score_trace(board, rendering, None, 0.003)
    assert none_coverage == 0.0
    assert len(none_errors) == 2 and all(math.isinf(e) for e in none_errors)
