"""What the execution session plugs into the supervisor for a connected backend: the
run-time follower grasp from a fresh overhead image, and the free end replanned from the
cable as the backend sees it."""

from __future__ import annotations

from collections.abc import Callable

from craft_ui.board import Board
from craft_ui.planner.plan import Plan
from craft_ui.robot.backend import Backend, SeesSettledCable
from craft_ui.robot.runner import ImageCapture, overhead_grasp_refiner, sim_perception
from craft_ui.robot.runner import free_end_replanner as runner_free_end_replanner
from craft_ui.robot.supervisor import GraspRefiner, Replanner

RefinerFactory = Callable[[str, Backend, Board], GraspRefiner | None]
"""The grasp refiner for a connected backend (kind, backend, board), or None."""


OverheadFactory = Callable[[str, Backend], ImageCapture | None]
"""The overhead camera of a connected backend (kind, backend), or None where it has none."""


def overhead_camera(kind: str, backend: Backend) -> ImageCapture | None:
    """The simulator's straight-down render, the arms drawn and masked from their poses as
    over a real board (:func:`craft_ui.robot.runner.sim_perception`); the real robot has no
    camera interface in this project."""
    if kind != "sim":
        return None
    return sim_perception(backend).capture


def default_refiner(kind: str, backend: Backend, board: Board) -> GraspRefiner | None:
    """The simulator refines grasps from its own overhead render; the real robot has no
    camera interface in this project, so its follower grasps stay as planned."""
    capture = overhead_camera(kind, backend)
    return None if capture is None else overhead_grasp_refiner(board, capture)


def free_end_replanner(backend: Backend, board: Board) -> Replanner:
    """Plans a final connector's steps again from the cable as the backend sees it when the
    route reaches them (the simulator sees its cable; the real robot, without a camera
    interface in this project, sees none, and its plan runs as previewed)."""

    if isinstance(backend, SeesSettledCable):
        # The simulator can wait for the cable to come to rest before it looks.
        return runner_free_end_replanner(board, backend.settled_cable)

    def replan(plan: Plan, index: int) -> Plan | None:
        cable = backend.state().cable_xyz_m
        if cable is None:
            return None
        return runner_free_end_replanner(board, lambda: cable)(plan, index)

    return replan
