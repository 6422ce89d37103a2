"""The real services behind :class:`~craft_ui.app.state.Services`: the planner, photo
reading, the perception tracer (``craft_ui.annotate``) and the arms' IK."""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np

from craft_ui.annotate import trace_cable
from craft_ui.board import Board, Route
from craft_ui.planner import Plan, build_plan_for_board

from .errors import PhotoError
from .state import CableTrace, Photo, Services

log = logging.getLogger(__name__)


def load_photo(path: Path) -> Photo:
    """Read an image file as RGB.

    Raises:
        PhotoError: the file is missing or is not an image OpenCV can read.
    """
    p = Path(path)
    if not p.is_file():
        raise PhotoError(
            f'photo {str(p)!r} does not exist; fix the board\'s "image" or upload the photo'
        )
    data = np.fromfile(p, dtype=np.uint8)
    bgr = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if bgr is None:
        raise PhotoError(f"photo {str(p)!r} is not a readable image; use a PNG or JPEG")
    return Photo(
        path=p.resolve(),
        rgb=np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8),
        mtime_ns=p.stat().st_mtime_ns,
    )


def plan_with_planner(board: Board, route: Route, trace: CableTrace | None) -> Plan:
    """The CRAFT planner for (board, route), from the traced cable when there is one."""
    initial = None
    if trace is not None and trace.status == "complete" and len(trace.points_xy_m) >= 2:
        initial = np.asarray(trace.points_xy_m, dtype=float)
    return build_plan_for_board(board, route, initial_cable=initial)


def trace_with_perception(board: Board, photo: Photo, route: Route | None) -> CableTrace:
    """The cable traced from F0 in the photo (``craft_ui.annotate.trace_cable``), with the
    initial grasps for the route's F1 and F2."""
    result = trace_cable(photo.rgb, board, route=route)
    pts = np.asarray(result.points_board_m, dtype=float).reshape(-1, 2)
    return CableTrace(
        status=str(result.status),
        points_xy_m=tuple((float(x), float(y)) for x, y in pts),
        grasp_follow=result.grasp_follow,
        grasp_lead=result.grasp_lead,
    )


def default_services(backend: str = "none") -> Services:
    """Planner, photo reader, the tracer, and the arms' IK (that of ``backend``, the one
    that will run the plan)."""
    from .arm_preview import preview_arms

    return Services(
        plan=plan_with_planner,
        load_photo=load_photo,
        trace=trace_with_perception,
        arms=preview_arms(backend),
    )
