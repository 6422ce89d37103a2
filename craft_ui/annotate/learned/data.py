"""Training and evaluation images for the learned tracer, drawn by the project's renderer.

Every image gets its own randomised look: the cable's colour (dark to white, saturated
colours), the plate's and the table's colours, a lighting gradient, a cast shadow, loose
pieces of cable and other objects, a screwdriver, blur, noise and camera tilt. The image
is rendered at the scale the network sees (the cable about ``NET_CABLE_WIDTH_PX`` wide,
jittered), with its label: where cable is seen.

Seeds: training uses seeds from :data:`TRAIN_SEED_BASE` up; the evaluation bench draws
from 0 up, so no evaluation image was trained on.
"""

from __future__ import annotations

import colorsys
import dataclasses
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from craft_ui.annotate.calibration import pixel_scale_px_per_m
from craft_ui.annotate.learned import NET_CABLE_WIDTH_PX
from craft_ui.annotate.render import RenderOptions, default_camera, render_overhead
from craft_ui.board import Board

TRAIN_SEED_BASE = 1_000_000
"""Training images use lay seeds from here up; evaluation images stay below."""


RGB = tuple[float, float, float]


def _grey(v: float, rng: np.random.Generator, tint: float = 0.04) -> RGB:
    c = np.clip(v + rng.uniform(-tint, tint, 3), 0.0, 1.0)
    return (float(c[0]), float(c[1]), float(c[2]))


def _hsv(rng: np.random.Generator, s: tuple[float, float], v: tuple[float, float]) -> RGB:
    r, g, b = colorsys.hsv_to_rgb(
        float(rng.uniform(0.0, 1.0)), float(rng.uniform(*s)), float(rng.uniform(*v))
    )
    return (r, g, b)


def cable_colour(kind: str, rng: np.random.Generator) -> RGB:
    """A cable colour of a kind: "dark", "grey", "white" or "colour" (saturated)."""
    if kind == "dark":
        return _grey(float(rng.uniform(0.04, 0.25)), rng, 0.02)
    if kind == "grey":
        return _grey(float(rng.uniform(0.35, 0.65)), rng)
    if kind == "white":
        return _grey(float(rng.uniform(0.85, 1.0)), rng, 0.03)
    return _hsv(rng, (0.5, 1.0), (0.35, 1.0))


def _luma(c: RGB) -> float:
    return 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]


def plate_colour(cable: RGB, rng: np.random.Generator) -> RGB:
    """A plate colour a person tells apart from the cable at a glance (mostly light grey
    aluminium, sometimes a colour or a dark plate)."""
    for _ in range(50):
        u = rng.random()
        if u < 0.7:
            plate = _grey(float(rng.uniform(0.6, 0.92)), rng)
        elif u < 0.85:
            plate = _hsv(rng, (0.1, 0.6), (0.5, 0.95))
        else:
            plate = _grey(float(rng.uniform(0.15, 0.45)), rng)
        if (
            np.linalg.norm(np.subtract(plate, cable)) > 0.22
            and abs(_luma(plate) - _luma(cable)) > 0.08
        ):
            return plate
    return (0.8, 0.8, 0.8) if _luma(cable) < 0.5 else (0.3, 0.3, 0.3)


CABLE_KINDS = ("dark", "grey", "white", "colour")


def random_look(seed: int, width_px: int, height_px: int) -> RenderOptions:
    """Randomised render options for training image ``seed``."""
    rng = np.random.default_rng([seed, 104729])
    kind = CABLE_KINDS[int(rng.choice(4, p=[0.25, 0.25, 0.2, 0.3]))]
    cable = cable_colour(kind, rng)
    loose = int(rng.integers(1, 4)) if rng.random() < 0.5 else 0
    return RenderOptions(
        seed=seed,
        width_px=width_px,
        height_px=height_px,
        tilt_deg=float(rng.uniform(0.0, 30.0)),
        lighting=float(rng.uniform(0.0, 1.0)),
        noise=float(rng.uniform(0.0, 10.0)),
        blur_px=float(rng.uniform(0.0, 1.2)),
        distractor=bool(rng.random() < 0.3),
        cable_rgb=cable,
        plate_rgb=plate_colour(cable, rng),
        table_rgb=_hsv(rng, (0.0, 0.7), (0.1, 0.9)),
        loose_cables=loose,
        loose_cable_rgb=None
        if rng.random() < 0.5
        else cable_colour(CABLE_KINDS[int(rng.integers(4))], rng),
        objects=int(rng.integers(1, 5)) if rng.random() < 0.4 else 0,
        shadow=float(rng.uniform(0.2, 0.6)) if rng.random() < 0.4 else 0.0,
    )


def net_size_px(board: Board, scale: float = 1.0) -> tuple[int, int]:
    """The 16:9 image size at which the default camera shows the board's cable
    ``scale`` × :data:`NET_CABLE_WIDTH_PX` wide."""
    cam = default_camera(board, 1280, 720)
    width = 2.0 * board.cable.radius_m * pixel_scale_px_per_m(cam, np.array(board.grid.size_m) / 2)
    f = NET_CABLE_WIDTH_PX * scale / width
    return max(64, round(1280 * f)), max(64, round(720 * f))


@dataclasses.dataclass(frozen=True, eq=False)
class Sample:
    """One training image at the network's scale and its label (0–255: cable seen)."""

    image_rgb: npt.NDArray[np.uint8]
    label: npt.NDArray[np.uint8]
    board: str
    seed: int


def make_sample(board: Board, seed: int) -> Sample:
    """Render training image ``seed`` of ``board`` (its camera dropped, so the renderer
    frames it with a random tilt).

    Raises:
        RenderError: no lay of the cable fits the board with this seed.
    """
    rng = np.random.default_rng([seed, 15485863])
    w, h = net_size_px(board, float(rng.uniform(0.8, 1.25)))
    opt = random_look(seed, w, h)
    r = render_overhead(board.with_(camera=None), opt)
    assert r.cable_px is not None
    return Sample(image_rgb=r.image_rgb, label=r.cable_px, board=board.name, seed=seed)


def make_samples(
    boards: Sequence[Board], n_images: int, seed: int, log: bool = False
) -> list[Sample]:
    """``n_images`` training samples over ``boards`` in turn (a seed whose lay does not fit
    is skipped)."""
    from craft_ui.errors import CraftError

    out: list[Sample] = []
    k = 0
    while len(out) < n_images:
        board = boards[k % len(boards)]
        s = TRAIN_SEED_BASE + seed * 100_000 + k
        k += 1
        try:
            out.append(make_sample(board, s))
        except CraftError:
            continue
        if log and len(out) % 50 == 0:
            print(f"  rendered {len(out)}/{n_images} training images", flush=True)
        if k > 4 * n_images + 100:
            break
    return out


def crop_centres(
    label: npt.NDArray[np.uint8], rng: np.random.Generator, n: int
) -> list[tuple[int, int]]:
    """Crop centres: two in three on the cable (where the work is), the rest anywhere."""
    h, w = label.shape
    ys, xs = np.nonzero(label > 127)
    out = []
    for _ in range(n):
        if len(ys) and rng.random() < 0.67:
            i = int(rng.integers(len(ys)))
            out.append((int(xs[i]), int(ys[i])))
        else:
            out.append((int(rng.integers(w)), int(rng.integers(h))))
    return out
