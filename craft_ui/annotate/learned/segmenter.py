"""The learned cable mask: the network's per-pixel "cable seen here" at the image's scale.

The image is resized so the cable is :data:`~craft_ui.annotate.learned.NET_CABLE_WIDTH_PX`
wide, the network's logits are resized back (bilinear, so the mask's edges and hence the
skeleton stay sub-pixel where the network is sure), thresholded at even odds with
hysteresis, and kept to the plate and off the fixtures like the classical mask.
"""

# torch is the optional `learned` extra: type-checked where it is installed, not an error where not.
# pyright: reportMissingImports=false

from __future__ import annotations

import copy
import dataclasses
import pickle
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
import torch

from craft_ui.annotate.errors import PerceptionError
from craft_ui.annotate.learned import NET_CABLE_WIDTH_PX, WEIGHTS_FILE
from craft_ui.annotate.learned.model import CableNet, fold_batch_norm, median_rgb
from craft_ui.annotate.segment import Mask, drop_specks

_MULTIPLE = 4
"""Network input sides are padded to a multiple of this (two poolings)."""

INFERENCE_THREADS = 1
"""Torch threads for one image. At the network's input size (about 560×320 for a
1280×720 photo) the forward pass took 30 ms on one thread and 130–270 ms on two while the
machine's two cores were shared with other work: the second thread's share waits for a busy
core, and the first waits for it."""

WEAK_LOGIT = -2.0
"""Pixels above this logit (p ≈ 0.12) count as cable where they touch pixels above even odds
(within :data:`HYSTERESIS_REACH_WIDTHS`)."""

HYSTERESIS_REACH_WIDTHS = 0.5
"""How far from a pixel above even odds, in cable widths, a weaker one may still count."""


def shipped_weights() -> Path:
    """The weights file shipped in the package."""
    return Path(__file__).with_name(WEIGHTS_FILE)


@dataclasses.dataclass(frozen=True)
class LoadedNet:
    """A network ready to run and the metadata its weights file carries (seed, images,
    epochs, …)."""

    net: CableNet
    meta: dict[str, Any]


def load_net(path: str | Path | None = None) -> LoadedNet:
    """Load weights (default: the shipped ones) with ``weights_only=True``.

    Raises:
        PerceptionError: the file is missing or not a cable-net weights file.
    """
    p = Path(path) if path is not None else shipped_weights()
    if not p.is_file():
        raise PerceptionError(
            f"weights file {str(p)!r} does not exist; train it with "
            f"python -m craft_ui.annotate.learned.train"
        )
    try:
        ckpt = torch.load(p, map_location="cpu", weights_only=True)
        meta = dict(ckpt["meta"])
        net = CableNet(tuple(meta["widths"]))
        net.load_state_dict(ckpt["state_dict"])
    except (KeyError, TypeError, RuntimeError, ValueError, pickle.UnpicklingError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise PerceptionError(f"{str(p)!r} is not a cable-net weights file ({first})") from None
    net.eval()
    return LoadedNet(net=net, meta=meta)


class LearnedSegmenter:
    """A :class:`~craft_ui.annotate.segment.Segmenter` backed by the network."""

    def __init__(self, weights: str | Path | None = None) -> None:
        self.loaded = load_net(weights)
        self.net = fold_batch_norm(copy.deepcopy(self.loaded.net))

    def logits(
        self, image: npt.NDArray[np.uint8], cable_width_px: float
    ) -> npt.NDArray[np.float32]:
        """Per-pixel cable logits at the image's size (> 0: cable)."""
        rgb = image if image.ndim == 3 else np.repeat(image[:, :, None], 3, axis=2)
        rgb = rgb[:, :, :3]
        h, w = rgb.shape[:2]
        f = max(cable_width_px, 0.5) / NET_CABLE_WIDTH_PX
        sw, sh = max(8, round(w / f)), max(8, round(h / f))
        interp = cv2.INTER_AREA if f > 1.0 else cv2.INTER_LINEAR
        small = cv2.resize(np.ascontiguousarray(rgb), (sw, sh), interpolation=interp)
        ph, pw = (-sh) % _MULTIPLE, (-sw) % _MULTIPLE
        if ph or pw:
            small = np.pad(small, ((0, ph), (0, pw), (0, 0)), mode="edge")
        # normalise(), with the median from a histogram of the uint8 image.
        small = np.asarray(small, dtype=np.uint8)
        x = (small.astype(np.float32) - median_rgb(small)) * np.float32(1.0 / 64.0)
        x_t = torch.from_numpy(np.ascontiguousarray(x.transpose(2, 0, 1)))[None]
        threads = torch.get_num_threads()
        try:
            torch.set_num_threads(INFERENCE_THREADS)
            with torch.inference_mode():
                out = self.net(x_t)[0, 0, :sh, :sw].numpy()
        finally:
            torch.set_num_threads(threads)
        return np.asarray(cv2.resize(out, (w, h), interpolation=cv2.INTER_LINEAR), dtype=np.float32)

    def __call__(
        self,
        image: npt.NDArray[np.uint8],
        cable_width_px: float,
        *,
        roi: Mask | None = None,
        suppress: Mask | None = None,
        holes: Mask | None = None,
    ) -> Mask:
        """Binary cable mask (0/255) of ``image``; ``holes`` is not needed (the network
        tells a hole from the cable by itself)."""
        del holes
        logits = self.logits(image, cable_width_px)
        # Hysteresis: where the network is unsure (over a hole, in deep shadow, at its
        # edges) the cable stays whole if it touches pixels the network is sure of; but
        # only near them: unsure pixels reaching further out beside the cable (the plate's
        # dark bevel, a shadow's edge along it) made a branch the walk took. Longer dips
        # along the cable are the walk's to bridge (TraceOptions.gap_m).
        sure_px = (logits > 0.0).astype(np.uint8)
        reach = 2 * round(HYSTERESIS_REACH_WIDTHS * cable_width_px) + 1
        near = cv2.dilate(sure_px, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (reach, reach)))
        weak = ((logits > WEAK_LOGIT) & (near > 0)).astype(np.uint8)
        n, labels = cv2.connectedComponents(weak, connectivity=8)
        lab = np.asarray(labels, dtype=np.intp)
        sure = np.zeros(n, dtype=bool)
        sure[np.unique(lab[sure_px > 0])] = True
        sure[0] = False
        mask = np.where(sure[lab], 255, 0).astype(np.uint8)
        if roi is not None:
            mask &= roi
        if suppress is not None:
            mask[suppress > 0] = 0
        return drop_specks(mask, cable_width_px)
