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


def free_end_step(plan: Plan) -> int | None:
    """The index of the step before which :func:`replan_free_end` would plan ``plan`` again
    from a newer view of the cable: a final connector's first step, or, after a fetch of the
    free end, the next grasp of it. None where there is none, or the plan's inputs are not
    recorded (the baseline's, one read from JSON, one planned with a grasp selector)."""
    return None if plan.inputs is None else plan.inputs.next_look_step


def replan_free_end(board: Board, plan: Plan, cable_seen: npt.ArrayLike) -> Plan | None:
    """``plan`` with its final connector's steps from :func:`free_end_step` on planned again
    from the cable as seen just before that step (``cable_seen``, (N, 2) board frame from
    F0) as well as every earlier view: the route's motions drag the tail about, so the free
    end is seldom where the first trace saw it, and a fetch puts it somewhere new.

    None where :func:`free_end_step` is. Every step before that one comes out the same (a
    view shapes only the steps after it is taken); where one did not, the plan would no
    longer be the one that ran, and None is returned too.

    Raises:
        PlanError: the steps cannot be planned from the cable as seen.
    """
    index = free_end_step(plan)
    if index is None or plan.inputs is None:
        return None
    seen = build_plan(
        board,
        board.route(plan.route),
        np.asarray(plan.inputs.initial_cable_xy_m, dtype=np.float64),
        plan.inputs.params,
        free_end_views=[*plan.inputs.free_end_views, cable_seen],
    )
    return seen if seen.steps[:index] == plan.steps[:index] else None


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
) -> Plan:
    """Plan ``route`` on ``board`` with the CRAFT planner or the baseline.

    Args:
        initial_cable: the traced cable from F0, (N, 2) board-frame; None plans with
            :func:`default_cable_lay`.
        grasp_selector: the follower's grasps (CRAFT only; the baseline takes none).

    Raises:
        PlanError: an unknown planner, or whatever the planner refuses.
    """
    cable = default_cable_lay(board) if initial_cable is None else initial_cable
    if planner == "craft":
        return build_plan(board, route, cable, params, grasp_selector)
    if planner == "baseline":
        return build_baseline_plan(board, route, cable, params)
    raise PlanError(f"unknown planner {planner!r}; valid options: {', '.join(PLANNERS)}")
