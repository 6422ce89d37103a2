"""Cable segmentation: the paper's grayscale threshold, made robust.

1. Grayscale, divided by a background estimate (the local upper envelope at low
   resolution, wider than the cable), so a lighting gradient or vignette does not move
   the threshold.
2. Otsu's threshold on the normalised image inside the region of interest, kept within a
   sane band (the cable is much darker than the plate), with hysteresis: pixels halfway
   between the threshold and the plate's level count where they touch a dark pixel.
3. Clean-up: a small opening and closing (noise, highlight gaps), then suppression by
   shape: blobs fatter than the cable (a tool, a shadowed fixture) are opened away with a
   disk wider than the cable, and blobs too small to be a cable piece (holes) are dropped.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import cv2
import numpy as np
import numpy.typing as npt

from craft_ui.annotate.errors import ImageError

Mask = npt.NDArray[np.uint8]
"""A binary image: 0 or 255, uint8."""

_THRESHOLD_BAND = (0.40, 0.80)
"""Bounds on the normalised threshold: Otsu's choice is clamped into this band so an image
with almost no dark pixels does not turn the plate's grain into "cable"."""


def load_image(
    path: str | Path, expected_size_px: tuple[int, int] | None = None
) -> npt.NDArray[np.uint8]:
    """Read an overhead image as H×W×3 RGB uint8.

    Raises:
        ImageError: the file is missing or not a readable image, or its size differs from
            ``expected_size_px`` (width, height) of the calibration.
    """
    p = Path(path)
    if not p.is_file():
        raise ImageError(f"image {str(p)!r} does not exist; give the path of a PNG or JPEG")
    data = np.fromfile(str(p), dtype=np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if img is None:
        raise ImageError(f"image {str(p)!r} is not a readable image; give a PNG or JPEG")
    rgb = np.asarray(cv2.cvtColor(img, cv2.COLOR_BGR2RGB), dtype=np.uint8)
    check_image(rgb, expected_size_px, origin=str(p))
    return rgb


def check_image(
    image: npt.NDArray[np.generic],
    expected_size_px: tuple[int, int] | None = None,
    *,
    origin: str = "image",
) -> None:
    """Raise :class:`ImageError` unless ``image`` is an 8-bit H×W or H×W×3 array of the
    expected (width, height)."""
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
        raise ImageError(f"{origin} must be an 8-bit image (uint8 array)")
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (3, 4)):
        raise ImageError(f"{origin} has shape {image.shape}; expected H×W gray or H×W×3 colour")
    h, w = image.shape[:2]
    if h < 32 or w < 32:
        raise ImageError(f"{origin} is only {w}×{h} px; the cable cannot be seen at that size")
    if expected_size_px is not None and (w, h) != tuple(expected_size_px):
        ew, eh = expected_size_px
        raise ImageError(
            f"{origin} is {w}×{h} px but the camera calibration is for {ew}×{eh} px; "
            f"use an image from that camera or re-calibrate"
        )


def to_gray(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """8-bit grayscale of an RGB(A) or gray image."""
    if image.ndim == 2:
        return image
    if image.shape[2] == 4:
        return np.asarray(cv2.cvtColor(image, cv2.COLOR_RGBA2GRAY), dtype=np.uint8)
    return np.asarray(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), dtype=np.uint8)


def normalised_gray(gray: npt.NDArray[np.uint8], cable_width_px: float) -> npt.NDArray[np.float32]:
    """Gray divided by its local background (≈ 1 on the plate, small = dark).

    The background is the local upper envelope (a grey dilation wider than the cable, at
    low resolution, smoothed): the plate is the brightest thing around, and unlike a median
    the envelope stays the plate's level where cable and holes crowd (a small loop, a
    crossing)."""
    h, w = gray.shape
    down = max(1, int(cable_width_px // 2))
    small = cv2.resize(gray, (max(1, w // down), max(1, h // down)), interpolation=cv2.INTER_AREA)
    k = min(max(int(3.0 * cable_width_px / down) | 1, 3), 99)
    env = cv2.dilate(small, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    env = cv2.GaussianBlur(env, (0, 0), k / 2.0)
    bg = cv2.resize(env, (w, h), interpolation=cv2.INTER_LINEAR).astype(np.float32)
    return (gray.astype(np.float32) / np.maximum(bg, np.float32(8.0))).astype(np.float32)


def threshold_value(norm: npt.NDArray[np.float32], roi: Mask | None) -> float:
    """Otsu's threshold on the normalised image (inside ``roi``), clamped to the band."""
    q = np.clip(norm * 160.0, 0, 255).astype(np.uint8)
    vals = q[roi > 0] if roi is not None else q.ravel()
    if vals.size == 0:
        return _THRESHOLD_BAND[1]
    t, _ = cv2.threshold(vals.reshape(-1, 1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return float(np.clip(t / 160.0, *_THRESHOLD_BAND))


def _hysteresis(norm: npt.NDArray[np.float32], strong: float, weak: float) -> Mask:
    """Pixels darker than ``weak`` that touch (8-connected) a pixel darker than ``strong``: a
    thin or light cable whose edge pixels mix with the plate stays in one piece."""
    weak_mask = (norm < weak).astype(np.uint8)
    n, labels = cv2.connectedComponents(weak_mask, connectivity=8)
    lab = np.asarray(labels, dtype=np.intp)
    has_strong = np.zeros(n, dtype=bool)
    has_strong[np.unique(lab[norm < strong])] = True
    has_strong[0] = False
    return np.where(has_strong[lab], 255, 0).astype(np.uint8)


def _separate_holes(
    norm: npt.NDArray[np.float32], mask: Mask, holes: Mask, cable_width_px: float
) -> None:
    """Drop hole pixels that are not part of the cable (in place), if the cable is clearly
    darker than an open hole."""
    in_hole = holes > 0
    hole_level = (
        float(np.median(norm[in_hole & (mask > 0)])) if np.any(in_hole & (mask > 0)) else 1.0
    )
    away = (mask > 0) & ~cv2.dilate(holes, np.ones((5, 5), np.uint8)).astype(bool)
    if np.count_nonzero(away) < 20 * cable_width_px:
        return
    # The cable's core: the darker part of the dark pixels away from any hole.
    cable_level = float(np.percentile(norm[away], 20))
    if cable_level > 0.75 * hole_level:
        return  # holes as dark as the cable: leave the bumps to the shape rules
    # Hole pixels stay only within half a cable width of cable-dark pixels: that keeps the
    # cable where it crosses a hole and drops the part of the hole beside it.
    core = ((norm < 0.5 * (cable_level + hole_level)) & (mask > 0)).astype(np.uint8)
    d = max(3, round(1.6 * cable_width_px) | 1)
    near_core = cv2.dilate(core, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d, d))) > 0
    mask[in_hole & ~near_core] = 0


class Segmenter(Protocol):
    """Finds the cable's pixels in (a crop of) an overhead image: the signature of
    :func:`cable_mask`, which the tracer calls through it."""

    def __call__(
        self,
        image: npt.NDArray[np.uint8],
        cable_width_px: float,
        *,
        roi: Mask | None = None,
        suppress: Mask | None = None,
        holes: Mask | None = None,
    ) -> Mask: ...


def cable_mask(
    image: npt.NDArray[np.uint8],
    cable_width_px: float,
    *,
    roi: Mask | None = None,
    suppress: Mask | None = None,
    holes: Mask | None = None,
) -> Mask:
    """Binary mask of cable pixels.

    Args:
        image: RGB or gray uint8 image.
        cable_width_px: expected cable width in pixels (2·radius × image scale).
        roi: only pixels where this is set may be cable (e.g. the board plate).
        suppress: pixels known not to be cable (e.g. fixture footprints).
        holes: where the board's holes are (from the board file and the calibration). Where
            the cable is clearly darker than an open hole, hole pixels count as cable only
            if they are cable-dark, so a hole the cable runs past adds no bump to it.
    """
    gray = to_gray(image)
    norm = normalised_gray(gray, cable_width_px)
    t = threshold_value(norm, roi)
    mask = _hysteresis(norm, t, t + 0.3 * (1.0 - t))
    if roi is not None:
        mask &= roi
    if holes is not None:
        _separate_holes(norm, mask, holes, cable_width_px)
    if suppress is not None:
        mask[suppress > 0] = 0
    k3 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    if cable_width_px >= 4.0:
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, k3)
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, k3)

    # Suppression by shape, part 1: anything a disk 3 cable widths across fits into is
    # not cable (where the cable runs past a hole the blob is wider, but never that wide
    # both ways); remove it together with a rim of half a cable width each side.
    d_fat = round(3.0 * cable_width_px) | 1
    fat = cv2.morphologyEx(
        mask, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d_fat, d_fat))
    )
    if np.any(fat):
        # Where the cable crosses itself a disk fits too, but only just: keep fat specks
        # smaller than a few disks.
        nf, flab, fstats, _ = cv2.connectedComponentsWithStats(fat, connectivity=8)
        big = np.zeros(nf, dtype=bool)
        big[1:] = fstats[1:, cv2.CC_STAT_AREA] >= 2.5 * d_fat**2
        fat = np.where(big[np.asarray(flab, dtype=np.intp)], 255, 0).astype(np.uint8)
    if np.any(fat):
        grow = round(1.0 * cable_width_px) | 1
        fat = cv2.dilate(fat, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (grow, grow)))
        mask[fat > 0] = 0

    # Part 2: blobs smaller than a few cable widths of cable (holes, specks).
    return drop_specks(np.asarray(mask, dtype=np.uint8), cable_width_px)


SPECK_EXTENT_WIDTHS = 4.0
"""A blob less than this many cable widths across is a speck, not cable (:func:`drop_specks`);
so is a piece of cable that an occluder cuts that short."""


def drop_specks(mask: Mask, cable_width_px: float) -> Mask:
    """``mask`` without the blobs too small to be a piece of cable (under 5 squared cable
    widths, or under :data:`SPECK_EXTENT_WIDTHS` cable widths across): holes, specks."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    min_area = 5.0 * cable_width_px**2
    min_extent = SPECK_EXTENT_WIDTHS * cable_width_px
    keep = np.zeros(n, dtype=bool)
    for i in range(1, n):
        extent = max(stats[i, cv2.CC_STAT_WIDTH], stats[i, cv2.CC_STAT_HEIGHT])
        keep[i] = stats[i, cv2.CC_STAT_AREA] >= min_area and extent >= min_extent
    return np.where(keep[np.asarray(labels, dtype=np.intp)], 255, 0).astype(np.uint8)
