"""Training and evaluation images for the learned tracer, drawn by the project's renderer.

Every image gets its own randomised look: the cable's colour (dark to white, saturated
colours), the plate's and the table's colours, a lighting gradient, a cast shadow, loose
pieces of cable and other objects, a screwdriver, blur, noise and camera tilt. The image
is rendered at the scale the network sees (the cable about ``NET_CABLE_WIDTH_PX`` wide,
jittered), with its label: where cable is seen.

A share of the images (``near_share``, the training script's ``--near-touching``) may lay
the cable with its tail folded back along itself a few millimetres away
(:func:`near_touching_lay`), another (``taut_share``, ``--taut``) in straight stretches
with rounded corners, as a cable pulled taut between fixtures lies (:func:`taut_lay`).

Seeds: training uses seeds from :data:`TRAIN_SEED_BASE` up; the evaluation bench draws
from 0 up, so no evaluation image was trained on.
"""

from __future__ import annotations

import colorsys
import dataclasses
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from craft_ui.annotate.calibration import pixel_scale_px_per_m
from craft_ui.annotate.clutter import min_distance_m
from craft_ui.annotate.errors import RenderError
from craft_ui.annotate.learned import NET_CABLE_WIDTH_PX
from craft_ui.annotate.render import (
    RenderOptions,
    default_camera,
    render_overhead,
    seeded_lay,
    smooth_lay,
)
from craft_ui.annotate.shapes import plate_rect_m
from craft_ui.board import Board, CableSpec
from craft_ui.geometry import arc_lengths, resample

TRAIN_SEED_BASE = 1_000_000
"""Training images use lay seeds from here up; evaluation images stay below."""


RGB = tuple[float, float, float]
Array = npt.NDArray[np.float64]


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


def make_sample(
    board: Board, seed: int, near_share: float = 0.0, taut_share: float = 0.0
) -> Sample:
    """Render training image ``seed`` of ``board`` (its camera dropped, so the renderer
    frames it with a random tilt); with probability ``near_share`` its cable's tail is
    folded back alongside itself (:func:`near_touching_lay`), with probability
    ``taut_share`` it lies in straight stretches (:func:`taut_lay`).

    Raises:
        RenderError: no lay of the cable fits the board with this seed.
    """
    rng = np.random.default_rng([seed, 15485863])
    w, h = net_size_px(board, float(rng.uniform(0.8, 1.25)))
    opt = random_look(seed, w, h)
    # The random lay never comes near itself; where a real cable does, the network must
    # still see two cables, not one thick one. Nor is it ever straight for long, while the
    # plate's bevelled edge and a screwdriver's shaft are: a cable pulled taut between
    # fixtures must still be cable.
    u = rng.random()
    lay = (
        near_touching_lay(board, seed)
        if u < near_share
        else taut_lay(board, seed)
        if u < near_share + taut_share
        else None
    )
    r = render_overhead(board.with_(camera=None), opt, centreline_board_m=lay)
    assert r.cable_px is not None
    return Sample(image_rgb=r.image_rgb, label=r.cable_px, board=board.name, seed=seed)


def make_samples(
    boards: Sequence[Board],
    n_images: int,
    seed: int,
    log: bool = False,
    near_share: float = 0.0,
    taut_share: float = 0.0,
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
            out.append(make_sample(board, s, near_share, taut_share))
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


# --------------------------------------------------------------------------------------
# Lays: the random lay kept on the plate, and a tail folded back along itself


PLATE_LAY_MARGINS_M = (0.06, 0.07)
"""Lay margins past the hole pattern that keep the whole cable on the plate (its border is
``PLATE_BORDER_M`` = 7.5 cm; the tracer looks at the plate only)."""

WIDER_LAY_MARGINS_M = (0.06, 0.08, 0.1, 0.12)
"""Margins tried in turn for a lay that must still end up on the plate: a long cable's lay
that needs more than the plate's border mostly still stays on it."""

NEAR_GAP_M = (0.001, 0.004)
"""Clear gap (edge to edge) between the two legs of a folded tail: 1 to 4 mm, a cable
passing close by itself, as a loop pulled tight or a tail fallen back alongside."""


def on_plate(board: Board, line_m: npt.ArrayLike) -> bool:
    """Whether the whole cable of centreline ``line_m`` lies on the plate."""
    lo, hi = plate_rect_m(board)
    r = board.cable.radius_m
    p = np.asarray(line_m, dtype=float)
    return bool(np.all((p >= lo + r) & (p <= hi - r)))


def _keeps_clear(board: Board, line_m: Array, min_gap_m: float) -> bool:
    """The checks of ``random_cable_lay`` on a finished centreline: on the plate, off the
    fixtures (F0's housing too once the cable has left it), and no two points further
    apart along the cable than three cable widths closer than two radii plus
    ``min_gap_m`` (it never touches itself)."""
    if not on_plate(board, line_m):
        return False
    r = board.cable.radius_m
    f0 = board.fixtures.by_id(0)
    for f in board.fixtures:
        keep = board.fixture_geometry[f.type].radius_m + r
        d = np.linalg.norm(line_m - board.grid.xy_of_hole(f.hole), axis=1)
        if f.id == 0:
            g0 = board.fixture_geometry[f0.type]
            keep = max(g0.radius_m, g0.length_m / 2.0) + r
            d = d[np.argmax(d > keep + 0.01) :] if np.any(d > keep + 0.01) else d[:0]
        if np.any(d < keep):
            return False
    s = arc_lengths(line_m)
    gap = 2.0 * r + min_gap_m
    for i in range(0, len(line_m), 4):
        far = np.abs(s - s[i]) > 6.0 * r
        if np.any(np.linalg.norm(line_m[far] - line_m[i], axis=1) < gap):
            return False
    return True


def plate_lay(board: Board, seed: int, max_seeds: int = 40) -> tuple[Array, int]:
    """The smooth random lay of the first seed from ``seed`` up whose cable lies wholly on
    the plate (a long cable on a crowded board fits only with a wider margin, which may
    take it off the plate), and that seed.

    Raises:
        RenderError: no seed of ``max_seeds`` gives one.
    """
    for k in range(seed, seed + max_seeds):
        try:
            lay = smooth_lay(seeded_lay(board, k, WIDER_LAY_MARGINS_M))
        except RenderError:
            continue
        if on_plate(board, lay):
            return lay, k
    raise RenderError(f"no lay of the cable stays on board '{board.name}''s plate")


def _fold_back(line_m: Array, side: float, tip_m: float, taper_m: float, gap_c_m: float) -> Array:
    """``line_m`` (2 mm spacing) continued by a U-turn ``tip_m`` wide to its ``side`` (+1
    left, −1 right) and a leg back along it whose distance from it (centre to centre)
    narrows from ``tip_m`` to ``gap_c_m`` over ``taper_m`` and then stays."""
    t = np.gradient(line_m, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    n = side * np.stack([-t[:, 1], t[:, 0]], axis=1)
    end, t_e, n_e = line_m[-1], t[-1], n[-1]
    phi = np.linspace(0.0, math.pi, max(8, math.ceil(math.pi * tip_m / 2.0 / 0.002)))[1:-1]
    centre = end + 0.5 * tip_m * n_e
    tip = centre + 0.5 * tip_m * (
        -np.cos(phi)[:, None] * n_e[None, :] + np.sin(phi)[:, None] * t_e[None, :]
    )
    back = arc_lengths(line_m)
    back = back[-1] - back  # distance back from the end
    x = np.clip(back / taper_m, 0.0, 1.0)
    d = gap_c_m + (tip_m - gap_c_m) * (1.0 - x * x * (3.0 - 2.0 * x))
    leg = (line_m + d[:, None] * n)[::-1]
    return np.concatenate([line_m, tip, leg])


def near_touching_lay(board: Board, seed: int, tries: int = 40) -> Array:
    """A smooth lay whose tail turns back and runs alongside itself with a clear gap of
    :data:`NEAR_GAP_M` (the random lay never comes closer to itself than four radii):
    the lay of a shorter cable, then a U-turn 3–5 cm wide whose return leg closes to the
    gap and stays there for 6–20 cm; the whole cable on the plate and off the fixtures.

    Raises:
        RenderError: no such lay in ``tries`` draws.
    """
    rng = np.random.default_rng([seed, 7727])
    r, length = board.cable.radius_m, board.cable.length_m
    for k in range(tries):
        tip = float(rng.uniform(0.03, 0.05))
        taper = float(rng.uniform(0.03, 0.06))
        close = float(rng.uniform(0.06, 0.2))
        gap = float(rng.uniform(*NEAR_GAP_M))
        budget = math.pi * tip / 2.0 + taper + close
        short = board.with_(cable=CableSpec(length_m=length - budget, radius_m=r))
        try:
            base = smooth_lay(seeded_lay(short, seed * 97 + k, PLATE_LAY_MARGINS_M))
        except RenderError:
            continue
        if arc_lengths(base)[-1] < budget + 0.05:
            continue
        for side in rng.permutation([-1.0, 1.0]):
            line = resample(_fold_back(base, float(side), tip, taper, 2.0 * r + gap), 0.002)
            s = arc_lengths(line)
            if s[-1] < length - 1e-3:
                continue
            line = line[s <= length + 1e-9]
            if _keeps_clear(board, line, NEAR_GAP_M[0] - 0.0003):
                return line
    raise RenderError(f"no lay with a folded tail fits board '{board.name}'")


TAUT_STRETCH_M = (0.06, 0.22)
"""Lengths of a taut lay's straight stretches."""

TAUT_CORNER_M = 0.03
"""Over how much cable a taut lay's corner is rounded (a moving average along it)."""

TAUT_CLEAR_M = 0.03
"""How close a taut lay's stretch comes to a fixture's hole, the plate's edge or an earlier
stretch of itself (centre lines; the finished lay is checked as every lay is)."""


def taut_lay(board: Board, seed: int, tries: int = 60) -> Array:
    """A lay in straight stretches of :data:`TAUT_STRETCH_M`, turning up to 115° between
    them at corners rounded over :data:`TAUT_CORNER_M`: a cable pulled taut between
    fixtures, from F0's cable exit, the whole cable on the plate, off the fixtures and
    never near itself. The random lay bends all along, and the straight lines of the
    training images were no cable (the plate's bevelled edge, a screwdriver's shaft): a
    network trained without taut lays lost straight stretches of the cable. On the eval's
    taut condition (seeds 0–7) it followed 91.6 % of the cable, to the end on 6 of 8
    images, where the classical tracer followed 99.8 %, on all 8.

    Raises:
        RenderError: no such lay in ``tries`` draws.
    """
    from craft_ui.annotate.shapes import connector_exit_m

    rng = np.random.default_rng([seed, 31337])
    length = board.cable.length_m
    lo, hi = plate_rect_m(board)
    lo, hi = lo + TAUT_CLEAR_M, hi - TAUT_CLEAR_M
    holes = np.array([board.grid.xy_of_hole(f.hole) for f in board.fixtures]).reshape(-1, 2)
    start, exit_u = connector_exit_m(board)
    spacing = 0.005
    recent = round(TAUT_CLEAR_M * 4.0 / 3.0 / spacing)  # the stretch's own start is near
    for _ in range(tries):
        pts = [start, start + 0.04 * exit_u]
        heading = math.atan2(exit_u[1], exit_u[0])
        laid = 0.04
        dense = resample(np.array(pts), spacing)
        while laid < length + 0.05:
            for _ in range(40):
                h = heading + float(rng.uniform(-2.0, 2.0))
                stretch = float(rng.uniform(*TAUT_STRETCH_M))
                end = pts[-1] + stretch * np.array([math.cos(h), math.sin(h)])
                seg = resample(np.array([pts[-1], end]), spacing)
                if np.any(seg < lo) or np.any(seg > hi):
                    continue
                if len(holes) and min_distance_m(seg, holes) < TAUT_CLEAR_M:
                    continue
                if len(dense) > recent and min_distance_m(seg, dense[:-recent]) < TAUT_CLEAR_M:
                    continue
                pts.append(end)
                heading, laid = h, laid + stretch
                dense = np.concatenate([dense, seg])
                break
            else:
                break  # boxed in: draw again
        if laid < length + 0.05:
            continue
        line = resample(np.array(pts), 0.002)
        k = 2 * round(TAUT_CORNER_M / 0.004) + 1
        padded = np.pad(line, ((k // 2, k // 2), (0, 0)), mode="edge")
        kernel = np.ones(k) / k
        rounded = np.stack([np.convolve(padded[:, i], kernel, mode="valid") for i in (0, 1)], 1)
        rounded[0] = line[0]  # leaves F0 where the connector holds it
        rounded = resample(rounded, 0.002)
        s = arc_lengths(rounded)
        if s[-1] < length:
            continue
        rounded = rounded[s <= length + 1e-9]
        if _keeps_clear(board, rounded, 0.004):
            return rounded
    raise RenderError(f"no taut lay of the cable fits board '{board.name}'")
