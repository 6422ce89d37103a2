"""The view panel: put this browser's camera back where it started, or straight above
the board (each browser has its own camera; nothing here touches the state)."""

from __future__ import annotations

from typing import Any

import numpy as np

from craft_ui.board import Board

from .board_view import plate_extent
from .seams import PanelHost


def initial_camera(board: Board) -> tuple[np.ndarray, np.ndarray]:
    """(position, look_at) of the opening view: above and in front of the board, aimed a
    little to the robot's left (+y) so the board is not hidden under the control panel."""
    ext = plate_extent(board)
    cx, cy = ext.centre_xy_m
    aim = board.placement.robot_from_board((cx, cy, 0.0)) + np.array([0.0, 0.09, 0.0])
    return aim + np.array([0.45, 0.0, 0.55]), aim


def top_camera(board: Board) -> tuple[np.ndarray, np.ndarray]:
    """(position, look_at) straight above the board's centre, high enough to see it whole."""
    ext = plate_extent(board)
    cx, cy = ext.centre_xy_m
    centre = board.placement.robot_from_board((cx, cy, 0.0))
    height = 1.6 * max(ext.width_m, ext.height_m) + 0.1
    return centre + np.array([0.0, 0.0, height]), centre


class ViewPanel:
    def __init__(self, app: PanelHost) -> None:
        gui = app.server.gui
        self.app = app
        with gui.add_folder("View"):
            self.reset = gui.add_button("Reset camera", hint="Back to the opening view")
            self.top = gui.add_button("Top view", hint="Look straight down at the board")
        self.reset.on_click(lambda e: self._place(e.client, *initial_camera(app.state.board)))
        self.top.on_click(lambda e: self._place(e.client, *top_camera(app.state.board), top=True))

    @staticmethod
    def _place(
        client: Any, position: np.ndarray, look_at: np.ndarray, *, top: bool = False
    ) -> None:
        if client is None:
            return
        # Looking straight down, "up" on the screen is the robot's +x (away from it).
        client.camera.up_direction = (1.0, 0.0, 0.0) if top else (0.0, 0.0, 1.0)
        client.camera.position = tuple(position)
        client.camera.look_at = tuple(look_at)

    def sync(self, s: Any) -> None:
        """Nothing of the state shows here."""
