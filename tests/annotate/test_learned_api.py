"""The tracer selection, the training renders and their labels: none of it needs torch."""

from __future__ import annotations

import numpy as np
import pytest

from craft_ui.annotate import RenderOptions, render_overhead
from craft_ui.annotate import tracers as tracers_mod
from craft_ui.annotate.errors import PerceptionError, RenderError
from craft_ui.annotate.learned.data import CABLE_KINDS, cable_colour, make_sample, random_look
from craft_ui.annotate.shapes import footprint_m
from craft_ui.annotate.tracers import Tracer, make_tracer
from craft_ui.board import Board
from tests.annotate.conftest import H, W


def test_classical_tracer_is_the_threshold_tracer(board: Board, clean) -> None:
    from craft_ui.annotate.trace import trace_cable

    t = make_tracer("classical")
    assert isinstance(t, Tracer) and t.name == "classical"
    got = t.trace(clean.image_rgb, board, clean.truth.camera)
    want = trace_cable(clean.image_rgb, board, clean.truth.camera)
    assert got.status == want.status
    assert np.allclose(got.points_board_m, want.points_board_m)


def test_unknown_tracer_is_refused() -> None:
    with pytest.raises(PerceptionError, match="unknown tracer"):
        make_tracer("neural")


def test_without_torch_auto_is_classical_and_learned_says_what_to_install(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(tracers_mod, "learned_available", lambda: False)
    assert make_tracer("auto").name == "classical"
    with pytest.raises(PerceptionError, match=r"craft_ui\[learned\]"):
        make_tracer("learned")


def test_render_label_marks_the_cable_seen_and_not_the_fixtures(board: Board) -> None:
    r = render_overhead(board, RenderOptions(seed=1, width_px=W, height_px=H, tilt_deg=15.0))
    assert r.cable_px is not None and r.cable_px.shape == (H, W)
    cam = r.truth.camera
    uv = np.round(cam.pixel_from_board(r.truth.centreline_board_m[20:-5])).astype(int)
    on = r.cable_px[uv[:, 1], uv[:, 0]]
    assert np.mean(on > 127) > 0.95
    # A peg hides what is under it; its centre is never labelled.
    peg = board.fixtures.by_id(1)
    c = np.round(cam.pixel_from_board(footprint_m(board, peg).mean(axis=0))).astype(int)
    assert r.cable_px[c[1], c[0]] == 0
    # About one cable width wide.
    width_px = (
        2
        * board.cable.radius_m
        * np.linalg.norm(cam.pixel_from_board([[0.1, 0.1]]) - cam.pixel_from_board([[0.1, 0.101]]))
        / 0.001
    )
    length_px = np.sum(
        np.linalg.norm(np.diff(cam.pixel_from_board(r.truth.centreline_board_m), axis=0), axis=1)
    )
    assert 0.6 * width_px * length_px < np.sum(r.cable_px) / 255.0 < 1.3 * width_px * length_px


def test_default_render_is_unchanged_by_the_new_options(board: Board) -> None:
    """The randomisation options default to the old look (the existing renders and their
    figures stay valid)."""
    a = render_overhead(board, RenderOptions(seed=3, width_px=W, height_px=H))
    b = render_overhead(
        board,
        RenderOptions(seed=3, width_px=W, height_px=H, loose_cables=0, objects=0, shadow=0.0),
    )
    assert np.array_equal(a.image_rgb, b.image_rgb)


def test_clutter_colours_and_shadow_change_the_image(board: Board) -> None:
    base = RenderOptions(seed=3, width_px=W, height_px=H)
    a = render_overhead(board, base)
    opt = RenderOptions(
        seed=3,
        width_px=W,
        height_px=H,
        cable_rgb=(0.9, 0.9, 0.9),
        plate_rgb=(0.5, 0.6, 0.7),
        table_rgb=(0.1, 0.1, 0.1),
        loose_cables=2,
        objects=2,
        shadow=0.5,
    )
    b = render_overhead(board, opt)
    assert b.cable_px is not None and a.cable_px is not None
    # Loose cables are cable too: the label grows.
    assert np.sum(b.cable_px) > 1.05 * np.sum(a.cable_px)
    assert float(np.mean(np.abs(a.image_rgb.astype(int) - b.image_rgb.astype(int)))) > 10.0


def test_an_object_lying_across_the_cable_is_not_clear_of_it() -> None:
    """A box's corners may all lie a centimetre and more from a cable that runs under its
    middle: the clutter's clearance is from the filled outline."""
    from craft_ui.annotate.clutter import OBJECT_CLEARANCE_M, clearance_m
    from craft_ui.annotate.shapes import box_m

    cable = np.stack([np.linspace(-0.2, 0.2, 201), np.zeros(201)], axis=1)
    across = box_m((0.0, 0.0), np.pi / 2.0, 0.02, 0.015)
    assert np.min(np.linalg.norm(across[:, None] - cable[None], axis=2)) > OBJECT_CLEARANCE_M
    assert clearance_m(across, cable) == 0.0
    beside = box_m((0.0, 0.05), np.pi / 2.0, 0.02, 0.015)
    assert 0.025 < clearance_m(beside, cable) < 0.035


@pytest.mark.parametrize(
    "kwargs",
    [
        {"cable_rgb": (1.2, 0.0, 0.0)},
        {"loose_cables": 9},
        {"shadow": -0.1},
        {"plate_rgb": (0.5, 0.5)},
    ],
)
def test_bad_render_options_are_refused(kwargs: dict[str, object]) -> None:
    with pytest.raises(RenderError):
        RenderOptions(**kwargs)  # type: ignore[arg-type]


def test_training_looks_cover_every_cable_kind_and_stay_visible() -> None:
    rng = np.random.default_rng(0)
    for kind in CABLE_KINDS:
        c = cable_colour(kind, rng)
        assert all(0.0 <= v <= 1.0 for v in c)
    looks = [random_look(s, 640, 360) for s in range(40)]
    assert any(o.loose_cables for o in looks) and any(o.shadow for o in looks)
    for o in looks:
        assert o.cable_rgb is not None and o.plate_rgb is not None
        assert np.linalg.norm(np.subtract(o.cable_rgb, o.plate_rgb)) > 0.2


def test_training_sample_is_at_the_network_scale(board: Board) -> None:
    s = make_sample(board, 1_000_000)
    assert s.image_rgb.shape[:2] == s.label.shape
    assert 250 < s.image_rgb.shape[1] < 1000
    assert s.label.max() == 255


def test_a_near_touching_lay_runs_back_alongside_itself_a_few_mm_apart(board: Board) -> None:
    from craft_ui.annotate.learned.data import NEAR_GAP_M, near_touching_lay, on_plate
    from craft_ui.geometry import arc_lengths

    r = board.cable.radius_m
    for seed in (0, 1):
        lay = near_touching_lay(board, seed)
        s = arc_lengths(lay)
        assert abs(s[-1] - board.cable.length_m) < 0.003 and on_plate(board, lay)
        # The closest approach of two pieces of the cable at least 10 cm apart along it:
        # the random lay alone keeps four radii (10 mm) and more.
        d = np.linalg.norm(lay[:, None, :] - lay[None, :, :], axis=2)
        far = np.abs(s[:, None] - s[None, :]) > 0.1
        gap = float(d[far].min()) - 2.0 * r
        assert NEAR_GAP_M[0] - 0.0005 < gap < NEAR_GAP_M[1] + 0.0005
        # ... and stays that close for a stretch (6 cm or more of the tail).
        close = (np.where(far, d, np.inf).min(axis=1) - 2.0 * r) < NEAR_GAP_M[1] + 0.0005
        assert 0.002 * close.sum() > 0.06


def test_training_samples_fold_the_tail_only_for_the_share_asked(board: Board) -> None:
    from craft_ui.annotate.learned.data import make_sample

    a, b = make_sample(board, 1_000_003), make_sample(board, 1_000_003, near_share=1.0)
    assert not np.array_equal(a.label, b.label)
    assert np.array_equal(a.label, make_sample(board, 1_000_003, near_share=0.0).label)


def test_a_taut_lay_runs_in_straight_stretches_clear_of_itself(board: Board) -> None:
    from craft_ui.annotate.learned.data import on_plate, taut_lay
    from craft_ui.annotate.shapes import connector_exit_m
    from craft_ui.geometry import arc_lengths

    r = board.cable.radius_m
    for seed in (0, 1):
        lay = taut_lay(board, seed)
        assert np.array_equal(lay, taut_lay(board, seed))
        s = arc_lengths(lay)
        assert abs(s[-1] - board.cable.length_m) < 0.003 and on_plate(board, lay)
        assert np.linalg.norm(lay[0] - connector_exit_m(board)[0]) < 1e-9
        # Straight: the heading holds (within 2°) over 12 cm somewhere along the cable
        # (the random lays of the static boards at seeds 0-3 hold it over 3-8 cm).
        t = np.diff(lay, axis=0)
        heading = np.unwrap(np.arctan2(t[:, 1], t[:, 0]))
        n = round(0.12 / 0.002)
        spread = [np.ptp(heading[i : i + n]) for i in range(len(heading) - n)]
        assert min(spread) < np.radians(2.0)
        d = np.linalg.norm(lay[:, None, :] - lay[None, :, :], axis=2)
        far = np.abs(s[:, None] - s[None, :]) > 0.1
        assert float(d[far].min()) - 2.0 * r > 0.004


def test_training_samples_lay_the_cable_taut_only_for_the_share_asked(board: Board) -> None:
    a = make_sample(board, 1_000_003)
    b = make_sample(board, 1_000_003, taut_share=1.0)
    assert not np.array_equal(a.label, b.label)
    assert np.array_equal(a.label, make_sample(board, 1_000_003, taut_share=0.0).label)


def test_a_lay_for_the_eval_stays_on_the_plate(board: Board) -> None:
    from craft_ui.annotate.learned.data import on_plate, plate_lay

    lay, seed = plate_lay(board, 3)
    assert seed >= 3 and on_plate(board, lay)
    off = lay.copy()
    off[-1] = (-0.2, -0.2)
    assert not on_plate(board, off)
