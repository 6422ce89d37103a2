"""Walk the cable's cleaned skeleton graph from F0's cable exit to its free end: the core
of the classical tracer (:func:`craft_ui.annotate.trace.trace_cable`).

The walk starts at the skeleton point where the cable leaves F0 (:func:`find_start`). At a
junction it takes the continuation that bends least (the mBEST idea); a gap (a
thresholding dropout) is bridged when a loose end lies ahead within ``gap_m``, and a
stretch hidden under a fixture (or behind its top, seen at an angle) when a loose end
comes out at the same fixture within 2.5 · ``gap_m``. Beneath pixels painted out as
hidden (the robot, in a simulated or real look), the cable may run any distance and turn
any way, back on itself too: a loose end there joins the nearest other loose end the
hidden pixels reach; the cable coiled beneath is not in the walk, and
:func:`rest_beneath` says when the rest of the cable may lie there. A short stretch that
two strands share at a shallow crossing may be walked twice, and a walk that ends short
of the cable is walked again with other continuations taken (:func:`walk_graph`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from craft_ui.annotate.errors import TraceError
from craft_ui.annotate.segment import Mask
from craft_ui.annotate.skeleton import CleanGraph
from craft_ui.geometry import unit

Array = npt.NDArray[np.float64]


def _point_back(poly: list[Array], dist: float) -> Array:
    """The point ``dist`` back along the path from its end (path points are ≥ 1 px apart
    except at gap bridges, so the last ``dist`` + 2 points suffice)."""
    return _point_along(np.asarray(poly[-(int(dist) + 3) :])[::-1], dist)


def _point_along(chain: Array, dist: float) -> Array:
    """The point ``dist`` along a pixel chain from its start (chain pixels are ≥ 1 px apart,
    so the first ``dist`` + 2 suffice)."""
    chain = chain[: int(dist) + 3]
    seg = np.linalg.norm(np.diff(chain, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] <= dist:
        return chain[-1]
    k = int(np.searchsorted(cum, dist, side="right") - 1)
    t = (dist - cum[k]) / seg[k] if seg[k] > 0 else 0.0
    return chain[k] + t * (chain[k + 1] - chain[k])


def _angle(u: Array, v: Array) -> float:
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    if nu == 0.0 or nv == 0.0:
        return math.pi
    return math.acos(max(-1.0, min(1.0, float(np.dot(u, v)) / (nu * nv))))


def _near(mask: Mask | npt.NDArray[np.bool_] | None, p: Array, radius_px: float) -> bool:
    """Whether ``mask`` has a set pixel within a square of half-side ``radius_px`` around p."""
    if mask is None:
        return False
    r = int(radius_px) + 1
    u, v = round(float(p[0])), round(float(p[1]))
    return bool(np.any(mask[max(0, v - r) : v + r + 1, max(0, u - r) : u + r + 1]))


def rest_beneath(
    g: CleanGraph,
    walk: Walk,
    hidden: npt.NDArray[np.bool_] | None,
    short_px: float,
    width_px: float,
) -> bool:
    """Whether a walk that ends ``short_px`` short of the cable's length has its rest
    beneath painted-out pixels: it went under them (a bridge there, whose straight chord
    says nothing of how much cable lies coiled beneath), it ends at a loose end in plain
    view (the free end, not one going under), and no skeleton it left unwalked could hold
    half of what is missing (so the rest is nowhere in view)."""
    if walk.beneath_px <= 0.0 or _near(hidden, walk.path[-1], 3.0 * width_px):
        return False
    unwalked = sum(
        float(np.sum(np.linalg.norm(np.diff(c, axis=0), axis=1)))
        for k, (_, _, c) in g.edges.items()
        if k not in walk.used
    )
    return unwalked < 0.5 * short_px


def _runs_beneath(
    hidden: npt.NDArray[np.bool_] | None, a: Array, b: Array, width_px: float
) -> bool:
    """Whether the straight line from ``a`` to ``b`` runs beneath ``hidden`` all the way
    (every pixel step within three cable widths of a hidden pixel): a cable that goes in
    under a painted-out arm at one and comes out at the other may lie there unseen."""
    if hidden is None:
        return False
    n = max(2, int(np.linalg.norm(b - a)) + 1)
    return all(_near(hidden, a + (b - a) * t, 3.0 * width_px) for t in np.linspace(0.0, 1.0, n))


@dataclasses.dataclass
class Walk:
    path: list[Array]
    ambiguous_px: list[float]
    bridged: int
    choices: list[int] = dataclasses.field(default_factory=list)
    """How many continuations each junction on the way offered (in the walk's order)."""
    beneath_px: float = 0.0
    """The summed straight length of the bridges beneath painted-out pixels."""
    used: frozenset[int] = frozenset()
    """The edges walked."""

    @property
    def length_px(self) -> float:
        p = np.asarray(self.path)
        return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))) if len(p) > 1 else 0.0


_MAX_BACKTRACKS = 16
"""Walks tried again from a junction when one ends short of the cable: the cable crossing
its own tail near the free end offers the tail as the straighter way on, and the walk that
takes it ends at the free end with most of the cable untraced."""

_CROSSING_WIDTHS = 8.0
"""The longest stretch two crossing strands share (in cable widths): at a 10° crossing the
strands overlap for about six widths."""


def _oriented(g: CleanGraph, k: int, from_node: int) -> Array:
    a, _, c = g.edges[k]
    return c if a == from_node else c[::-1]


class WalkFrom(NamedTuple):
    """What a walk starts from and is bounded by: the graph, the start edge and its index
    and direction, F0's exit, the cable's width, the gap a dead end may bridge, the longest
    path, the bend two continuations are ambiguous within, the occluders' mask (fixtures
    and painted-out pixels) and the painted-out pixels alone (``hidden``, None: none)."""

    g: CleanGraph
    start_edge: int
    start_index: int
    forward: bool
    exit_px: Array
    width_px: float
    gap_px: float
    max_len_px: float
    ambiguity_rad: float
    occluders: Mask | None
    hidden: npt.NDArray[np.bool_] | None = None


def walk_graph(start: WalkFrom, want_px: float = 0.0) -> Walk:
    """Walk the graph from the start edge (:func:`_walk_once`); where the walk ends short of
    ``want_px``, walk again taking the next continuation at the junctions on the way, the
    latest first, each junction's continuations in turn (up to :data:`_MAX_BACKTRACKS`
    walks), and keep the longest."""

    def once(forced: dict[int, int]) -> Walk:
        return _walk_once(start, forced)

    def turns(w: Walk, forced: dict[int, int]) -> list[dict[int, int]]:
        """The walks that take the next continuation at one junction of ``w`` past the
        ones ``forced`` already turned at, the latest first."""
        after = max(forced, default=-1)
        return [
            {**forced, k: forced.get(k, 0) + 1}
            for k in reversed(range(after + 1, len(w.choices)))
            if w.choices[k] >= 2
        ]

    def sibling(w: Walk, forced: dict[int, int]) -> list[dict[int, int]]:
        """The walk that takes the continuation after ``forced``'s at its latest junction,
        where that junction offers one."""
        k = max(forced)
        if k < len(w.choices) and forced[k] + 1 < w.choices[k]:
            return [{**forced, k: forced[k] + 1}]
        return []

    best = once({})
    todo = turns(best, {})
    tried = 0
    while todo and best.length_px < want_px and tried < _MAX_BACKTRACKS:
        forced = todo.pop(0)
        w = once(forced)
        tried += 1
        # Every continuation of a junction gets its turn, not just the second: a side lobe
        # beside the cable (the plate's bevel where the cable bends close to the edge)
        # offers two ways into itself that bend less than the cable's own.
        if w.length_px > best.length_px:
            best = w
            todo = turns(w, forced) + sibling(w, forced) + todo
        else:
            todo = sibling(w, forced) + todo
    return best


def _shared_stretches(g: CleanGraph, max_px: float) -> set[int]:
    """The edges of every chain (through nodes of degree 2) that joins two junctions and is
    at most ``max_px`` long: where two strands cross at a shallow angle they share one."""
    inc = g.incident()
    deg = g.degree()
    out: set[int] = set()
    for start, n_edges in enumerate(deg):
        if n_edges < 3:
            continue
        for k0 in inc.get(start, []):
            chain: list[int] = []
            node, k, length = start, k0, 0.0
            while True:
                ea, eb, ec = g.edges[k]
                chain.append(k)
                length += float(np.sum(np.linalg.norm(np.diff(ec, axis=0), axis=1)))
                node = eb if ea == node else ea
                if length > max_px or deg[node] != 2 or ea == eb:
                    break
                k = next(e for e in inc[node] if e != k)
            if length <= max_px and deg[node] >= 3 and node != start:
                out.update(chain)
    return out


def _walk_once(start: WalkFrom, forced: dict[int, int]) -> Walk:
    """Walk the graph from the start edge, taking the least-bending continuation at each
    junction (the ``forced[k]``-th least at the k-th junction) and bridging gaps at dead
    ends, until the path is ``max_len_px`` long or no continuation is left."""
    (g, start_edge, start_index, forward, exit_px, width_px, gap_px, max_len_px,
     ambiguity_rad, occluders, hidden) = start  # fmt: skip
    inc = g.incident()
    deg = g.degree()
    used: set[int] = {start_edge}
    # Where the cable crosses itself at a shallow angle the two strands share a stretch of
    # skeleton between two junctions, which the cable passes twice: such a short edge
    # between junctions may be walked a second time.
    crossing = _shared_stretches(g, _CROSSING_WIDTHS * width_px)
    twice: set[int] = set()
    a, b, chain = g.edges[start_edge]
    piece = chain[start_index:] if forward else chain[: start_index + 1][::-1]
    node = b if forward else a
    path: list[Array] = [exit_px.astype(float)] + [p for p in piece]
    total = float(np.sum(np.linalg.norm(np.diff(np.asarray(path), axis=0), axis=1)))
    near, far = 0.5 * width_px, 2.5 * width_px
    amb: list[float] = []
    choices: list[int] = []
    bridged = 0
    beneath_px = 0.0
    while total < max_len_px:
        d_in = _point_back(path, near) - _point_back(path, far)
        cands = [
            k for k in inc.get(node, []) if k not in used or (k in crossing and k not in twice)
        ]
        if deg[node] >= 2 and cands:
            scored = []
            centre = g.node_xy[node]
            for k in cands:
                c = _oriented(g, k, node)
                d_out = _point_along(c, far) - (centre if deg[node] >= 3 else c[0])
                scored.append((_angle(d_in, d_out), k))
            scored.sort()
            if len(scored) >= 2 and scored[1][0] - scored[0][0] < ambiguity_rad:
                amb.append(total)
            # A hairpin at a junction is a wrong turn, not the cable.
            viable = [t for t in scored if t[0] <= math.radians(100.0)]
            rank = forced.get(len(choices), 0)
            choices.append(len(viable))
            if rank >= len(viable):
                break
            k = viable[rank][1]
            c = _oriented(g, k, node)
        else:
            # A dead end: bridge a gap if a loose end lies ahead. Ending at a fixture, the
            # cable went under it (or behind it, seen at an angle) and comes out on its far
            # side: there, look further and wider, but only for loose ends at a fixture too.
            end = path[-1]
            occluded = _near(occluders, end, 3.0 * width_px)
            under = _near(hidden, end, 3.0 * width_px)
            reach = gap_px * (2.5 if occluded else 1.0)
            cone_gap = math.radians(110.0 if occluded else 40.0)
            cone_out = math.radians(150.0 if occluded else 60.0)
            best: tuple[float, int, int, float] | None = None
            for k, (ea, eb, ec) in g.edges.items():
                if k in used:
                    continue
                for nd, pts in ((ea, ec), (eb, ec[::-1])):
                    if deg[nd] != 1:
                        continue
                    gap = pts[0] - end
                    dist = float(np.linalg.norm(gap))
                    if dist < 1e-9:
                        continue
                    d_out = _point_along(pts, far) - pts[0]
                    if under and _runs_beneath(hidden, end, pts[0], width_px):
                        # An arm or the robot's body hides more than a fixture does, and
                        # the cable may turn any way beneath it, back on itself too: any
                        # loose end the hidden pixels join this one to is a way on, the
                        # nearest (and least bent) first.
                        score = dist + 0.5 * width_px * _angle(d_in, d_out)
                        if best is None or score < best[0]:
                            best = (score, k, nd, dist)
                        continue
                    if dist > reach:
                        continue
                    if _angle(d_in, gap) > cone_gap:
                        continue
                    if _angle(d_in, d_out) > cone_out:
                        continue
                    if dist > gap_px and not _near(occluders, pts[0], 3.0 * width_px):
                        continue
                    score = dist + 0.5 * width_px * _angle(d_in, d_out)
                    if best is None or score < best[0]:
                        best = (score, k, nd, 0.0)
            if best is None:
                break
            _, k, nd, beneath = best
            beneath_px += beneath
            c = _oriented(g, k, nd)
            node = nd
            bridged += 1
        if k in used:
            twice.add(k)
        used.add(k)
        ea, eb, _ = g.edges[k]
        nxt = eb if ea == node else ea
        if ea == eb:
            nxt = node
        seg = c if np.linalg.norm(c[0] - path[-1]) > 0 else c[1:]
        if len(seg):
            total += float(
                np.sum(np.linalg.norm(np.diff(np.vstack([path[-1], seg]), axis=0), axis=1))
            )
            path.extend(seg)
        node = nxt
    return Walk(
        path=path,
        ambiguous_px=amb,
        bridged=bridged,
        choices=choices,
        beneath_px=beneath_px,
        used=frozenset(used),
    )


def find_start(
    g: CleanGraph,
    exit_px: Array,
    exit_dir_px: Array,
    radius_px: float,
    *,
    joined: Callable[[Array], bool] | None = None,
    far_px: float = 0.0,
) -> tuple[int, int, bool]:
    """(edge, index, forward) of the skeleton point where the cable leaves F0: close to the
    exit, in front of it rather than beside it (another stretch of cable may pass by F0),
    heading along the exit direction, preferably a skeleton end.

    Where no skeleton point lies within ``radius_px``, one up to ``far_px`` away counts
    if ``joined`` says that cable pixels join it to the exit: thinning shortens a line's
    end, by up to centimetres where the cable runs along a diagonal, which thins to a run
    two pixels thick that loses its tip pixel on every pass (development boards
    random_t1_s2071, random_t2_s2079: the cable in plain view, its skeleton 4 cm from
    F0's exit)."""
    best = _best_start(g, exit_px, exit_dir_px, radius_px, 0.0, None)
    if best is None and joined is not None and far_px > radius_px:
        best = _best_start(g, exit_px, exit_dir_px, far_px, radius_px, joined)
    if best is None:
        raise TraceError("no cable found")
    return best[1], best[2], best[3]


def _best_start(
    g: CleanGraph,
    exit_px: Array,
    exit_dir_px: Array,
    radius_px: float,
    beyond_px: float,
    joined: Callable[[Array], bool] | None,
) -> tuple[float, int, int, bool] | None:
    """:func:`find_start`'s choice among the skeleton points between ``beyond_px`` and
    ``radius_px`` from the exit (those ``joined`` accepts, where given)."""
    deg = g.degree()
    ahead = unit(exit_dir_px)
    best: tuple[float, int, int, bool] | None = None
    for k, (a, b, c) in g.edges.items():
        d = np.linalg.norm(c - exit_px, axis=1)
        i = int(np.argmin(d))
        if d[i] > radius_px or d[i] <= beyond_px:
            continue
        if joined is not None and not joined(c[i]):
            continue
        rel = c[i] - exit_px
        lateral = abs(float(rel[0] * ahead[1] - rel[1] * ahead[0]))
        along = float(rel @ ahead)
        for forward in (True, False):
            rest = c[i:] if forward else c[: i + 1][::-1]
            if len(rest) < 2:
                continue
            direction = _point_along(rest, 3.0 * radius_px / 4.0) - rest[0]
            misalign = _angle(exit_dir_px, direction)
            if misalign > math.radians(75.0):
                continue
            start_node = a if forward else b
            at_end = i in (0, len(c) - 1) and deg[start_node] == 1
            score = (
                (lateral + 0.3 * abs(along)) / radius_px
                + 0.6 * misalign / math.pi
                - (0.3 if at_end else 0.0)
            )
            if best is None or score < best[0]:
                best = (score, k, i, forward)
    return best
