"""Thinning and the skeleton graph."""

from __future__ import annotations

import cv2
import numpy as np

from craft_ui.annotate.skeleton import build_graph, clean_graph, thin


def test_thick_line_thins_to_one_pixel() -> None:
    mask = np.zeros((60, 120), np.uint8)
    cv2.line(mask, (10, 15), (110, 45), (255,), 7)
    skel = thin(mask)
    assert skel.sum() > 80
    # One pixel wide: no 2×2 block is fully set.
    blocks = skel[:-1, :-1] & skel[1:, :-1] & skel[:-1, 1:] & skel[1:, 1:]
    assert not blocks.any()
    g = build_graph(skel)
    assert sorted(g.node_degree.tolist()) == [1, 1]
    assert len(g.edges) == 1


def test_cross_is_one_junction_of_four_after_cleaning() -> None:
    mask = np.zeros((100, 100), np.uint8)
    cv2.line(mask, (10, 50), (90, 50), (255,), 7)
    cv2.line(mask, (50, 10), (50, 90), (255,), 7)
    g = clean_graph(build_graph(thin(mask)), spur_px=10.0, merge_px=17.0)
    deg = g.degree()
    assert sorted(int(d) for d in deg if d > 0) == [1, 1, 1, 1, 4]


def test_spur_is_pruned() -> None:
    mask = np.zeros((60, 120), np.uint8)
    cv2.line(mask, (10, 30), (110, 30), (255,), 7)
    cv2.circle(mask, (60, 36), 5, (255,), -1)  # a bump where the cable touches a hole
    g = clean_graph(build_graph(thin(mask)), spur_px=11.0, merge_px=17.0)
    ends = [i for i, d in enumerate(g.degree()) if d == 1]
    assert len(ends) == 2
