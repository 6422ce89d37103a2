"""The simulator's overhead image as a perception input: ``craft-ui render --engine mujoco``
and the perception benchmark's simulated images.

This composes the two layers that may not import each other (``annotate`` and ``robot``):
the simulator renders the board with the cable settled from the seeded lay, and the
perception renderer's imaging imperfections and ground-truth record are applied to it.
"""

from __future__ import annotations

import numpy as np

from craft_ui.annotate.errors import RenderError
from craft_ui.annotate.render import Rendering, RenderOptions, RenderTruth, apply_imaging
from craft_ui.board import Board, Camera
from craft_ui.robot.sim import build_scene
from craft_ui.robot.sim import render_overhead as sim_render_overhead


def render_with_simulator(board: Board, options: RenderOptions) -> Rendering:
    """The simulator's own overhead render of the board with the cable settled from the
    seeded lay, with the same imaging imperfections as the OpenCV engine."""
    if options.tilt_deg != 0.0 or options.distractor:
        raise RenderError(
            "the mujoco engine renders the simulator's straight-down camera without a distractor; "
            "drop --tilt-deg/--distractor or use --engine opencv"
        )
    scene = build_scene(board, options.seed)
    rgb, H = sim_render_overhead(scene, options.width_px, options.height_px)
    cable = np.asarray(scene.cable_xyz(), dtype=float)[:, :2]
    camera = Camera(
        H_pixel_from_board=tuple(tuple(float(v) for v in row) for row in H),  # type: ignore[arg-type]
        image_size_px=(options.width_px, options.height_px),
    )
    image = apply_imaging(rgb, options, np.random.default_rng([options.seed, 7919]))
    truth = RenderTruth(
        seed=options.seed,
        image_size_px=(options.width_px, options.height_px),
        camera=camera,
        cable_radius_m=board.cable.radius_m,
        centreline_board_m=cable,
        centreline_px=camera.pixel_from_board(cable),
        distractor_board_m=None,
        options=options,
    )
    return Rendering(image_rgb=image, truth=truth)
