"""What the execution session plugs into the supervisor for a connected backend: the
run-time follower grasp from a fresh overhead image, and the free end replanned from the
cable as the backend sees it."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from craft_ui.annotate import image_grasp_selector
from craft_ui.board import Board, Camera
from craft_ui.planner import free_end_step, replan_free_end
from craft_ui.planner.grasp import GraspPoint, pose_yaw_of
from craft_ui.planner.plan import Plan, Pose, Step
from craft_ui.robot.backend import Backend, SeesSettledCable
from craft_ui.robot.supervisor import GraspRefiner, Replanner

RefinerFactory = Callable[[str, Backend, Board], GraspRefiner | None]
"""The grasp refiner for a connected backend (kind, backend, board), or None."""

ImageCapture = Callable[[], tuple[npt.NDArray[np.uint8], Camera]]
"""A fresh overhead image of the board and the camera that took it."""


def overhead_grasp_refiner(board: Board, capture: ImageCapture) -> GraspRefiner:
    """The paper's run-time follower grasp: perception on a fresh overhead image.

    The follower's grasp steps arrive at the plan's predicted grasp P̃_l; the image's cable
    nearest to it (threshold, BFS, RANSAC line; :func:`craft_ui.annotate.image_grasp_selector`)
    gives the grasp point and yaw, which every grasp step takes (heights unchanged).

    Raises (from the refiner): perception errors (no cable near P̃_l, bad image), which the
    supervisor reports before keeping the planned grasp.
    """

    def refine(steps: Sequence[Step]) -> Sequence[Step]:
        image, camera = capture()
        select = image_grasp_selector(image, camera, board=board)
        first = steps[0].pose
        g = select(np.array([first.x_m, first.y_m]))
        yaw = pose_yaw_of(GraspPoint(g.xy_m, g.yaw_rad))
        return [
            dataclasses.replace(s, pose=Pose(g.xy_m[0], g.xy_m[1], s.pose.z_m, yaw)) for s in steps
        ]

    return refine


def default_refiner(kind: str, backend: Backend, board: Board) -> GraspRefiner | None:
    """The simulator refines grasps from its own overhead render; the real robot has no
    camera interface in this project, so its follower grasps stay as planned."""
    if kind != "sim":
        return None

    def capture() -> tuple[npt.NDArray[np.uint8], Camera]:
        from craft_ui.robot.sim import render_overhead  # MuJoCo loads only with the simulator

        w, h = 1280, 720
        rgb, H = render_overhead(backend, w, h)
        rows = tuple(tuple(float(v) for v in row) for row in H)
        return rgb, Camera(H_pixel_from_board=rows, image_size_px=(w, h))  # type: ignore[arg-type]

    return overhead_grasp_refiner(board, capture)


def free_end_replanner(backend: Backend, board: Board) -> Replanner:
    """Plans a final connector's steps again from the cable as the backend sees it when the
    route reaches them (the simulator sees its cable; the real robot, without a camera
    interface in this project, sees none, and its plan runs as previewed)."""

    def replan(plan: Plan, index: int) -> Plan | None:
        if index != free_end_step(plan):
            return None
        # The simulator can wait for the cable to come to rest before it looks.
        if isinstance(backend, SeesSettledCable):
            cable = backend.settled_cable()
        else:
            cable = backend.state().cable_xyz_m
        if cable is None:
            return None
        return replan_free_end(board, plan, np.asarray(cable, dtype=np.float64)[:, :2])

    return replan
