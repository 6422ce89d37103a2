"""The learned tracer (needs torch: skipped where the ``learned`` extra is not installed)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from craft_ui.annotate import RenderOptions, render_overhead  # noqa: E402
from craft_ui.annotate.errors import PerceptionError  # noqa: E402
from craft_ui.annotate.learned import NET_CABLE_WIDTH_PX  # noqa: E402
from craft_ui.annotate.learned.model import CableNet, normalise  # noqa: E402
from craft_ui.annotate.learned.segmenter import (  # noqa: E402
    LearnedSegmenter,
    load_net,
    shipped_weights,
)
from craft_ui.annotate.tracers import make_tracer  # noqa: E402
from craft_ui.bench.perception import score_trace  # noqa: E402
from craft_ui.board import Board  # noqa: E402
from tests.annotate.conftest import H, W  # noqa: E402


def test_tiny_model_keeps_the_image_size() -> None:
    net = CableNet((4, 4, 8)).eval()
    x = torch.rand(2, 3, 32, 48) * 255.0
    with torch.inference_mode():
        y = net(normalise(x))
    assert tuple(y.shape) == (2, 1, 32, 48)


def test_normalise_takes_out_the_plate_colour() -> None:
    x = torch.full((1, 3, 8, 8), 200.0)
    x[0, :, 3, :] = 40.0
    n = normalise(x)
    assert float(n[0, 0, 0, 0]) == 0.0 and float(n[0, 0, 3, 0]) < -2.0


def test_shipped_weights_load_and_are_small() -> None:
    path = shipped_weights()
    assert path.stat().st_size <= 5_000_000
    loaded = load_net()
    for key in ("seed", "images", "epochs", "widths", "workers", "near_touching", "taut"):
        assert key in loaded.meta
    assert not loaded.net.training


def test_a_file_that_is_not_weights_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "w.pt"
    torch.save({"something": torch.zeros(2)}, bad)
    with pytest.raises(PerceptionError, match="not a cable-net weights file"):
        load_net(bad)
    with pytest.raises(PerceptionError, match="does not exist"):
        load_net(tmp_path / "missing.pt")


def test_segmenter_mask_follows_the_cable(board: Board, clean) -> None:
    cam = clean.truth.camera
    seg = LearnedSegmenter()
    width_px = (
        2
        * board.cable.radius_m
        * float(
            np.linalg.norm(cam.pixel_from_board([[0.1, 0.1]]) - cam.pixel_from_board([[0.1, 0.11]]))
        )
        / 0.01
    )
    mask = seg(clean.image_rgb, width_px)
    assert mask.shape == clean.image_rgb.shape[:2] and mask.dtype == np.uint8
    assert clean.cable_px is not None
    truth = clean.cable_px > 127
    got = mask > 0
    iou = np.sum(truth & got) / max(1, np.sum(truth | got))
    assert iou > 0.6


@pytest.mark.parametrize("cable_rgb", [None, (0.53, 0.53, 0.54), (0.95, 0.95, 0.94)])
def test_learned_trace_of_a_simple_image(board: Board, cable_rgb) -> None:
    opt = RenderOptions(seed=1, width_px=W, height_px=H, cable_rgb=cable_rgb)
    r = render_overhead(board, opt)
    tracer = make_tracer("learned")
    assert tracer.name == "learned" and make_tracer("auto").name == "learned"
    result = tracer.trace(r.image_rgb, board, r.truth.camera)
    coverage, errors = score_trace(board, r, result, 0.003)
    assert result.status in ("complete", "ambiguous")
    assert coverage > 0.95
    assert all(math.isfinite(e) and e < 5.0 for e in errors)


def test_training_script_writes_loadable_weights(tmp_path: Path) -> None:
    from craft_ui.annotate.learned.train import main

    out = tmp_path / "w.pt"
    rc = main(
        [
            "--images",
            "2",
            "--epochs",
            "0.5",
            "--batch",
            "2",
            "--workers",
            "1",
            "--widths",
            "4,4,8",
            "--board",
            "tier1_pegs",
            "-o",
            str(out),
        ]
    )
    assert rc == 0
    loaded = load_net(out)
    assert loaded.meta["images"] == 2 and loaded.meta["seed"] == 0
    assert loaded.meta["workers"] == 1
    assert loaded.meta["widths"] == [4, 4, 8]
    assert NET_CABLE_WIDTH_PX > 0


def test_the_inference_path_is_the_trained_network() -> None:
    """Batch norms folded into the convolutions and the median from a histogram give the
    trained network's logits on its normalised input."""
    import copy

    from craft_ui.annotate.learned.model import fold_batch_norm, median_rgb

    net = CableNet((4, 4, 8))
    with torch.no_grad():  # batch norms that do something
        for name, v in net.state_dict().items():
            if name.endswith("running_mean"):
                v.uniform_(-1.0, 1.0)
            elif name.endswith("running_var"):
                v.uniform_(0.5, 2.0)
    net.eval()
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (20, 28, 3), dtype=np.uint8)
    x = torch.from_numpy(img.transpose(2, 0, 1).astype(np.float32))[None]
    med = median_rgb(img)
    assert np.array_equal(med, x.reshape(3, -1).median(dim=1).values.numpy())
    with torch.inference_mode():
        want = net(normalise(x))
        got = fold_batch_norm(copy.deepcopy(net))((x - torch.from_numpy(med)[:, None, None]) / 64.0)
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fold_batch_norm(net).modules())
    assert torch.allclose(got, want, atol=1e-4)


def test_an_image_is_segmented_on_one_thread_and_the_callers_threads_are_kept(
    board: Board, clean, monkeypatch: pytest.MonkeyPatch
) -> None:
    from craft_ui.annotate.learned import segmenter as seg_mod

    seg = LearnedSegmenter()
    seen: list[int] = []
    forward = seg.net.forward

    def spy(x: Any) -> Any:
        seen.append(torch.get_num_threads())
        return forward(x)

    monkeypatch.setattr(seg.net, "forward", spy)
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        seg.logits(clean.image_rgb, 5.0)
        assert seen == [seg_mod.INFERENCE_THREADS] and torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_unsure_pixels_count_as_cable_next_to_sure_ones_only(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A dip in the network's confidence along the cable stays cable; an unsure lobe
    reaching out beside it (a dark plate edge next to the cable) does not become a branch."""
    seg = LearnedSegmenter()
    logits = np.full((80, 240), -8.0, np.float32)
    logits[38:43, 20:220] = 3.0  # the cable, 5 px wide
    logits[38:43, 118:121] = -1.0  # a dip along it
    logits[43:75, 60:65] = -1.0  # an unsure lobe beside it, 32 px long
    monkeypatch.setattr(seg, "logits", lambda image, width: logits)
    mask = seg(np.zeros((80, 240, 3), np.uint8), 5.0)
    assert np.all(mask[38:43, 20:220] == 255)  # whole, across the dip
    assert not np.any(mask[50:75, 60:65])  # no lobe
