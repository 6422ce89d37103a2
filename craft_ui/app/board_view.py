"""Pure geometry of the board view: the board texture, click rays, the desired route path.

Nothing here touches viser; the scene (``scene.py``) and the preview image (``preview.py``)
draw what these functions compute, and the tests check them directly.

Frames: the scene's world frame is the robot (YuMi base) frame; the board frame sits in
it at ``board.placement`` (``T_robot_board``). The board texture is an image whose column
c grows along board +x and row r along board +y (viser draws an image's columns along
local +x and rows along local +y), so it lies on the board unrotated.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import cv2
import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, FixtureType, Route

Array = npt.NDArray[np.float64]

TEXTURE_PX_PER_M = 2000.0
"""Resolution of the board texture (0.5 mm a pixel: a 12.5 mm pitch is 25 px)."""


@dataclasses.dataclass(frozen=True)
class PlateExtent:
    """The drawn board plate in the board frame: the hole pattern grown by a margin (m)."""

    x_min_m: float
    y_min_m: float
    x_max_m: float
    y_max_m: float

    @property
    def width_m(self) -> float:
        return self.x_max_m - self.x_min_m

    @property
    def height_m(self) -> float:
        return self.y_max_m - self.y_min_m

    @property
    def centre_xy_m(self) -> tuple[float, float]:
        return ((self.x_min_m + self.x_max_m) / 2.0, (self.y_min_m + self.y_max_m) / 2.0)

    def contains(self, xy_board_m: npt.ArrayLike) -> bool:
        x, y = np.asarray(xy_board_m, dtype=float)[:2]
        return bool(self.x_min_m <= x <= self.x_max_m and self.y_min_m <= y <= self.y_max_m)


PHOTO_MARGIN_PITCHES = 5.0
"""How far beyond the outer holes a calibrated photo is shown: the cable often loops out
past the hole pattern, and cutting the photo there hid it."""


def plate_extent(board: Board) -> PlateExtent:
    """The plate around the hole pattern: 1.5 pitches beyond the outer holes, or
    :data:`PHOTO_MARGIN_PITCHES` where a calibrated photo is drawn on it."""
    pitches = PHOTO_MARGIN_PITCHES if board.image is not None and board.camera else 1.5
    margin = pitches * board.grid.pitch_m
    w, h = board.grid.size_m
    return PlateExtent(-margin, -margin, w + margin, h + margin)


def texture_size_px(extent: PlateExtent, px_per_m: float = TEXTURE_PX_PER_M) -> tuple[int, int]:
    """(width, height) in pixels of the board texture."""
    return (max(2, round(extent.width_m * px_per_m)), max(2, round(extent.height_m * px_per_m)))


def T_board_from_texture(extent: PlateExtent, size_px: tuple[int, int]) -> Array:
    """3×3 map from texture pixel (c, r, 1), pixel centres at half-integers, to board (x, y, 1)."""
    w_px, h_px = size_px
    sx = extent.width_m / w_px
    sy = extent.height_m / h_px
    return np.array(
        [[sx, 0.0, extent.x_min_m + 0.5 * sx], [0.0, sy, extent.y_min_m + 0.5 * sy], [0, 0, 1.0]]
    )


def warp_photo_to_board(
    photo_rgb: npt.NDArray[np.uint8],
    H_pixel_from_board: npt.ArrayLike,
    extent: PlateExtent,
    px_per_m: float = TEXTURE_PX_PER_M,
) -> npt.NDArray[np.uint8]:
    """Resample the overhead photo into a board-aligned texture.

    Texture pixel (c, r) shows the photo at ``H_pixel_from_board · T_board_from_texture ·
    (c, r, 1)``; what lies outside the photo is dark grey.
    """
    size = texture_size_px(extent, px_per_m)
    H = np.asarray(H_pixel_from_board, dtype=float)
    M = H @ T_board_from_texture(extent, size)
    out = cv2.warpPerspective(
        photo_rgb,
        M,
        size,
        flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=(40, 40, 40),
    )
    return np.asarray(out, dtype=np.uint8)


PLATE_RGB = (214, 210, 200)
HOLE_RGB = (92, 90, 86)


def drawn_plate_texture(
    board: Board, extent: PlateExtent, px_per_m: float = TEXTURE_PX_PER_M
) -> npt.NDArray[np.uint8]:
    """A texture of the bare plate with its hole grid, for a board without a photo."""
    w_px, h_px = texture_size_px(extent, px_per_m)
    img = np.empty((h_px, w_px, 3), dtype=np.uint8)
    img[:] = PLATE_RGB
    T_tex_board = np.linalg.inv(T_board_from_texture(extent, (w_px, h_px)))
    holes = board.grid.holes_xy()
    uv = holes @ T_tex_board[:2, :2].T + T_tex_board[:2, 2]
    r_px = max(1, round(0.22 * board.grid.pitch_m * px_per_m))
    for u, v in uv:
        cv2.circle(img, (round(u), round(v)), r_px, HOLE_RGB, -1, cv2.LINE_AA)
    # Every fifth hole gets a tick, so an operator can count columns and rows.
    step = 5
    tick = max(1, r_px // 2)
    for i in range(1, board.grid.nx + 1, step):
        for j in (1, board.grid.ny):
            x, y = board.grid.xy_of_hole((i, j))
            c, r = T_tex_board[:2, :2] @ (x, y) + T_tex_board[:2, 2]
            cv2.circle(img, (round(c), round(r)), r_px + tick, (160, 60, 40), 1, cv2.LINE_AA)
    for j in range(1, board.grid.ny + 1, step):
        for i in (1, board.grid.nx):
            x, y = board.grid.xy_of_hole((i, j))
            c, r = T_tex_board[:2, :2] @ (x, y) + T_tex_board[:2, 2]
            cv2.circle(img, (round(c), round(r)), r_px + tick, (160, 60, 40), 1, cv2.LINE_AA)
    return img


# --------------------------------------------------------------------------------------
# Rays


def ray_hit_plane(
    origin_world: npt.ArrayLike, direction_world: npt.ArrayLike, T_world_plane: npt.ArrayLike
) -> Array | None:
    """Where a ray meets the z = 0 plane of a frame, in that frame's (x, y); None if it
    runs parallel to the plane or the plane is behind the ray's origin."""
    T = np.asarray(T_world_plane, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    o = R.T @ (np.asarray(origin_world, dtype=float) - t)
    d = R.T @ np.asarray(direction_world, dtype=float)
    if abs(d[2]) < 1e-12:
        return None
    s = -o[2] / d[2]
    if s < 0.0:
        return None
    p = o + s * d
    return p[:2].copy()


def pick_fixture(
    board: Board, ray_origin: npt.ArrayLike, ray_direction: npt.ArrayLike
) -> int | None:
    """The fixture a click ray hits first (each fixture taken as its bounding cylinder), or
    None; so a click on a tall fixture seen at an angle selects it."""
    T = board.placement.T_robot_board
    R, t = T[:3, :3], T[:3, 3]
    o = R.T @ (np.asarray(ray_origin, dtype=float) - t)
    d = R.T @ np.asarray(ray_direction, dtype=float)
    best: tuple[float, int] | None = None
    for f in board.fixtures:
        g = board.fixture_geometry[f.type]
        r = max(g.radius_m, g.length_m / 2.0)
        c = board.grid.xy_of_hole(f.hole)
        # Closest approach of the ray to the fixture's axis, then check the height.
        oc = o[:2] - c
        a = float(d[0] ** 2 + d[1] ** 2)
        if a < 1e-12:
            continue
        b = float(oc @ d[:2])
        disc = b * b - a * (float(oc @ oc) - r * r)
        if disc < 0:
            continue
        for s_hit in ((-b - np.sqrt(disc)) / a, (-b + np.sqrt(disc)) / a):
            z = o[2] + s_hit * d[2]
            if s_hit > 0 and 0.0 <= z <= g.height_m:
                if best is None or s_hit < best[0]:
                    best = (float(s_hit), f.id)
                break
        # The top cap: the ray meets z = h inside the radius.
        if abs(d[2]) > 1e-12:
            s_top = (g.height_m - o[2]) / d[2]
            p = o[:2] + s_top * d[:2]
            if s_top > 0 and float(np.hypot(*(p - c))) <= r and (best is None or s_top < best[0]):
                best = (float(s_top), f.id)
    return None if best is None else best[1]


RAW_PHOTO_WXYZ = (0.0, math.sqrt(0.5), math.sqrt(0.5), 0.0)
"""Orientation of the raw photo's image node: columns along board +y, rows along +x
(a half turn about the diagonal x = y), so from the default viewpoint in front of the
robot, which looks along −x, the photo reads upright and unmirrored."""


def raw_photo_geometry(
    extent: PlateExtent, photo_size_px: tuple[int, int]
) -> tuple[float, float, Array]:
    """How an uncalibrated photo is shown for calibration: fitted inside the plate and
    centred, columns (u) along board +y and rows (v) along board +x (see
    :data:`RAW_PHOTO_WXYZ`).

    Returns:
        (render_width_m, render_height_m, T_board_from_photo): the image node's size
        (along its columns and its rows) and the 3×3 map from photo pixels (u, v, 1) to
        the board (x, y, 1) of the displayed image.
    """
    w_px, h_px = photo_size_px
    scale = min(extent.height_m / w_px, extent.width_m / h_px)
    rw, rh = w_px * scale, h_px * scale
    cx, cy = extent.centre_xy_m
    T = np.array([[0.0, scale, cx - rh / 2.0], [scale, 0.0, cy - rw / 2.0], [0.0, 0.0, 1.0]])
    return rw, rh, T


# --------------------------------------------------------------------------------------
# Calibration


# --------------------------------------------------------------------------------------
# The desired route path


def _wrap_radius_m(board: Board, fixture_id: int) -> float:
    """How far from a fixture's centre the cable passes: only pegs and C-clips are wrapped."""
    f = board.fixtures.by_id(fixture_id)
    if not f.type.signed:
        return 0.0
    return board.fixture_geometry[f.type].radius_m + board.cable.radius_m


def _n_left(psi: float) -> Array:
    return np.array([-math.sin(psi), math.cos(psi)])


def route_path_xy(board: Board, route: Route, *, arc_step_rad: float = math.radians(8.0)) -> Array:
    """The desired cable path of a route in the board frame, (N, 2) metres.

    Straight tangent segments between fixtures, and an arc round every signed item on
    its side: travelling from F0, a '+' fixture is on the right, so the cable goes round
    it clockwise seen from above (its angle about the fixture decreases), a '-' fixture
    counter-clockwise. Unsigned items (clips, connectors) are passed through their centre.
    The arc swept at an item is the item's wrap angle θ_r of eq. 8.
    """
    items = route.items
    centres = [board.xy_of(it.fixture_id) for it in items]
    # q > 0: the cable runs on the fixture's left (fixture on the traveller's right, '+').
    qs = [it.sign * _wrap_radius_m(board, it.fixture_id) for it in items]
    if len(items) == 1:
        return np.asarray([centres[0]])
    psis: list[float] = []
    for k in range(len(items) - 1):
        d = centres[k + 1] - centres[k]
        length = float(np.hypot(*d))
        phi = math.atan2(d[1], d[0])
        ratio = (qs[k] - qs[k + 1]) / length if length > 0 else 0.0
        # Circles too close for an inner tangent: fall back to the centre line.
        psis.append(phi - math.asin(ratio) if abs(ratio) < 1.0 else phi)
    pts: list[Array] = [centres[0] + qs[0] * _n_left(psis[0])]
    for k in range(1, len(items)):
        c, q = centres[k], qs[k]
        psi_in = psis[k - 1]
        if k == len(items) - 1 or q == 0.0:
            pts.append(c + q * _n_left(psi_in))
            continue
        psi_out = psis[k]
        a_in = psi_in + math.pi / 2.0
        if q > 0:
            # Clockwise: the sweep is the clockwise angle from incoming to outgoing heading.
            sweep = (psi_in - psi_out) % (2.0 * math.pi)
            angles = a_in - np.linspace(0.0, sweep, max(2, int(sweep / arc_step_rad) + 2))
        else:
            sweep = (psi_out - psi_in) % (2.0 * math.pi)
            angles = a_in + math.pi + np.linspace(0.0, sweep, max(2, int(sweep / arc_step_rad) + 2))
        r = abs(q)
        arc = c + r * np.stack([np.cos(angles), np.sin(angles)], axis=1)
        pts.extend(arc)
    return np.asarray(pts)


def fixture_footprint_xy(board: Board, fixture_id: int) -> Array:
    """A closed outline of a fixture's footprint in the board frame, (N, 2), for 2-D drawing."""
    f = board.fixtures.by_id(fixture_id)
    g = board.fixture_geometry[f.type]
    c = board.grid.xy_of_hole(f.hole)
    if f.type in (FixtureType.PEG, FixtureType.C_CLIP):
        a = np.linspace(0.0, 2 * math.pi, 33)
        return c + g.radius_m * np.stack([np.cos(a), np.sin(a)], axis=1)
    half_l = max(g.length_m, 2 * g.radius_m) / 2.0
    half_w = g.radius_m
    local = np.array([[-half_l, -half_w], [half_l, -half_w], [half_l, half_w], [-half_l, half_w]])
    cy, sy = math.cos(f.yaw_rad), math.sin(f.yaw_rad)
    R = np.array([[cy, -sy], [sy, cy]])
    return c + local @ R.T


def yaw_to_wxyz(yaw_rad: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a rotation about +z."""
    return (math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0))


def points_to_segments(points: npt.ArrayLike) -> npt.NDArray[np.float32]:
    """(N, 3) polyline points to (N−1, 2, 3) line segments (viser's line-segment format)."""
    p = np.asarray(points, dtype=np.float32)
    return np.stack([p[:-1], p[1:]], axis=1)


def route_direction_marks(
    path_xy: npt.ArrayLike, *, min_leg_m: float = 0.04, length_m: float = 0.018
) -> npt.NDArray[np.float64]:
    """Short arrows showing which way the route runs: one centred on every straight leg
    of the path longer than ``min_leg_m``. Returns (N, 2, 2): start and tip, board (x, y)."""
    p = np.asarray(path_xy, dtype=float).reshape(-1, 2)
    out = []
    for a, b in itertools.pairwise(p):
        d = b - a
        n = float(np.hypot(*d))
        if n >= min_leg_m:
            mid, u = (a + b) / 2.0, d / n
            out.append([mid - u * length_m / 2.0, mid + u * length_m / 2.0])
    return np.asarray(out, dtype=float).reshape(-1, 2, 2)
