"""Planning a route on a board in one call (``craft-ui plan``): :func:`build_plan_for_board`."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, FixtureType, Route
from craft_ui.errors import PlanError
from craft_ui.planner.baseline import build_baseline_plan
from craft_ui.planner.craft import build_plan
from craft_ui.planner.grasp import GraspSelector
from craft_ui.planner.params import PlannerParams
from craft_ui.planner.plan import Plan

PLANNERS = ("craft", "baseline")


def default_cable_lay(board: Board) -> npt.NDArray[np.float64]:
    """The cable as planned when nothing traced it: straight out of F0 along the connector's
    exit yaw, from the exit (half the connector's length from its hole, where
    :func:`craft_ui.geometry.random_cable_lay` starts too) for the cable's whole length.

    It ignores fixtures in its way; it exists so that a plan can be previewed before the
    cable is traced or simulated.
    """
    f0 = board.fixtures.by_id(0)
    length = board.fixture_geometry[FixtureType.CONNECTOR].length_m
    d = np.array([math.cos(f0.yaw_rad), math.sin(f0.yaw_rad)])
    start = board.grid.xy_of_hole(f0.hole) + (length / 2.0) * d
    return np.stack([start, start + board.cable.length_m * d])


def build_plan_for_board(
    board: Board,
    route: Route,
    *,
    params: PlannerParams = PlannerParams(),  # noqa: B008 (frozen, validated once)
    planner: str = "craft",
    initial_cable: npt.ArrayLike | None = None,
    grasp_selector: GraspSelector | None = None,
    free_end_cable: npt.ArrayLike | None = None,
) -> Plan:
    """Plan ``route`` on ``board`` with the CRAFT planner or the baseline.

    Args:
        initial_cable: the traced cable from F0, (N, 2) board-frame; None plans with
            :func:`default_cable_lay`.
        grasp_selector: the follower's grasps (CRAFT only; the baseline takes none).
        free_end_cable: the cable as seen before a final connector (CRAFT only, see
            :func:`~craft_ui.planner.craft.build_plan`).

    Raises:
        PlanError: an unknown planner, or whatever the planner refuses.
    """
    cable = default_cable_lay(board) if initial_cable is None else initial_cable
    if planner == "craft":
        return build_plan(board, route, cable, params, grasp_selector, free_end_cable)
    if planner == "baseline":
        return build_baseline_plan(board, route, cable, params)
    raise PlanError(f"unknown planner {planner!r}; valid options: {', '.join(PLANNERS)}")
