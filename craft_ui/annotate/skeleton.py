"""Skeleton of a binary mask and its pixel graph.

Thinning is Zhang–Suen's, evaluated only on foreground pixels through 256-entry lookup
tables (the cable covers a few percent of the image, so this is much faster than a
full-image pass). The graph has a node per end pixel and per cluster of junction pixels,
and an edge per chain of skeleton pixels between two nodes.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.intp]

SPUR_WIDTHS = 2.0
"""Dead-end branches shorter than this many cable widths are pruned: a hole the cable runs
past (merged with it by blur) makes one up to about two widths long."""

MERGE_WIDTHS = 2.5
"""Junctions closer than this many cable widths are one crossing (an X thins to two Ys)."""
Array = npt.NDArray[np.float64]

# Neighbour order P2..P9 of Zhang–Suen: N, NE, E, SE, S, SW, W, NW as (dy, dx).
_OFFSETS = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))


def _build_luts() -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    lut1 = np.zeros(256, dtype=bool)
    lut2 = np.zeros(256, dtype=bool)
    for code in range(256):
        p = [(code >> k) & 1 for k in range(8)]  # p[0] = P2 … p[7] = P9
        b = sum(p)
        a = sum(1 for k in range(8) if p[k] == 0 and p[(k + 1) % 8] == 1)
        if not (2 <= b <= 6 and a == 1):
            continue
        p2, _p3, p4, _p5, p6, _p7, p8, _p9 = p
        lut1[code] = p2 * p4 * p6 == 0 and p4 * p6 * p8 == 0
        lut2[code] = p2 * p4 * p8 == 0 and p2 * p6 * p8 == 0
    return lut1, lut2


_LUT1, _LUT2 = _build_luts()


def _staircase_lut() -> npt.NDArray[np.bool_]:
    """Pixels that only thicken a diagonal step: two 4-neighbours at a right angle set, and
    removing the pixel keeps its neighbourhood one 8-connected piece."""
    lut = np.zeros(256, dtype=bool)
    for code in range(256):
        p = [(code >> k) & 1 for k in range(8)]
        n, e, s, w = p[0], p[2], p[4], p[6]
        corner = (n and e) or (e and s) or (s and w) or (w and n)
        if not corner or sum(p) < 2:
            continue
        # 8-connectivity of the ring without the centre: count runs of set pixels, where a
        # corner pixel bridges its two edge neighbours.
        ring = [p[k] for k in range(8)]
        seen = [False] * 8
        runs = 0
        for k in range(8):
            if ring[k] and not seen[k]:
                runs += 1
                stack = [k]
                while stack:
                    j = stack.pop()
                    if seen[j]:
                        continue
                    seen[j] = True
                    for dj in (-1, 1):
                        m = (j + dj) % 8
                        if ring[m] and not seen[m]:
                            stack.append(m)
                    if j % 2 == 0:  # an edge neighbour also touches the next edge neighbours
                        for dj in (-2, 2):
                            m = (j + dj) % 8
                            if ring[m] and not seen[m]:
                                stack.append(m)
        lut[code] = runs == 1
    return lut


_STAIR = _staircase_lut()


def _codes(img: npt.NDArray[np.uint8], ys: IntArray, xs: IntArray) -> IntArray:
    """8-neighbour code of each pixel (bit k = neighbour P(k+2) set)."""
    flat = img.ravel()
    w = img.shape[1]
    base = ys * w + xs
    code = np.zeros(len(ys), dtype=np.intp)
    for k, (dy, dx) in enumerate(_OFFSETS):
        code |= flat[base + (dy * w + dx)].astype(np.intp) << k
    return code


def thin(mask: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """One-pixel-wide 8-connected skeleton (values 0/1) of a binary mask (nonzero = set)."""
    img = np.zeros((mask.shape[0] + 2, mask.shape[1] + 2), dtype=np.uint8)
    img[1:-1, 1:-1] = mask > 0
    ys, xs = np.nonzero(img)
    ys = ys.astype(np.intp)
    xs = xs.astype(np.intp)
    while True:
        changed = False
        for lut in (_LUT1, _LUT2):
            code = _codes(img, ys, xs)
            kill = lut[code]
            if np.any(kill):
                img[ys[kill], xs[kill]] = 0
                ys, xs = ys[~kill], xs[~kill]
                changed = True
        if not changed:
            break
    # Remove staircase pixels, one corner orientation at a time so no two neighbours that
    # depend on each other go together.
    for need in ((0, 2), (2, 4), (4, 6), (6, 0)):
        code = _codes(img, ys, xs)
        a, b = need
        sel = _STAIR[code] & (((code >> a) & 1) == 1) & (((code >> b) & 1) == 1)
        # Never remove two adjacent pixels in one go: keep a pixel if a selected pixel
        # precedes it in raster order among its neighbours.
        if np.any(sel):
            cand = np.zeros_like(img)
            cand[ys[sel], xs[sel]] = 1
            ys_s, xs_s = ys[sel], xs[sel]
            blocked = np.zeros(len(ys_s), dtype=bool)
            for dy, dx in ((-1, -1), (-1, 0), (-1, 1), (0, -1)):
                blocked |= cand[ys_s + dy, xs_s + dx] == 1
            kill_y, kill_x = ys_s[~blocked], xs_s[~blocked]
            img[kill_y, kill_x] = 0
            alive = img[ys, xs] == 1
            ys, xs = ys[alive], xs[alive]
    return img[1:-1, 1:-1]


@dataclasses.dataclass(frozen=True, eq=False)
class SkeletonGraph:
    """Nodes and edges of a skeleton.

    Attributes:
        node_xy: (M, 2) node positions (x = u, y = v), pixels; a junction node sits at the
            mean of its cluster.
        node_degree: (M,) number of edge ends at each node.
        edges: list of (node_a, node_b, chain) with chain an (L, 2) int array of (u, v)
            pixels from node a's side to node b's side (node pixels included at both ends).
        pixel_node: dict from a node pixel (u, v) to its node id.
    """

    node_xy: npt.NDArray[np.float64]
    node_degree: npt.NDArray[np.intp]
    edges: list[tuple[int, int, npt.NDArray[np.intp]]]
    pixel_node: dict[tuple[int, int], int]

    def incident(self, node: int) -> list[int]:
        """Edge indices with an end at ``node`` (a self-loop appears twice)."""
        out = []
        for k, (a, b, _) in enumerate(self.edges):
            if a == node:
                out.append(k)
            if b == node:
                out.append(k)
        return out


def build_graph(skel: npt.NDArray[np.uint8]) -> SkeletonGraph:
    """The pixel graph of a one-pixel-wide skeleton (nonzero = set).

    End pixels (one neighbour) are nodes; junction pixels (three or more neighbours) are
    grouped into 8-connected clusters, one node each. Closed loops without any node are
    ignored (a cable traced from its connector always has an end).
    """
    h, w = skel.shape
    pad = np.zeros((h + 2, w + 2), dtype=np.uint8)
    pad[1:-1, 1:-1] = skel > 0
    ys, xs = np.nonzero(pad)
    n = len(ys)
    index = np.full(pad.shape, -1, dtype=np.int32)
    index[ys, xs] = np.arange(n, dtype=np.int32)
    nbr = np.stack([index[ys + dy, xs + dx] for dy, dx in _OFFSETS], axis=1)
    degree = (nbr >= 0).sum(axis=1)
    is_junction = degree >= 3
    is_end = degree == 1

    # Junction clusters.
    jmask = np.zeros(pad.shape, dtype=np.uint8)
    jmask[ys[is_junction], xs[is_junction]] = 1
    node_of = np.full(n, -1, dtype=np.intp)
    node_xy: list[tuple[float, float]] = []
    if np.any(is_junction):
        nlab, lab = cv2.connectedComponents(jmask, connectivity=8)
        jl = lab[ys[is_junction], xs[is_junction]] - 1
        jidx = np.nonzero(is_junction)[0]
        node_of[jidx] = jl
        for c in range(nlab - 1):
            sel = jidx[jl == c]
            node_xy.append((float(xs[sel].mean() - 1), float(ys[sel].mean() - 1)))
    for i in np.nonzero(is_end)[0]:
        node_of[i] = len(node_xy)
        node_xy.append((float(xs[i] - 1), float(ys[i] - 1)))

    nbr_l = nbr.tolist()
    node_l = node_of.tolist()
    xs_l = (xs - 1).tolist()
    ys_l = (ys - 1).tolist()
    visited = [False] * n  # chain (degree-2) pixels already in an edge
    edges: list[tuple[int, int, npt.NDArray[np.intp]]] = []
    seen_pairs: set[tuple[int, int]] = set()
    for start in np.nonzero(node_of >= 0)[0].tolist():
        a = node_l[start]
        for first in nbr_l[start]:
            if first < 0:
                continue
            if node_l[first] >= 0:
                # Two node pixels touching: an edge of no chain, unless in the same cluster.
                b = node_l[first]
                if b != a:
                    key = (min(start, first), max(start, first))
                    if key not in seen_pairs:
                        seen_pairs.add(key)
                        edges.append(
                            (
                                a,
                                b,
                                np.array([[xs_l[start], ys_l[start]], [xs_l[first], ys_l[first]]]),
                            )
                        )
                continue
            if visited[first]:
                continue
            chain = [start, first]
            visited[first] = True
            prev, cur = start, first
            end_node = -1
            while True:
                nxt = -1
                for q in nbr_l[cur]:
                    if q < 0 or q == prev:
                        continue
                    if node_l[q] >= 0 and q != start:
                        nxt = q
                        break
                    if node_l[q] < 0 and not visited[q]:
                        nxt = q
                if nxt < 0:
                    # Back at the start cluster, or a dangling chain: close on a node pixel
                    # among the neighbours if any.
                    for q in nbr_l[cur]:
                        if q >= 0 and q != prev and node_l[q] >= 0:
                            nxt = q
                            break
                    if nxt < 0:
                        break
                chain.append(nxt)
                if node_l[nxt] >= 0:
                    end_node = node_l[nxt]
                    break
                visited[nxt] = True
                prev, cur = cur, nxt
            if end_node < 0:
                continue
            pts = np.array([[xs_l[i], ys_l[i]] for i in chain], dtype=np.intp)
            edges.append((a, end_node, pts))
    deg = np.zeros(len(node_xy), dtype=np.intp)
    for a, b, _ in edges:
        deg[a] += 1
        deg[b] += 1
    pixel_node = {(xs_l[i], ys_l[i]): node_l[i] for i in np.nonzero(node_of >= 0)[0].tolist()}
    return SkeletonGraph(
        node_xy=np.asarray(node_xy, dtype=float).reshape(-1, 2),
        node_degree=deg,
        edges=edges,
        pixel_node=pixel_node,
    )


def _chain_length(chain: Array) -> float:
    return float(np.sum(np.linalg.norm(np.diff(chain.astype(float), axis=0), axis=1)))


@dataclasses.dataclass
class CleanGraph:
    """A skeleton graph after clean-up: node positions (pixels) and edges by id, each
    (node_a, node_b, chain) with the chain's (u, v) pixels as floats from a to b."""

    node_xy: Array
    edges: dict[int, tuple[int, int, Array]]

    def degree(self) -> npt.NDArray[np.intp]:
        d = np.zeros(len(self.node_xy), dtype=np.intp)
        for a, b, _ in self.edges.values():
            d[a] += 1
            d[b] += 1
        return d

    def shifted(self, du: float, dv: float) -> CleanGraph:
        """The same graph with every pixel coordinate moved by (du, dv)."""
        d = np.array([du, dv])
        return CleanGraph(
            node_xy=self.node_xy + d,
            edges={k: (a, b, c + d) for k, (a, b, c) in self.edges.items()},
        )

    def incident(self) -> dict[int, list[int]]:
        inc: dict[int, list[int]] = {}
        for k, (a, b, _) in self.edges.items():
            inc.setdefault(a, []).append(k)
            if b != a:
                inc.setdefault(b, []).append(k)
        return inc


def clean_graph(sg: SkeletonGraph, spur_px: float, merge_px: float) -> CleanGraph:
    """Prune spurs shorter than ``spur_px`` (bumps where the cable touches a hole, forks at
    a rounded end) and merge junctions joined by an edge shorter than ``merge_px`` (a
    crossing seen as two Y-junctions)."""
    g = CleanGraph(
        node_xy=sg.node_xy.copy(),
        edges={
            k: (a, b, c.astype(float))
            for k, (a, b, c) in enumerate(sg.edges)
            if not (a == b and len(c) <= 4)
        },
    )
    # Spurs: short edges from a junction to a dead end (bumps where the cable touches a
    # hole, forks at a rounded end). Repeat: pruning can expose new ones.
    for _ in range(3):
        deg = g.degree()
        drop = [
            k
            for k, (a, b, c) in g.edges.items()
            if a != b
            and ((deg[a] == 1 and deg[b] >= 3) or (deg[b] == 1 and deg[a] >= 3))
            and _chain_length(c) < spur_px
        ]
        if not drop:
            break
        for k in drop:
            del g.edges[k]
    # Two junctions a short edge apart are one crossing (X seen as two Ys).
    deg = g.degree()
    parent = list(range(len(g.node_xy)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    merged = []
    for k, (a, b, c) in g.edges.items():
        if a != b and deg[a] >= 3 and deg[b] >= 3 and _chain_length(c) < merge_px:
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[rb] = ra
                merged.append(k)
    if merged:
        for k in merged:
            del g.edges[k]
        roots: dict[int, list[int]] = {}
        for i in range(len(g.node_xy)):
            roots.setdefault(find(i), []).append(i)
        xy = g.node_xy.copy()
        for r, members in roots.items():
            if len(members) > 1:
                xy[r] = g.node_xy[members].mean(axis=0)
        g.node_xy = xy
        g.edges = {k: (find(a), find(b), c) for k, (a, b, c) in g.edges.items()}
        # Parallel short edges inside a merged crossing turn into small loops: drop them.
        g.edges = {
            k: (a, b, c)
            for k, (a, b, c) in g.edges.items()
            if a != b or _chain_length(c) > 3.0 * merge_px
        }
    return g


def graph_pixels(g: CleanGraph, shape: tuple[int, int]) -> npt.NDArray[np.uint8]:
    """The cleaned skeleton as a 0/1 image of ``shape`` (h, w)."""
    out = np.zeros(shape, dtype=np.uint8)
    for _, _, c in g.edges.values():
        ci = np.round(c).astype(np.intp)
        out[ci[:, 1], ci[:, 0]] = 1
    return out
