"""Trace the cable in an overhead image, from the connector F0 to the free end, and pick
the initial grasp points (the paper's IV-B.1): the public tracer (:func:`trace_cable`,
:class:`TraceOptions`, :class:`TraceResult`), the smoothing of the walked path and the
initial grasps on the trace (:func:`grasp_arcs_m`, :func:`grasp_at`).

Pipeline: segment the cable (:mod:`craft_ui.annotate.segment`; fixtures and everything off
the plate masked out from the board file and the camera), thin the mask to a skeleton,
build its pixel graph, prune spurs shorter than two cable widths, merge junction pairs
that are one crossing (:mod:`craft_ui.annotate.skeleton`), then walk from the skeleton end
next to F0's cable exit (:mod:`craft_ui.annotate.walk`: the least-bending continuation at
a junction, gaps bridged at dead ends, under fixtures and beneath pixels painted out as
hidden). The path is smoothed (staircase in pixels, then a cubic Savitzky–Golay fit on the
board), mapped to the board frame through the camera homography and resampled by arc
length.

Status: ``complete`` when the traced length reaches the cable's length (within the
tolerance, or with the rest beneath hidden pixels: the walk went under them, ends at the
free end in view and left no untraced cable), ``lost`` when the walk ended early
(``lost_at_m`` says where), ``ambiguous`` when a junction had two nearly equally straight
continuations, or the path ran longer than the cable.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from scipy.signal import savgol_coeffs

from craft_ui.annotate.calibration import check_camera_sees_board, pixel_scale_px_per_m
from craft_ui.annotate.errors import CalibrationError, ImageError, TraceError
from craft_ui.annotate.render import read_truth_camera
from craft_ui.annotate.segment import Mask, Segmenter, cable_mask, check_image
from craft_ui.annotate.shapes import board_masks, connector_exit_m, holes_mask, top_offset_m
from craft_ui.annotate.skeleton import MERGE_WIDTHS, SPUR_WIDTHS, build_graph, clean_graph, thin
from craft_ui.annotate.walk import WalkFrom, find_start, rest_beneath, walk_graph
from craft_ui.board import Z0_M, Board, Camera, Route
from craft_ui.errors import RouteError
from craft_ui.geometry import (
    Grasp,
    arc_lengths,
    initial_grasp_arcs,
    perpendicular_yaw,
    point_at_arc,
    resample,
    unit,
    wrap_pi,
)

Array = npt.NDArray[np.float64]
TraceStatus = Literal["complete", "lost", "ambiguous"]

_SAVGOL = savgol_coeffs(25, 3)
"""Savitzky–Golay smoothing weights: a cubic over 25 samples (25 mm at 1 mm spacing)."""


@dataclasses.dataclass(frozen=True)
class TraceOptions:
    """Tuning of the tracer (defaults suit a 1280×720 view of a whole board).

    Attributes:
        spacing_m: arc-length spacing of the output points.
        search_radius_m: how far from F0's cable exit the cable's start may be.
        fixture_margin_m: fixtures are masked out grown by this much.
        gap_m: the longest gap (occlusion, dropout) the walk bridges.
        length_tolerance_m: a trace this much shorter than the cable still counts as complete
            (the skeleton stops short of the cable's rounded end).
        ambiguity_deg: two continuations whose bending differs by less than this make a
            junction ambiguous.
        tangent_half_window_m: half-length of the cable piece the grasp direction is taken from.
        table_m: how far beyond the plate's edge the cable is followed, onto the table it
            stands on (a long cable lies there, as on a real bench); 0: the plate only.
    """

    spacing_m: float = 0.002
    search_radius_m: float = 0.015
    fixture_margin_m: float = 0.0025
    gap_m: float = 0.04
    length_tolerance_m: float = 0.04
    ambiguity_deg: float = 15.0
    tangent_half_window_m: float = 0.006
    table_m: float = 0.3


@dataclasses.dataclass(frozen=True, eq=False)
class TraceResult:
    """A traced cable.

    Attributes:
        status: "complete", "lost" or "ambiguous" (see the module docstring).
        points_px: (N, 2) centreline in pixels, F0's exit first.
        points_board_m: (N, 2) the same centreline in the board frame, metres.
        length_m: traced length along the cable, metres.
        expected_length_m: the cable's length from the board file.
        lost_at_m: arc length where the trace was lost, or None.
        ambiguous_at_m: arc lengths of ambiguous junctions.
        gaps_bridged: how many gaps in the cable mask the walk jumped (occlusions, dropouts).
        grasp_follow: G_F's initial grasp (at the arc of :func:`grasp_arcs_m`, the planner's
            rule), or None if the trace does not reach it.
        grasp_lead: G_L's initial grasp, likewise.
        mask: the cable mask the trace was made on (for display).
    """

    status: TraceStatus
    points_px: Array
    points_board_m: Array
    length_m: float
    expected_length_m: float
    lost_at_m: float | None
    ambiguous_at_m: tuple[float, ...]
    gaps_bridged: int
    grasp_follow: Grasp | None
    grasp_lead: Grasp | None
    mask: Mask = dataclasses.field(repr=False)

    def to_json(self) -> dict[str, Any]:
        """The ``craft-ui trace --json`` object."""
        return {
            "status": self.status,
            "length_m": round(self.length_m, 6),
            "points_px": np.round(self.points_px, 2).tolist(),
            "points_board_m": np.round(self.points_board_m, 6).tolist(),
            "grasp_follow": self.grasp_follow.to_json() if self.grasp_follow else None,
            "grasp_lead": self.grasp_lead.to_json() if self.grasp_lead else None,
        }


# --------------------------------------------------------------------------------------
# Camera and masks


def camera_for_image(board: Board, image_path: str | Path | None) -> Camera:
    """The camera to read an image with: the truth file written beside a rendered image (it
    describes exactly that image), else the board's calibration.

    Raises:
        CalibrationError: neither exists.
    """
    if image_path is not None:
        cam = read_truth_camera(image_path)
        if cam is not None:
            return cam
    if board.camera is not None:
        return board.camera
    raise CalibrationError(
        f"board '{board.name}' has no camera calibration and the image has no truth file; "
        f"calibrate it (click ≥ 4 holes in the app) or render the image with craft-ui render"
    )


def _bbox(mask: Mask, pad: int) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) of the set pixels, grown by ``pad`` and clipped to the image."""
    h, w = mask.shape
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return 0, 0, w, h
    return (
        max(0, int(cols[0]) - pad),
        max(0, int(rows[0]) - pad),
        min(w, int(cols[-1]) + pad + 1),
        min(h, int(rows[-1]) + pad + 1),
    )


# --------------------------------------------------------------------------------------
# Smoothing


def _smooth(poly: Array, window: float, step: float) -> Array:
    """Moving average over ``window`` of arc length, after resampling every ``step`` (the
    ends stay put: the path is extended by point reflection)."""
    p = resample(poly, step)
    n = int(window / step) | 1
    if len(p) < 3 * n:
        return p
    half = n // 2
    head = 2.0 * p[0] - p[half:0:-1]
    tail = 2.0 * p[-1] - p[-2 : -half - 2 : -1]
    ext = np.concatenate([head, p, tail])
    kernel = np.ones(n) / n
    out = np.stack([np.convolve(ext[:, d], kernel, mode="valid") for d in range(2)], axis=1)
    return out


# --------------------------------------------------------------------------------------


def grasp_arcs_m(
    board: Board, cable_board_m: Array, route: Route | None = None
) -> tuple[float, float]:
    """Arc lengths from F0 along the traced cable of the initial grasps G_F and G_L: the
    planner's rule (:func:`craft_ui.geometry.initial_grasp_arcs`), with F1, F2 the route's
    second and third items (the board's default route if none is given), and G_L moved
    along the cable where the trace saw it out of the robot's reach at the board.

    The planner also asks that a grasp be in reach at its travel height, which depends on
    its parameters; a plan can only be made at all where that holds, so for any board that
    plans these are the arcs its plan grasps at.

    Raises:
        RouteError: no route given and the board has no default route, or a route with
            nothing after F0.
    """
    r = route if route is not None else board.route(None)
    ids = r.fixture_ids
    if len(ids) < 2:
        raise RouteError("the route visits no fixture after F0; give at least '0, <id>'")
    xy = [(float(p[0]), float(p[1])) for p in (board.xy_of(i) for i in ids[:3])]
    return initial_grasp_arcs(
        xy[0],
        xy[1],
        xy[2] if len(xy) > 2 else None,
        board.geometry_of(ids[0]).height_m,
        cable_board_m,
        lambda q: board.in_reach((q[0], q[1], Z0_M)),
    )


def grasp_at(points_board_m: Array, arc_m: float, half_window_m: float) -> Grasp | None:
    """A grasp across the cable at ``arc_m`` along a board-frame polyline, its yaw that of
    the chord over ±``half_window_m`` (a traced cable's vertices are a few millimetres
    apart and noisy), or None past its end."""
    total = float(arc_lengths(points_board_m)[-1]) if len(points_board_m) >= 2 else 0.0
    if arc_m > total or arc_m < 0.0:
        return None
    p, _ = point_at_arc(points_board_m, arc_m)
    a, _ = point_at_arc(points_board_m, max(0.0, arc_m - half_window_m))
    b, _ = point_at_arc(points_board_m, min(total, arc_m + half_window_m))
    jaw = wrap_pi(perpendicular_yaw(unit(b - a)))
    return Grasp.across((float(p[0]), float(p[1])), jaw, float(arc_m))


def trace_cable(
    image: npt.NDArray[np.uint8],
    board: Board,
    camera: Camera | None = None,
    *,
    route: Route | None = None,
    options: TraceOptions | None = None,
    segmenter: Segmenter = cable_mask,
    hidden: npt.NDArray[np.bool_] | None = None,
) -> TraceResult:
    """Trace the cable from F0 in an overhead image.

    Args:
        image: H×W×3 RGB (or gray) uint8 overhead image.
        board: the board (fixtures, cable length and radius; its camera unless ``camera``).
        camera: the image's calibration; default ``board.camera``.
        route: the route whose F1, F2 place the initial grasps; default the board's default
            route (no grasps if the board has none).
        options: tracer tuning.
        segmenter: what finds the cable's pixels (default the grayscale threshold
            :func:`~craft_ui.annotate.segment.cable_mask`; the learned tracer passes its
            network's).
        hidden: pixels the image does not show (height × width, True where something
            known, such as the robot, was painted out): the cable may run on beneath them,
            so a gap that ends there is bridged as one under a fixture is (further and
            round more of a bend), not only a short straight one.

    Raises:
        CalibrationError: no camera, or one that does not frame the board.
        ImageError: not an 8-bit image, or a size other than the calibration's (or than
            ``hidden``'s).
        TraceError: no cable next to F0's cable exit.
    """
    opt = options or TraceOptions()
    cam = camera if camera is not None else board.camera
    if cam is None:
        raise CalibrationError(
            f"board '{board.name}' has no camera calibration; calibrate it (click ≥ 4 holes) first"
        )
    check_image(image, cam.image_size_px)
    h, w = image.shape[:2]
    check_camera_sees_board(board, cam, (w, h))
    if hidden is not None and hidden.shape != (h, w):
        raise ImageError(
            f"the hidden pixels are {hidden.shape[1]}×{hidden.shape[0]} but the image is "
            f"{w}×{h} px; give both at the same size"
        )

    exit_m, exit_u = connector_exit_m(board)
    scale = pixel_scale_px_per_m(cam, exit_m)
    centre_scale = pixel_scale_px_per_m(cam, np.array(board.grid.size_m) / 2.0)
    width_px = 2.0 * board.cable.radius_m * centre_scale
    roi, suppress = board_masks(board, cam, (w, h), opt.fixture_margin_m, table_m=opt.table_m)
    holes = holes_mask(board, cam, (w, h))
    # Everything beyond the plate and its table is masked out anyway: work on their box.
    x0, y0, x1, y1 = _bbox(roi, pad=int(4 * width_px))
    crop = (slice(y0, y1), slice(x0, x1))
    mask_crop = segmenter(
        image[crop], width_px, roi=roi[crop], suppress=suppress[crop], holes=holes[crop]
    )
    mask = np.zeros((h, w), np.uint8)
    mask[crop] = mask_crop

    exit_px = cam.pixel_from_board(exit_m)
    exit_dir_px = cam.pixel_from_board(exit_m + 0.01 * exit_u) - exit_px
    # F0's housing (and, seen at an angle, its leaning top) hides the first millimetres of
    # cable, so the search reaches past what the suppression mask covers.
    lean_m = float(np.linalg.norm(top_offset_m(cam, board.xy_of(0), board.geometry_of(0).height_m)))
    # The skeleton's first piece may be shorter than a spur where a hole beside the exit
    # makes a junction there, and is then pruned: its end lies up to a spur's length further.
    radius_px = (opt.search_radius_m + lean_m + opt.fixture_margin_m) * scale
    radius_px += SPUR_WIDTHS * width_px
    skel = thin(mask_crop)
    if not np.any(skel):
        raise TraceError(_not_found(exit_px, opt))
    g = clean_graph(
        build_graph(skel), spur_px=SPUR_WIDTHS * width_px, merge_px=MERGE_WIDTHS * width_px
    )
    g = g.shifted(float(x0), float(y0))
    occluders = suppress if hidden is None else np.where(hidden, np.uint8(255), suppress)
    try:
        start_edge, start_index, forward = find_start(
            g,
            exit_px,
            exit_dir_px,
            radius_px,
            joined=_joined_to(exit_px, mask, occluders),
            far_px=radius_px + START_REACH_M * scale,
        )
    except TraceError:
        raise TraceError(_not_found(exit_px, opt)) from None

    expected = board.cable.length_m
    start = WalkFrom(
        g,
        start_edge,
        start_index,
        forward,
        exit_px,
        width_px,
        gap_px=opt.gap_m * centre_scale,
        max_len_px=1.15 * expected * centre_scale * 1.3 + 10.0 * width_px,
        ambiguity_rad=math.radians(opt.ambiguity_deg),
        occluders=occluders,
        hidden=hidden,
    )
    walk = walk_graph(start, want_px=(expected - opt.length_tolerance_m) * centre_scale)
    path_px = np.asarray(walk.path, dtype=float)
    # Staircase out in pixels, then hole bumps out on the board with a local cubic fit
    # (Savitzky–Golay), which unlike a moving average does not cut the cable's bends short.
    smooth_px = _smooth(path_px, 1.0 * width_px, 1.0)
    board_pts = resample(cam.board_from_pixel(smooth_px), 0.001)
    if len(board_pts) > 3 * len(_SAVGOL):
        half = len(_SAVGOL) // 2
        ext = np.concatenate(
            [
                2.0 * board_pts[0] - board_pts[half:0:-1],
                board_pts,
                2.0 * board_pts[-1] - board_pts[-2 : -half - 2 : -1],
            ]
        )
        board_pts = np.stack(
            [np.convolve(ext[:, d], _SAVGOL, mode="valid") for d in range(2)], axis=1
        )
    board_pts = resample(board_pts, opt.spacing_m)
    length = float(arc_lengths(board_pts)[-1])
    amb_m = tuple(
        float(length * a / max(float(arc_lengths(path_px)[-1]), 1e-9)) for a in walk.ambiguous_px
    )

    status: TraceStatus
    lost_at: float | None = None
    if length > expected + opt.length_tolerance_m:
        # Longer than the cable: the walk took a wrong turn somewhere; keep the cable's length.
        s = arc_lengths(board_pts)
        board_pts = board_pts[s <= expected + 1e-9]
        length = float(arc_lengths(board_pts)[-1])
        status = "ambiguous"
    elif length < expected - opt.length_tolerance_m and not rest_beneath(
        g, walk, hidden, (expected - length) * centre_scale, width_px
    ):
        status = "lost"
        lost_at = length
    elif amb_m:
        status = "ambiguous"
    else:
        status = "complete"

    grasp_f: Grasp | None = None
    grasp_l: Grasp | None = None
    if route is not None or "default" in board.routes:
        s_f, s_l = grasp_arcs_m(board, board_pts, route)
        grasp_f = grasp_at(board_pts, s_f, opt.tangent_half_window_m)
        grasp_l = grasp_at(board_pts, s_l, opt.tangent_half_window_m)
    return TraceResult(
        status=status,
        points_px=cam.pixel_from_board(board_pts),
        points_board_m=board_pts,
        length_m=length,
        expected_length_m=expected,
        lost_at_m=lost_at,
        ambiguous_at_m=amb_m,
        gaps_bridged=walk.bridged,
        grasp_follow=grasp_f,
        grasp_lead=grasp_l,
        mask=mask,
    )


START_REACH_M = 0.05
"""How much further than the search radius the cable's skeleton may start, where cable
pixels join it to F0's exit (:func:`~craft_ui.annotate.walk.find_start`): the skeleton
was seen to begin 4.2 cm from the exit, 1.5 cm past the 2.7 cm the search reached."""


def _joined_to(exit_px: Array, cable: Mask, unseen: Mask) -> Callable[[Array], bool]:
    """Whether the straight way from F0's exit to a pixel runs on the cable's mask, or
    where the cable cannot be seen (F0's housing, the robot)."""
    h, w = cable.shape

    def joined(p: Array) -> bool:
        n = math.ceil(float(np.linalg.norm(p - exit_px))) + 1
        t = np.linspace(0.0, 1.0, n)[:, None]
        uv = np.rint(exit_px + t * (p - exit_px)).astype(np.intp)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        if not np.all(inside):
            return False
        u, v = uv[:, 0], uv[:, 1]
        return bool(np.all((cable[v, u] > 0) | (unseen[v, u] > 0)))

    return joined


def _not_found(exit_px: Array, opt: TraceOptions) -> str:
    return (
        f"no cable found within {1000 * opt.search_radius_m:.0f} mm of the connector F0's cable exit "
        f"(pixel {exit_px[0]:.0f}, {exit_px[1]:.0f}); check that the cable is plugged into F0, "
        f"that F0's hole and yaw in the board file match the image, and the calibration"
    )
