"""Calibration without clicks: find the board's hole grid in a photo and fit
``H_pixel_from_board`` to it.

1. Holes: dark round blobs (OpenCV's blob detector over many thresholds, so a grey or
   coloured plate and a lighting gradient do not matter), kept where their size is the
   common one (most blobs on a board photo are its holes).
2. Lattice: from the blob nearest the middle, neighbours are found one pitch step at a
   time along the two lattice directions, each step predicted from the last (so the
   perspective of a tilted camera is followed), then a homography from lattice indices to
   pixels, fitted robustly, predicts every lattice site and picks up the blobs there.
3. Which hole is (1, 1): the lattice alone is symmetric (shifts, quarter and half turns).
   Every placement of the found lattice on the board's ``nx`` × ``ny`` grid that keeps the
   view unmirrored is scored by the holes it predicts on the plate that were not seen
   (outside the found patch: a wrong shift puts a row of the plate's holes where there is
   bare plate) plus the holes seen where the board file puts a fixture (a wrong turn moves
   the fixtures onto open holes); the best placement wins.
4. The homography is fitted to every matched hole with
   :func:`~craft_ui.annotate.calibration.fit_homography` (its reprojection error reported).
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque

import cv2
import numpy as np
import numpy.typing as npt
from scipy.spatial import KDTree

from craft_ui.annotate.calibration import Calibration, fit_homography
from craft_ui.annotate.errors import CalibrationError
from craft_ui.annotate.segment import check_image, to_gray
from craft_ui.annotate.shapes import grown_footprint_m
from craft_ui.board import Board, Camera

Array = npt.NDArray[np.float64]

MIN_HOLES = 12
"""Fewer matched holes than this is not a grid fit worth trusting."""

_FIT_POINTS = 300
"""The homography is fitted to this many matched holes at most, spread over the grid."""

_MATCH_FRACTION = 0.3
"""A blob belongs to a lattice site when it lies within this fraction of a pitch of it."""


@dataclasses.dataclass(frozen=True, eq=False)
class GridFit:
    """The hole grid found in an image and the homography fitted to it.

    Attributes:
        calibration: the fit (``H_pixel_from_board``, reprojection error in pixels).
        holes: (N, 2) board hole indices (i, j) of the matched blobs, 1-based.
        uv_px: (N, 2) the blobs' centres, pixels.
        blobs: how many hole-like blobs the detector found.
        image_size_px: (width, height) of the image.
        score: the winning placement's count of unexplained holes (lower is better).
        runner_up_score: the next placement's, or None if only one fitted (a margin of a
            few holes or less means the board's fixtures barely decide which hole is (1, 1)).
    """

    calibration: Calibration
    holes: npt.NDArray[np.int64]
    uv_px: Array
    blobs: int
    image_size_px: tuple[int, int]
    score: int
    runner_up_score: int | None

    @property
    def H_pixel_from_board(self) -> Array:
        return self.calibration.H

    @property
    def reprojection_error_px(self) -> float:
        """RMS distance between the blobs and the fit's holes, pixels."""
        return self.calibration.rms_px

    def camera(self) -> Camera:
        """The fitted camera for ``board.with_(camera=...)``."""
        return self.calibration.camera(self.image_size_px)

    def to_json(self) -> dict[str, object]:
        """The ``craft-ui calibrate --json`` object."""
        return {
            "H_pixel_from_board": [[float(v) for v in row] for row in self.calibration.H],
            "reprojection_error_px": round(self.calibration.rms_px, 4),
            "max_reprojection_error_px": round(self.calibration.max_px, 4),
            "holes_matched": len(self.holes),
            "blobs": self.blobs,
            "image_size_px": list(self.image_size_px),
        }


def _project(H: Array, pts: Array) -> Array:
    hom = np.concatenate([pts, np.ones((len(pts), 1))], axis=1) @ H.T
    z = np.where(np.abs(hom[:, 2:3]) > 1e-12, hom[:, 2:3], np.nan)
    return hom[:, :2] / z


def _keys(ij: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    return (ij[:, 0] + 100_000) * 1_000_000 + (ij[:, 1] + 100_000)


def hole_blobs(image: npt.NDArray[np.uint8]) -> tuple[Array, float]:
    """Centres (N, 2) of the dark round blobs of the common size, and that size (px)."""
    gray = to_gray(image)
    params = cv2.SimpleBlobDetector_Params()  # pyright: ignore[reportAttributeAccessIssue]
    params.filterByColor = True
    params.blobColor = 0
    params.minThreshold = 10.0
    params.maxThreshold = 250.0
    params.thresholdStep = 15.0
    params.minRepeatability = 2
    params.filterByArea = True
    params.minArea = 6.0
    params.maxArea = 0.002 * gray.size
    params.filterByCircularity = True
    params.minCircularity = 0.6
    params.filterByConvexity = True
    params.minConvexity = 0.85
    params.filterByInertia = True
    params.minInertiaRatio = 0.4
    detector = cv2.SimpleBlobDetector_create(params)  # pyright: ignore[reportAttributeAccessIssue]
    kps = detector.detect(gray)
    if len(kps) < MIN_HOLES:
        raise CalibrationError(
            f"only {len(kps)} hole-like blobs found in the image; is the board's hole grid in "
            f"view and in focus? Otherwise click ≥ 4 holes to calibrate"
        )
    pts = np.array([k.pt for k in kps], dtype=float)
    size = np.array([k.size for k in kps], dtype=float)
    # The holes are the most numerous blobs and all about one size (perspective aside).
    logs = np.log(size)
    hist, edges = np.histogram(logs, bins=24)
    k = int(np.argmax(hist))
    mode = math.exp(0.5 * (edges[k] + edges[k + 1]))
    keep = np.abs(logs - math.log(mode)) < math.log(1.6)
    return pts[keep], mode


def _basis(pts: Array, tree: KDTree) -> tuple[Array, Array]:
    """The two lattice step vectors (pixels) near the middle of the points."""
    centre = np.median(pts, axis=0)
    _, near = tree.query(centre, k=min(len(pts), 60))
    vecs = []
    for i in np.atleast_1d(near):
        _, nn = tree.query(pts[i], k=5)
        for j in np.atleast_1d(nn)[1:]:
            v = pts[j] - pts[i]
            if v[1] < 0 or (v[1] == 0 and v[0] < 0):
                v = -v
            vecs.append(v)
    v = np.asarray(vecs)
    pitch = float(np.median(np.linalg.norm(v, axis=1)))
    v = v[np.abs(np.linalg.norm(v, axis=1) - pitch) < 0.25 * pitch]
    # Angles folded to [0, π): two clusters, about 90° apart (less under a strong tilt).
    ang = np.mod(np.arctan2(v[:, 1], v[:, 0]), math.pi)
    hist, edges = np.histogram(ang, bins=36, range=(0.0, math.pi))
    a0 = 0.5 * (edges[int(np.argmax(hist))] + edges[int(np.argmax(hist)) + 1])
    d = np.abs(np.angle(np.exp(2j * (ang - a0)))) / 2.0
    first = v[d < math.radians(20.0)]
    second = v[d > math.radians(45.0)]
    if len(first) < 3 or len(second) < 3:
        raise CalibrationError(
            "the hole-like blobs do not form a grid; is the board's hole grid in view? "
            "Otherwise click ≥ 4 holes to calibrate"
        )

    def mean_dir(vs: Array) -> Array:
        ref = vs[0]
        vs = np.where((vs @ ref)[:, None] < 0, -vs, vs)
        return np.median(vs, axis=0)

    return mean_dir(first), mean_dir(second)


def _grow(pts: Array, tree: KDTree, a: Array, b: Array) -> dict[int, tuple[int, int]]:
    """Lattice indices of the points reachable from the middle one by single pitch steps."""
    pitch = min(float(np.linalg.norm(a)), float(np.linalg.norm(b)))
    tol = _MATCH_FRACTION * pitch
    _, seed = tree.query(np.median(pts, axis=0))
    seed = int(seed)
    coords: dict[int, tuple[int, int]] = {seed: (0, 0)}
    taken: dict[tuple[int, int], int] = {(0, 0): seed}
    steps: dict[int, tuple[Array, Array]] = {seed: (a, b)}
    queue = deque([seed])
    while queue:
        p = queue.popleft()
        ap, bp = steps[p]
        i, j = coords[p]
        for di, dj, vec in ((1, 0, ap), (-1, 0, -ap), (0, 1, bp), (0, -1, -bp)):
            site = (i + di, j + dj)
            if site in taken:
                continue
            dist, q = tree.query(pts[p] + vec)
            q = int(q)
            if dist > tol or q in coords:
                continue
            coords[q] = site
            taken[site] = q
            step = pts[q] - pts[p]
            steps[q] = (step * di, bp) if di else (ap, step * dj)
            queue.append(q)
    return coords


def _lattice_fit(
    pts: Array, tree: KDTree, coords: dict[int, tuple[int, int]]
) -> tuple[Array, dict[int, tuple[int, int]]]:
    """A robust homography from lattice indices to pixels, and every point at a predicted
    lattice site (its indices), refined a few times."""
    H = np.eye(3)
    for _ in range(3):
        idx = np.array(list(coords.keys()))
        ij = np.array([coords[k] for k in idx], dtype=float)
        found, _ = cv2.findHomography(ij, pts[idx], cv2.RANSAC, 2.0)
        if found is None:
            raise CalibrationError(
                "the hole grid could not be fitted; click ≥ 4 holes to calibrate"
            )
        H = np.asarray(found, dtype=float)
        lo = ij.min(axis=0) - 3
        hi = ij.max(axis=0) + 3
        gi, gj = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
        sites = np.stack([gi.ravel(), gj.ravel()], axis=1)
        uv = _project(H, sites)
        step = np.linalg.norm(_project(H, sites + np.array([1.0, 0.0])) - uv, axis=1)
        dist, q = tree.query(uv)
        dist, q = np.atleast_1d(dist), np.atleast_1d(q)
        good = np.isfinite(dist) & (dist < _MATCH_FRACTION * step)
        new: dict[int, tuple[int, int]] = {}
        for site, qq in zip(sites[good], q[good], strict=True):
            new.setdefault(int(qq), (int(site[0]), int(site[1])))
        if len(new) < MIN_HOLES:
            break
        coords = new
    return H, coords


_DIHEDRAL = [
    np.array(m, dtype=int)
    for m in (
        [[1, 0], [0, 1]],
        [[0, -1], [1, 0]],
        [[-1, 0], [0, -1]],
        [[0, 1], [-1, 0]],
        [[1, 0], [0, -1]],
        [[-1, 0], [0, 1]],
        [[0, 1], [1, 0]],
        [[0, -1], [-1, 0]],
    )
]


def _fixture_holes(board: Board) -> npt.NDArray[np.bool_]:
    """(nx, ny) holes covered by a fixture's footprint."""
    g = board.grid
    xy = g.holes_xy()
    covered = np.zeros(len(xy), dtype=bool)
    for f in board.fixtures:
        poly = grown_footprint_m(board, f.id, 0.002).astype(np.float32).reshape(-1, 1, 2)
        for k, p in enumerate(xy):
            if (
                not covered[k]
                and cv2.pointPolygonTest(poly, (float(p[0]), float(p[1])), False) >= 0
            ):
                covered[k] = True
    out = np.zeros((g.nx, g.ny), dtype=bool)
    ii = np.rint(xy[:, 0] / g.pitch_m).astype(int)
    jj = np.rint(xy[:, 1] / g.pitch_m).astype(int)
    out[ii, jj] = covered
    return out


def detect_grid(image: npt.NDArray[np.uint8], board: Board) -> GridFit:
    """Find ``board``'s hole grid in an overhead image and fit ``H_pixel_from_board``.

    Raises:
        ImageError: not an 8-bit image.
        CalibrationError: no hole grid found, or too few holes matched (click ≥ 4 holes).
    """
    check_image(image)
    h, w = image.shape[:2]
    pts, _ = hole_blobs(image)
    tree = KDTree(pts)
    a, b = _basis(pts, tree)
    coords = _grow(pts, tree, a, b)
    if len(coords) < MIN_HOLES:
        raise CalibrationError(
            f"only {len(coords)} holes line up in a grid; is the board's hole grid in view? "
            f"Otherwise click ≥ 4 holes to calibrate"
        )
    H_lat, coords = _lattice_fit(pts, tree, coords)
    idx = np.array(list(coords.keys()))
    ij = np.array([coords[k] for k in idx], dtype=int)
    seen = _keys(ij)

    g = board.grid
    covered = _fixture_holes(board)
    cov = covered.ravel()
    all_ij = np.stack(
        np.meshgrid(np.arange(g.nx), np.arange(g.ny), indexing="ij"), axis=-1
    ).reshape(-1, 2)
    # A view from above does not mirror the board: keep the placements whose map from the
    # board to pixels turns the way fit_homography's ``mirrored`` check wants.
    c = ij.mean(axis=0)
    J = np.stack(
        [_project(H_lat, (c + d)[None])[0] - _project(H_lat, c[None])[0] for d in np.eye(2)], axis=1
    )
    lat_sign = float(np.sign(np.linalg.det(J)))
    results: list[tuple[int, int, Array]] = []
    for k, R in enumerate(_DIHEDRAL):
        if lat_sign * float(np.linalg.det(R)) > 0.0:
            continue
        # Board index (0-based) = R · lattice + offset; lattice = R⁻¹ (board − offset).
        rij = ij @ R.T
        lo, hi = rij.min(axis=0), rij.max(axis=0)
        for ox in range(-lo[0], g.nx - hi[0]):
            for oy in range(-lo[1], g.ny - hi[1]):
                off = np.array([ox, oy])
                lat_of_board = (all_ij - off) @ R  # R orthogonal: R⁻¹ = Rᵀ
                uv = _project(H_lat, lat_of_board.astype(float))
                inside = np.all((uv > 3) & (uv < [w - 4, h - 4]), axis=1)
                detected = np.isin(_keys(lat_of_board), seen)
                missing = int(np.sum(inside & ~detected & ~cov))
                at_fixture = int(np.sum(detected & cov))
                results.append((missing + 3 * at_fixture, k, off))
    if not results:
        raise CalibrationError(
            f"the grid found ({len(coords)} holes) does not fit on the board's "
            f"{g.nx}×{g.ny} holes; is it the right board file?"
        )
    results.sort(key=lambda r: r[0])
    score, k, off = results[0]
    runner = results[1][0] if len(results) > 1 else None
    holes = (ij @ _DIHEDRAL[k].T + off + 1).astype(np.int64)
    # An even spread of at most _FIT_POINTS holes pins the homography as well as all of them.
    # A hole the cable or a fixture half covers gives an off-centre blob: drop the blobs far
    # off a first fit (beyond 3 median residuals and 1 px), then fit the rest.
    uv_all = pts[idx]
    xy_all = (holes.astype(float) - 1.0) * g.pitch_m
    keep = np.arange(len(holes))
    cal = fit_homography(uv_all, xy_all) if len(holes) <= _FIT_POINTS else None
    for _ in range(2):
        pick = keep[np.linspace(0, len(keep) - 1, min(len(keep), _FIT_POINTS)).round().astype(int)]
        cal = fit_homography(uv_all[pick], xy_all[pick])
        res = np.linalg.norm(_project(cal.H, xy_all) - uv_all, axis=1)
        keep = np.flatnonzero(res <= max(1.0, 3.0 * float(np.median(res))))
    holes, idx = holes[keep], idx[keep]
    assert cal is not None
    if cal.mirrored:
        raise CalibrationError("the hole grid only fits the board mirrored; check the board file")
    return GridFit(
        calibration=cal,
        holes=holes,
        uv_px=pts[idx],
        blobs=len(pts),
        image_size_px=(w, h),
        score=score,
        runner_up_score=runner,
    )
