"""Synthetic overhead images of a board, with their ground truth.

The board is drawn top-down into a supersampled texture in board-frame metres (plate with
its hole grid, every fixture with its real footprint and yaw, shadows, the cable as a
shaded tube lying along :func:`craft_ui.geometry.random_cable_lay`), then warped into a
pinhole camera's image through ``H_pixel_from_board`` and filtered down (anti-aliasing).
Fixture tops are drawn with the parallax of their height when the camera's K and
T_cam_board are known. Lighting gradient, blur and noise are applied in the image.

Pixel convention: integer (u, v) is the centre of a pixel (OpenCV's convention).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicSpline

from craft_ui.annotate.calibration import camera_from_pose, check_camera_sees_board
from craft_ui.annotate.errors import CalibrationError, RenderError
from craft_ui.annotate.shapes import (
    HOLE_RADIUS_M,
    box_m,
    circle_m,
    connector_exit_m,
    footprint_m,
    local_to_board,
    plate_rect_m,
    top_offset_m,
)
from craft_ui.board import Board, Camera, Fixture, FixtureType
from craft_ui.geometry import arc_lengths, random_cable_lay

Array = npt.NDArray[np.float64]

TRUTH_SCHEMA = "craft_ui.render_truth/1"
"""The ``schema`` value of a ``*.truth.json`` file written beside a rendered image."""

CAMERA_DISTANCE_M = 1.0
"""Distance from the default camera to the board centre (a typical overhead mount)."""

_LIGHT_DIR = np.array([-0.55, -0.35])
"""Direction (board frame) in which shadows fall; the key light sits the other way."""

# RGB colours, 0–1.
_PLATE = np.array([0.78, 0.79, 0.80])
_TABLE = np.array([0.36, 0.41, 0.38])
_HOLE = np.array([0.26, 0.26, 0.28])
_HOLE_RIM = np.array([0.55, 0.56, 0.58])
_CABLE = np.array([0.11, 0.11, 0.13])
_CABLE_SHEEN = np.array([0.22, 0.22, 0.25])
_CABLE_HIGHLIGHT = np.array([0.36, 0.36, 0.40])
_FIXTURE_COLOURS: dict[FixtureType, np.ndarray] = {
    FixtureType.PEG: np.array([0.80, 0.80, 0.83]),
    FixtureType.C_CLIP: np.array([0.48, 0.66, 0.92]),
    FixtureType.U_CLIP: np.array([0.95, 0.62, 0.26]),
    FixtureType.Y_CLIP: np.array([0.50, 0.80, 0.46]),
    FixtureType.CONNECTOR: np.array([0.92, 0.90, 0.80]),
}
_DISTRACTOR = np.array([0.22, 0.06, 0.06])
_DISTRACTOR_METAL = np.array([0.72, 0.73, 0.76])


@dataclasses.dataclass(frozen=True)
class RenderOptions:
    """What to render.

    Attributes:
        seed: seed of the cable's random lay (and of the noise and distractor placement).
        width_px, height_px: image size.
        tilt_deg: camera tilt from straight down (only when the renderer chooses the camera).
        lighting: strength of the lighting gradient and vignette, 0 (even) … 1 (strong).
        noise: Gaussian pixel noise sigma on the 0–255 scale.
        blur_px: Gaussian blur sigma, pixels (defocus).
        distractor: put a dark tool (a screwdriver) on the board, clear of the cable.
        supersample: texture and warp oversampling factor (anti-aliasing).
        cable_rgb: the cable's colour (RGB, 0–1); None is the default near-black cable.
        plate_rgb: the plate's colour; None is the default light aluminium.
        table_rgb: the colour of the table around the plate; None is the default green-grey.
        loose_cables: how many loose pieces of cable (not plugged in anywhere) lie on the
            board, clear of the cable and the fixtures.
        loose_cable_rgb: their colour; None draws them in the cable's colour.
        objects: how many other objects (boxes, rolls of tape) lie on the board, clear of
            the cable.
        shadow: strength (0–1) of a large soft shadow cast across the board (a person or an
            arm between the light and the board); 0 is none.
    """

    seed: int = 0
    width_px: int = 1280
    height_px: int = 720
    tilt_deg: float = 0.0
    lighting: float = 0.0
    noise: float = 0.0
    blur_px: float = 0.0
    distractor: bool = False
    supersample: int = 2
    cable_rgb: tuple[float, float, float] | None = None
    plate_rgb: tuple[float, float, float] | None = None
    table_rgb: tuple[float, float, float] | None = None
    loose_cables: int = 0
    loose_cable_rgb: tuple[float, float, float] | None = None
    objects: int = 0
    shadow: float = 0.0

    def __post_init__(self) -> None:
        if not (64 <= self.width_px <= 4096 and 64 <= self.height_px <= 4096):
            raise RenderError(
                f"image size {self.width_px}×{self.height_px} is out of range; use 64…4096 px per side"
            )
        if not (0.0 <= self.tilt_deg <= 60.0):
            raise RenderError(f"tilt {self.tilt_deg:g}° is out of range; use 0…60 degrees")
        if not (0.0 <= self.lighting <= 1.0):
            raise RenderError(f"lighting {self.lighting:g} is out of range; use 0…1")
        if not (0.0 <= self.noise <= 64.0):
            raise RenderError(f"noise sigma {self.noise:g} is out of range; use 0…64 (0–255 scale)")
        if not (0.0 <= self.blur_px <= 20.0):
            raise RenderError(f"blur sigma {self.blur_px:g} px is out of range; use 0…20 px")
        if not (1 <= self.supersample <= 4):
            raise RenderError(f"supersample {self.supersample} is out of range; use 1…4")
        for name in ("cable_rgb", "plate_rgb", "table_rgb", "loose_cable_rgb"):
            c = getattr(self, name)
            if c is not None and (len(c) != 3 or not all(0.0 <= float(v) <= 1.0 for v in c)):
                raise RenderError(f"{name} must be three values in 0…1 (RGB)")
        if not (0 <= self.loose_cables <= 8 and 0 <= self.objects <= 8):
            raise RenderError("loose_cables and objects must each be 0…8")
        if not (0.0 <= self.shadow <= 1.0):
            raise RenderError(f"shadow {self.shadow:g} is out of range; use 0…1")

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True, eq=False)
class RenderTruth:
    """Ground truth of a rendered image.

    Attributes:
        seed: the lay seed.
        image_size_px: (width, height).
        camera: the camera the image was rendered with (H, and K, T_cam_board when known).
        cable_radius_m: cable radius drawn.
        centreline_board_m: (N, 2) cable centreline from F0's exit to the free end, metres.
        centreline_px: the same points in pixels.
        distractor_board_m: outline of the distractor on the board, or None.
        options: the render options.
    """

    seed: int
    image_size_px: tuple[int, int]
    camera: Camera
    cable_radius_m: float
    centreline_board_m: Array
    centreline_px: Array
    distractor_board_m: Array | None
    options: RenderOptions

    def to_json(self) -> dict[str, Any]:
        cam = self.camera
        return {
            "schema": TRUTH_SCHEMA,
            "seed": self.seed,
            "image_size_px": list(self.image_size_px),
            "H_pixel_from_board": [list(r) for r in cam.H_pixel_from_board],
            "K": [list(r) for r in cam.K] if cam.K is not None else None,
            "T_cam_board": [list(r) for r in cam.T_cam_board]
            if cam.T_cam_board is not None
            else None,
            "cable_radius_m": self.cable_radius_m,
            "centreline_board_m": np.round(self.centreline_board_m, 6).tolist(),
            "centreline_px": np.round(self.centreline_px, 3).tolist(),
            "distractor_board_m": (
                np.round(self.distractor_board_m, 6).tolist()
                if self.distractor_board_m is not None
                else None
            ),
            "options": self.options.to_json(),
        }


@dataclasses.dataclass(frozen=True, eq=False)
class Rendering:
    """A rendered image (H×W×3 RGB uint8) and its ground truth.

    ``cable_px`` (H×W uint8, 0–255, anti-aliased) is where cable is seen: the cable and any
    loose pieces, less what fixtures hide; None where the renderer does not know it."""

    image_rgb: npt.NDArray[np.uint8]
    truth: RenderTruth
    cable_px: npt.NDArray[np.uint8] | None = None


# --------------------------------------------------------------------------------------
# Camera


def _view_corners_m(board: Board, margin_m: float = 0.012) -> Array:
    lo, hi = plate_rect_m(board)
    lo, hi = lo - margin_m, hi + margin_m
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])


def default_camera(board: Board, width_px: int, height_px: int, tilt_deg: float = 0.0) -> Camera:
    """A pinhole camera that frames the whole plate (plus a small margin) in a
    ``width_px``×``height_px`` image, looking at the plate centre from
    :data:`CAMERA_DISTANCE_M`, tilted by ``tilt_deg`` about the image's horizontal axis.

    The board is turned in the image (x down or x right) whichever way fills it better.
    """
    corners = _view_corners_m(board)
    target = np.append(corners.mean(axis=0), 0.0)
    t = math.radians(tilt_deg)
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    # Rows are the camera axes in board coordinates; both views look straight down (z_c = -z_b)
    # without a mirror.
    for rows in (
        np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
        np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]),
    ):
        xc, yc, zc = rows
        R = np.stack(
            [xc, math.cos(t) * yc + math.sin(t) * zc, -math.sin(t) * yc + math.cos(t) * zc]
        )
        C = target - CAMERA_DISTANCE_M * R[2]
        tvec = -R @ C
        pc = np.concatenate([corners, np.zeros((4, 1))], axis=1) @ R.T + tvec
        xn, yn = pc[:, 0] / pc[:, 2], pc[:, 1] / pc[:, 2]
        f = min(
            (width_px / 2.0) / max(float(np.max(np.abs(xn))), 1e-9),
            (height_px / 2.0) / max(float(np.max(np.abs(yn))), 1e-9),
        )
        if best is None or f > best[0]:
            best = (f, R, tvec)
    assert best is not None
    f, R, tvec = best
    K = np.array([[f, 0.0, (width_px - 1) / 2.0], [0.0, f, (height_px - 1) / 2.0], [0.0, 0.0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = tvec
    return camera_from_pose(K, T, (width_px, height_px))


def render_camera(board: Board, options: RenderOptions) -> Camera:
    """The camera a render uses: the board's own camera if it has one (scaled to the
    requested size if that differs), else :func:`default_camera`.

    Raises:
        RenderError: a tilt was asked for a board whose camera is fixed.
        CalibrationError: the board's camera does not frame the board.
    """
    size = (options.width_px, options.height_px)
    cam = board.camera
    if cam is None:
        return default_camera(board, options.width_px, options.height_px, options.tilt_deg)
    if options.tilt_deg != 0.0:
        raise RenderError(
            f"board '{board.name}' has a calibrated camera, so the view is fixed; drop --tilt-deg "
            f"or remove the board's camera to let the renderer choose one"
        )
    if cam.image_size_px is not None and tuple(cam.image_size_px) != size:
        sx = size[0] / cam.image_size_px[0]
        sy = size[1] / cam.image_size_px[1]
        # Pixel centres sit at integers, so scaling about the corner (-0.5, -0.5).
        S = np.array([[sx, 0.0, 0.5 * (sx - 1.0)], [0.0, sy, 0.5 * (sy - 1.0)], [0.0, 0.0, 1.0]])
        H = S @ cam.H
        H = H / H[2, 2]
        K = (
            None
            if cam.K is None
            else tuple(tuple(float(v) for v in r) for r in S @ np.asarray(cam.K))
        )
        cam = Camera(
            H_pixel_from_board=tuple(tuple(float(v) for v in r) for r in H),  # type: ignore[arg-type]
            image_size_px=size,
            K=K,  # type: ignore[arg-type]
            T_cam_board=cam.T_cam_board,
            reprojection_error_px=cam.reprojection_error_px,
        )
    elif cam.image_size_px is None:
        cam = dataclasses.replace(cam, image_size_px=size)
    check_camera_sees_board(board, cam, size)
    return cam


# --------------------------------------------------------------------------------------
# Texture drawing (board frame)


class _Texture:
    """A float RGB canvas over a board-frame rectangle at ``ppm`` pixels per metre."""

    def __init__(self, lo: Array, hi: Array, ppm: float, table: Array = _TABLE) -> None:
        self.lo = lo
        self.ppm = ppm
        self.w = math.ceil((hi[0] - lo[0]) * ppm) + 1
        self.h = math.ceil((hi[1] - lo[1]) * ppm) + 1
        self.img = np.empty((self.h, self.w, 3), np.float32)
        self.img[:] = table
        # Where cable is seen (0–1): drawn with the cable, cleared by what covers it.
        self.label = np.zeros((self.h, self.w), np.float32)

    def px(self, pts_m: npt.ArrayLike) -> npt.NDArray[np.int32]:
        """Board points → fixed-point texture pixels (``shift`` = 4 fractional bits)."""
        p = (np.asarray(pts_m, dtype=float) - self.lo) * self.ppm
        return np.round(p * 16.0).astype(np.int32)

    def H_board_from_tex(self) -> Array:
        s = 1.0 / self.ppm
        return np.array([[s, 0.0, self.lo[0]], [0.0, s, self.lo[1]], [0.0, 0.0, 1.0]])

    def mask(self) -> npt.NDArray[np.uint8]:
        return np.zeros((self.h, self.w), np.uint8)

    def fill(self, poly_m: npt.ArrayLike, colour: npt.ArrayLike) -> None:
        cv2.fillPoly(self.img, [self.px(poly_m)], _c(colour), cv2.LINE_AA, shift=4)
        cv2.fillPoly(self.label, [self.px(poly_m)], (0.0,), cv2.LINE_AA, shift=4)

    def cable(self, line_m: npt.ArrayLike, width_m: float) -> None:
        """Mark a cable's visible extent in the label (its colours are drawn separately)."""
        t = max(1, round(width_m * self.ppm))
        cv2.polylines(self.label, [self.px(line_m)], False, (1.0,), t, cv2.LINE_AA, shift=4)

    def outline(self, poly_m: npt.ArrayLike, colour: npt.ArrayLike, width_m: float) -> None:
        t = max(1, round(width_m * self.ppm))
        cv2.polylines(self.img, [self.px(poly_m)], True, _c(colour), t, cv2.LINE_AA, shift=4)

    def shade(self, mask: npt.NDArray[np.uint8], strength: float, blur_m: float) -> None:
        """Darken where ``mask`` is set (a soft shadow)."""
        k = max(1, round(blur_m * self.ppm)) | 1
        m = cv2.GaussianBlur(mask, (0, 0), k / 2.0).astype(np.float32) / 255.0
        self.img *= (1.0 - strength * m)[:, :, None]

    def cable_shadow(self, line_m: Array, radius_m: float) -> None:
        """Cast the soft shadow of a cable lying on the board away from the key light."""
        shadow = self.mask()
        cv2.polylines(
            shadow,
            [self.px(line_m + 0.5 * radius_m * _LIGHT_DIR)],
            False,
            (255,),
            max(1, round(2 * radius_m * self.ppm)),
            cv2.LINE_AA,
            shift=4,
        )
        self.shade(shadow, 0.22, 0.0025)

    def flat_shadow(self, poly_m: Array) -> None:
        """Cast the soft shadow of an object lying flat on the board (a few mm high) away
        from the key light."""
        shadow = self.mask()
        _mask_poly(self, shadow, poly_m + 0.006 * _LIGHT_DIR)
        self.shade(shadow, 0.3, 0.004)


def _c(colour: npt.ArrayLike) -> tuple[float, float, float]:
    c = np.asarray(colour, dtype=float)
    return (float(c[0]), float(c[1]), float(c[2]))


def _mask_poly(tex: _Texture, mask: npt.NDArray[np.uint8], poly_m: npt.ArrayLike) -> None:
    cv2.fillPoly(mask, [tex.px(poly_m)], (255,), cv2.LINE_AA, shift=4)


def _fixture_parts(board: Board, f: Fixture) -> list[tuple[Array, np.ndarray]]:
    """The top faces of a fixture as (polygon, colour), drawn in order."""
    g = board.fixture_geometry[f.type]
    c = board.grid.xy_of_hole(f.hole)
    yaw = f.yaw_rad
    col = _FIXTURE_COLOURS[f.type]
    if f.type is FixtureType.PEG:
        return [
            (circle_m(c, g.radius_m, 48), col * 0.88),
            (circle_m(c, g.radius_m * 0.78, 48), col),
            (circle_m(c, g.radius_m * 0.35, 32), col * 1.08),
        ]
    if f.type is FixtureType.C_CLIP:
        wall = min(0.003, g.radius_m * 0.4)
        r_in = g.radius_m - wall
        half_gap_out = math.asin(min(0.99, (g.slot_width_m / 2.0) / g.radius_m))
        half_gap_in = math.asin(min(0.99, (g.slot_width_m / 2.0) / r_in))
        a_out = np.linspace(half_gap_out, 2.0 * math.pi - half_gap_out, 56)
        a_in = np.linspace(2.0 * math.pi - half_gap_in, half_gap_in, 56)
        ring = np.concatenate(
            [
                g.radius_m * np.stack([np.cos(a_out), np.sin(a_out)], axis=1),
                r_in * np.stack([np.cos(a_in), np.sin(a_in)], axis=1),
            ]
        )
        return [(local_to_board(c, yaw, ring), col)]
    half_l, half_w, s = g.length_m / 2.0, g.radius_m, g.slot_width_m / 2.0
    if f.type is FixtureType.U_CLIP:
        base = (box_m(c, yaw, half_l, half_w), col * 0.62)
        walls = [
            local_to_board(
                c, yaw, [[-half_l, s], [half_l, s], [half_l, half_w], [-half_l, half_w]]
            ),
            local_to_board(
                c, yaw, [[-half_l, -s], [half_l, -s], [half_l, -half_w], [-half_l, -half_w]]
            ),
        ]
        return [base] + [(w, col) for w in walls]
    if f.type is FixtureType.Y_CLIP:
        base = (box_m(c, yaw, half_l, half_w), col * 0.62)
        flare = s + 0.55 * (half_w - s)
        walls = []
        for sgn in (1.0, -1.0):
            walls.append(
                local_to_board(
                    c,
                    yaw,
                    [
                        [-half_l, sgn * s],
                        [0.1 * half_l, sgn * s],
                        [half_l, sgn * flare],
                        [half_l, sgn * half_w],
                        [-half_l, sgn * half_w],
                    ],
                )
            )
        return [base] + [(w, col) for w in walls]
    # Connector: a housing whose cable exit faces +yaw, with the socket face and a boot.
    body = (box_m(c, yaw, half_l, half_w), col)
    face = (box_m(c, yaw, 0.12 * half_l, half_w * 0.8, offset_u_m=0.82 * half_l), col * 0.8)
    latch = (box_m(c, yaw, 0.45 * half_l, 0.25 * half_w, offset_u_m=-0.3 * half_l), col * 0.9)
    return [body, face, latch]


def _draw_fixture(tex: _Texture, board: Board, camera: Camera, f: Fixture) -> None:
    g = board.fixture_geometry[f.type]
    c = board.grid.xy_of_hole(f.hole)
    off = top_offset_m(camera, c, g.height_m)
    foot = footprint_m(board, f)
    col = _FIXTURE_COLOURS[f.type]
    if np.linalg.norm(off) > 0.0:
        # Side walls seen in perspective: the hull of the footprint and the raised top.
        side = cv2.convexHull(np.concatenate([foot, foot + off]).astype(np.float32))[:, 0, :]
        tex.fill(side, col * 0.55)
    for poly, colour in _fixture_parts(board, f):
        tex.fill(poly + off, np.clip(colour, 0.0, 1.0))
    tex.outline(foot + off, col * 0.7, 0.0006)


def _distractor_outline(centre: Array, yaw: float) -> tuple[Array, Array]:
    """A screwdriver: dark handle (outline returned for the truth) and a metal shaft."""
    handle = local_to_board(
        centre,
        yaw,
        [
            [-0.045, -0.010],
            [0.035, -0.011],
            [0.045, -0.006],
            [0.045, 0.006],
            [0.035, 0.011],
            [-0.045, 0.010],
        ],
    )
    shaft = box_m(centre, yaw, 0.035, 0.0022, offset_u_m=0.080)
    return handle, shaft


def _place_distractor(
    board: Board, rng: np.random.Generator, cable_m: Array, lo: Array, hi: Array
) -> tuple[Array, Array] | None:
    obstacles = [
        (board.grid.xy_of_hole(f.hole), board.fixture_geometry[f.type].radius_m)
        for f in board.fixtures
    ]
    for _ in range(400):
        centre = rng.uniform(lo + 0.07, hi - 0.07)
        yaw = float(rng.uniform(-math.pi, math.pi))
        handle, shaft = _distractor_outline(centre, yaw)
        pts = np.concatenate([handle, shaft])
        u = np.array([math.cos(yaw), math.sin(yaw)])
        axis = centre + np.linspace(-0.045, 0.115, 17)[:, None] * u
        dense = np.concatenate([pts, axis])
        if np.any(pts < lo + 0.01) or np.any(pts > hi - 0.01):
            continue
        d_cable = (
            np.min(np.linalg.norm(cable_m[:, None, :] - dense[None, :, :], axis=2))
            if len(cable_m)
            else np.inf
        )
        if d_cable < 0.035:
            continue
        if any(np.min(np.linalg.norm(dense - c, axis=1)) < r + 0.02 for c, r in obstacles):
            continue
        return handle, shaft
    return None


def apply_imaging(
    image_rgb: npt.NDArray[np.uint8], options: RenderOptions, rng: np.random.Generator
) -> npt.NDArray[np.uint8]:
    """The camera's imperfections on a clean image: lighting gradient and vignette, blur,
    pixel noise (in that order, as light, lens and sensor)."""
    h, w = image_rgb.shape[:2]
    out = image_rgb.astype(np.float32)
    if options.lighting > 0.0:
        a = float(rng.uniform(0.0, 2.0 * math.pi))
        uu, vv = np.meshgrid(
            np.linspace(-1.0, 1.0, w, dtype=np.float32),
            np.linspace(-1.0, 1.0, h, dtype=np.float32),
        )
        ramp = 0.5 * (1.0 + (math.cos(a) * uu + math.sin(a) * vv) / math.sqrt(2.0))
        vignette = (uu**2 + vv**2) / 2.0
        gain = 1.0 - options.lighting * (0.5 * ramp + 0.25 * vignette) + 0.15 * options.lighting
        out *= gain[:, :, None]
    if options.shadow > 0.0:
        out *= (1.0 - options.shadow * _cast_shadow(w, h, rng))[:, :, None]
    if options.blur_px > 0.0:
        out = cv2.GaussianBlur(out, (0, 0), options.blur_px)
    if options.noise > 0.0:
        out += rng.normal(0.0, options.noise, out.shape).astype(np.float32)
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


def _cast_shadow(w: int, h: int, rng: np.random.Generator) -> npt.NDArray[np.float32]:
    """A large soft shadow (0–1) of something between the light and the board: a blurred
    random polygon over a third to a half of the image."""
    m = np.zeros((h, w), np.uint8)
    c = rng.uniform([0.2 * w, 0.2 * h], [0.8 * w, 0.8 * h])
    n = int(rng.integers(5, 9))
    ang = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
    rad = rng.uniform(0.25, 0.55, n) * min(w, h)
    pts = c + np.stack([np.cos(ang), np.sin(ang)], axis=1) * rad[:, None] * [1.5, 1.0]
    cv2.fillPoly(m, [np.round(pts).astype(np.int32)], (255,))
    soft = float(rng.uniform(0.01, 0.05)) * max(w, h)
    return (cv2.GaussianBlur(m, (0, 0), soft).astype(np.float32) / 255.0).astype(np.float32)


SIM_LAY_MARGINS_M = (0.06, 0.12, 0.2)
"""The simulator's lay margins: a long cable on a crowded board that does not fit within
6 cm of the hole pattern spills further onto the table."""


def seeded_lay(board: Board, seed: int, margins_m: tuple[float, ...] = (0.06,)) -> Array:
    """``random_cable_lay(board, seed)``, with wider margins tried in turn if it does not fit.

    Raises:
        RenderError: no lay fits within any of the margins.
    """
    last = ""
    for margin in margins_m:
        try:
            return random_cable_lay(board, seed, margin_m=margin)
        except ValueError as err:
            last = str(err)
    raise RenderError(f"{last}; use a larger board or a shorter cable")


def smooth_lay(lay_m: npt.ArrayLike, spacing_m: float = 0.002) -> Array:
    """A lay polyline as the smooth curve a real cable takes through its vertices: a cubic
    spline in arc length, sampled every ``spacing_m`` (both ends kept)."""
    p = np.asarray(lay_m, dtype=float)
    s = arc_lengths(p)
    keep = np.concatenate([[True], np.diff(s) > 1e-9])
    p, s = p[keep], s[keep]
    if len(p) < 3:
        return p
    spline = CubicSpline(s, p, axis=0, bc_type="natural")
    n = max(math.ceil(s[-1] / spacing_m), 1)
    return np.asarray(spline(np.linspace(0.0, s[-1], n + 1)), dtype=float)


def render_overhead(
    board: Board,
    options: RenderOptions | None = None,
    *,
    camera: Camera | None = None,
    centreline_board_m: npt.ArrayLike | None = None,
    draw_cable: bool = True,
    lay_margins_m: tuple[float, ...] = (0.06,),
) -> Rendering:
    """Render a synthetic overhead image of ``board``.

    Args:
        board: the board to draw.
        options: render options (defaults: seed 0, 1280×720, straight down, clean).
        camera: the camera to render with; default :func:`render_camera` (the board's own
            camera if it has one).
        centreline_board_m: draw this cable centreline (metres, from F0's exit) instead of
            ``random_cable_lay(board, seed)``; e.g. a simulated cable state or a test case.
        draw_cable: False draws the board without its cable (the truth centreline is then
            empty).
        lay_margins_m: how far past the hole pattern the random lay may wander, tried in
            turn until one fits (:data:`SIM_LAY_MARGINS_M` lets a long cable on a crowded
            board spill onto the table, as the simulator does).

    Raises:
        RenderError: bad options, or no lay of the cable fits the board.
        CalibrationError: the camera does not frame the board.
    """
    opt = options or RenderOptions()
    cam = camera if camera is not None else render_camera(board, opt)
    W, Hh = opt.width_px, opt.height_px
    if camera is not None:
        check_camera_sees_board(board, cam, (W, Hh))
    if not draw_cable:
        cable = np.zeros((0, 2))
    elif centreline_board_m is None:
        cable = smooth_lay(seeded_lay(board, opt.seed, lay_margins_m))
    else:
        cable = np.asarray(centreline_board_m, dtype=float)
        if (
            cable.ndim != 2
            or cable.shape[1] != 2
            or len(cable) < 2
            or not np.all(np.isfinite(cable))
        ):
            raise RenderError("the cable centreline must be N ≥ 2 finite (x, y) board points")
    rng = np.random.default_rng([opt.seed, 7919])
    ss = opt.supersample
    lo_plate, hi_plate = plate_rect_m(board)

    # Texture covering everything the camera sees of the board plane near the plate.
    try:
        H_board_from_px = np.linalg.inv(cam.H)
    except np.linalg.LinAlgError:
        raise CalibrationError("camera H_pixel_from_board is singular") from None
    img_corners = np.array([[-1.0, -1.0], [W, -1.0], [W, Hh], [-1.0, Hh]])
    seen = cam.board_from_pixel(img_corners)
    lo = np.maximum(np.minimum(seen.min(axis=0), lo_plate) - 0.01, lo_plate - 0.25)
    hi = np.minimum(np.maximum(seen.max(axis=0), hi_plate) + 0.01, hi_plate + 0.25)
    probe = np.array(
        [
            [lo_plate[0], lo_plate[1]],
            [hi_plate[0], hi_plate[1]],
            [lo_plate[0], hi_plate[1]],
            [hi_plate[0], lo_plate[1]],
        ]
    )
    scale = 0.0
    for p in probe:
        eps = 1e-3
        q = cam.pixel_from_board(np.stack([p, p + np.array([eps, 0.0]), p + np.array([0.0, eps])]))
        scale = max(scale, np.linalg.norm(q[1] - q[0]) / eps, np.linalg.norm(q[2] - q[0]) / eps)
    ppm = float(min(ss * 1.15 * scale, 12000.0))
    plate_rgb = np.asarray(opt.plate_rgb, dtype=float) if opt.plate_rgb is not None else _PLATE
    table_rgb = np.asarray(opt.table_rgb, dtype=float) if opt.table_rgb is not None else _TABLE
    tex = _Texture(lo, hi, ppm, table_rgb)
    del H_board_from_px

    # Plate: brushed aluminium with a bevelled edge.
    plate = np.array(
        [
            [lo_plate[0], lo_plate[1]],
            [hi_plate[0], lo_plate[1]],
            [hi_plate[0], hi_plate[1]],
            [lo_plate[0], hi_plate[1]],
        ]
    )
    tex.fill(plate, plate_rgb * 0.86)
    tex.fill(
        plate + np.array([[0.002, 0.002], [-0.002, 0.002], [-0.002, -0.002], [0.002, -0.002]]),
        plate_rgb,
    )
    plate_mask = tex.mask()
    _mask_poly(tex, plate_mask, plate)
    streaks = rng.normal(0.0, 1.0, (tex.h, 1)).astype(np.float32)
    streaks = cv2.GaussianBlur(np.repeat(streaks, 8, axis=1), (0, 0), 1.5)[:, :1]
    grain = 0.012 * streaks + 0.006 * rng.normal(0.0, 1.0, (tex.h, tex.w)).astype(np.float32)
    tex.img += (grain * (plate_mask > 0))[:, :, None]

    # Holes: dark bore with a lighter chamfer ring.
    holes = board.grid.holes_xy()
    rim_r = max(1, round(HOLE_RADIUS_M * 1.25 * ppm))
    bore_r = max(1, round(HOLE_RADIUS_M * ppm))
    rim = _HOLE_RIM if opt.plate_rgb is None else plate_rgb * 0.7
    bore = _HOLE if opt.plate_rgb is None else plate_rgb * 0.33
    for p in tex.px(holes):
        centre = (int(p[0]), int(p[1]))
        cv2.circle(tex.img, centre, rim_r * 16, _c(rim), -1, cv2.LINE_AA, shift=4)
        cv2.circle(tex.img, centre, bore_r * 16, _c(bore), -1, cv2.LINE_AA, shift=4)

    # Soft shadows of the fixtures and the cable, cast away from the key light.
    shadow = tex.mask()
    for f in board.fixtures:
        g = board.fixture_geometry[f.type]
        _mask_poly(tex, shadow, footprint_m(board, f) + 0.35 * g.height_m * _LIGHT_DIR)
    tex.shade(shadow, 0.30, 0.006)
    r = board.cable.radius_m
    has_cable = len(cable) >= 2
    if has_cable:
        tex.cable_shadow(cable, r)

    # Distractor: a screwdriver lying clear of the cable and the fixtures.
    distractor = None
    if opt.distractor:
        placed = _place_distractor(board, rng, cable, lo_plate, hi_plate)
        if placed is not None:
            handle, shaft = placed
            tex.flat_shadow(handle)
            tex.fill(shaft, _DISTRACTOR_METAL)
            tex.fill(handle, _DISTRACTOR)
            distractor = handle
    if opt.objects or opt.loose_cables:
        from craft_ui.annotate.clutter import draw_clutter

        draw_clutter(tex, board, cable, opt, rng)

    # Cable: a tube with a sheen and a highlight toward the light.
    if has_cable:
        draw_cable_tube(tex, cable, r, opt.cable_rgb)

    # Fixtures last: their tops hide what is under them in perspective.
    for f in board.fixtures:
        _draw_fixture(tex, board, cam, f)
    # The connector's boot where the cable enters it.
    exit_xy, exit_u = connector_exit_m(board)
    boot = box_m(exit_xy, math.atan2(exit_u[1], exit_u[0]), 0.004, 1.5 * r, offset_u_m=0.002)
    boot_rgb = _CABLE * 1.5 if opt.cable_rgb is None else np.asarray(opt.cable_rgb) * 0.8
    tex.fill(boot, boot_rgb)

    # Warp the texture into the (supersampled) camera image, then filter down.
    S = np.array([[ss, 0.0, 0.5 * (ss - 1)], [0.0, ss, 0.5 * (ss - 1)], [0.0, 0.0, 1.0]])
    M = S @ cam.H @ tex.H_board_from_tex()
    tex8 = np.clip(tex.img * 255.0, 0, 255).astype(np.uint8)
    big = cv2.warpPerspective(
        tex8,
        M,
        (W * ss, Hh * ss),
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=_c(table_rgb * 255.0),
    )
    img = cv2.resize(big, (W, Hh), interpolation=cv2.INTER_AREA) if ss > 1 else big
    label_big = cv2.warpPerspective(
        np.clip(tex.label * 255.0, 0, 255).astype(np.uint8),
        M,
        (W * ss, Hh * ss),
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=(0,),
    )
    label = cv2.resize(label_big, (W, Hh), interpolation=cv2.INTER_AREA) if ss > 1 else label_big
    image = apply_imaging(np.asarray(img, dtype=np.uint8), opt, rng)

    truth = RenderTruth(
        seed=opt.seed,
        image_size_px=(W, Hh),
        camera=cam,
        cable_radius_m=r,
        centreline_board_m=cable,
        centreline_px=cam.pixel_from_board(cable),
        distractor_board_m=distractor,
        options=opt,
    )
    return Rendering(image_rgb=image, truth=truth, cable_px=np.asarray(label, dtype=np.uint8))


def draw_cable_tube(
    tex: _Texture, line_m: Array, radius_m: float, rgb: tuple[float, float, float] | None
) -> None:
    """A cable as a shaded tube: its colour, a sheen and a highlight toward the light (the
    default cable is near-black with a grey sheen)."""
    if rgb is None:
        base, sheen, high = _CABLE, _CABLE_SHEEN, _CABLE_HIGHLIGHT
    else:
        c = np.asarray(rgb, dtype=float)
        # A lighter cable's edges turn away from the light: darker rim, brighter crown.
        base, sheen, high = c * 0.78, c, np.minimum(1.0, c * 0.7 + 0.35)
    w_px = 2.0 * radius_m * tex.ppm
    pc = tex.px(line_m)
    cv2.polylines(tex.img, [pc], False, _c(base), max(1, round(w_px)), cv2.LINE_AA, shift=4)
    for frac, colour, width in ((0.25, sheen, 0.5), (0.45, high, 0.16)):
        toward = tex.px(line_m - frac * radius_m * _LIGHT_DIR / np.linalg.norm(_LIGHT_DIR))
        cv2.polylines(
            tex.img, [toward], False, _c(colour), max(1, round(width * w_px)), cv2.LINE_AA, shift=4
        )
    tex.cable(line_m, 2.0 * radius_m)


# --------------------------------------------------------------------------------------
# Files


def truth_path_for(image_path: str | Path) -> Path:
    """``overhead.png`` → ``overhead.truth.json`` (beside the image)."""
    p = Path(image_path)
    return p.with_name(p.stem + ".truth.json")


def check_output_path(image_path: str | Path) -> Path:
    """The output path of a render, if it can be written: a .png in an existing folder.

    Raises:
        RenderError: another suffix, or a folder that does not exist.
    """
    p = Path(image_path)
    if p.suffix.lower() != ".png":
        raise RenderError(f"output {str(p)!r} must be a .png file")
    if not p.parent.is_dir():
        raise RenderError(f"output folder {str(p.parent)!r} does not exist; create it first")
    return p


def write_rendering(rendering: Rendering, image_path: str | Path) -> tuple[Path, Path]:
    """Write the image (PNG) and its truth JSON beside it; returns both paths.

    Raises:
        RenderError: the image cannot be written there.
    """
    p = check_output_path(image_path)
    bgr = cv2.cvtColor(rendering.image_rgb, cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    if not ok:
        raise RenderError(f"cannot encode the image for {str(p)!r}")
    try:
        p.write_bytes(buf.tobytes())
        tp = truth_path_for(p)
        tp.write_text(
            json.dumps(rendering.truth.to_json(), separators=(",", ":")) + "\n", encoding="utf-8"
        )
    except OSError as err:
        raise RenderError(f"cannot write {str(p)!r}: {err.strerror}") from None
    return p, tp


def read_truth_camera(image_path: str | Path) -> Camera | None:
    """The camera recorded in the truth file beside ``image_path``, or None if there is no
    truth file.

    Raises:
        CalibrationError: the truth file exists but is malformed.
    """
    tp = truth_path_for(image_path)
    if not tp.is_file():
        return None
    try:
        d = json.loads(tp.read_text(encoding="utf-8"))
        if d.get("schema") != TRUTH_SCHEMA:
            raise ValueError(f"schema is {d.get('schema')!r}, not {TRUTH_SCHEMA!r}")
        H = np.asarray(d["H_pixel_from_board"], dtype=float)
        if H.shape != (3, 3) or not np.all(np.isfinite(H)):
            raise ValueError("H_pixel_from_board is not a finite 3×3 matrix")
        size = tuple(int(v) for v in d["image_size_px"])
        K = d.get("K")
        T = d.get("T_cam_board")
        return Camera(
            H_pixel_from_board=tuple(tuple(float(v) for v in r) for r in H),  # type: ignore[arg-type]
            image_size_px=(size[0], size[1]),
            K=tuple(tuple(float(v) for v in r) for r in K) if K else None,  # type: ignore[arg-type]
            T_cam_board=tuple(tuple(float(v) for v in r) for r in T) if T else None,
        )
    except (OSError, ValueError, KeyError, TypeError, json.JSONDecodeError) as err:
        raise CalibrationError(
            f"truth file {str(tp)!r} is malformed ({err}); re-render the image"
        ) from None


def read_truth_centreline(image_path: str | Path) -> Array:
    """The ground-truth cable centreline (board metres) from the truth file beside an image."""
    tp = truth_path_for(image_path)
    try:
        d = json.loads(tp.read_text(encoding="utf-8"))
        return np.asarray(d["centreline_board_m"], dtype=float)
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise CalibrationError(f"truth file {str(tp)!r} is missing or malformed ({err})") from None
