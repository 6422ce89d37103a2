"""The MuJoCo simulation backend: the board's scene, the YuMi, caging grippers, routed checks.

Importing this package selects MuJoCo's headless EGL renderer unless ``MUJOCO_GL`` is already
set (it must be chosen before ``mujoco`` is first imported).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from craft_ui.robot.sim.backend import SimBackend as SimBackend
from craft_ui.robot.sim.checks import RoutedCheck as RoutedCheck
from craft_ui.robot.sim.checks import check_connector as check_connector
from craft_ui.robot.sim.checks import check_item as check_item
from craft_ui.robot.sim.checks import check_slot as check_slot
from craft_ui.robot.sim.checks import check_wrap as check_wrap
from craft_ui.robot.sim.cli import SimOptions as SimOptions
from craft_ui.robot.sim.cli import run_sim as run_sim
from craft_ui.robot.sim.config import SimConfig as SimConfig
from craft_ui.robot.sim.config import SimError as SimError
from craft_ui.robot.sim.harness import simulate as simulate
from craft_ui.robot.sim.render import render_overhead as render_overhead
from craft_ui.robot.sim.scene import SimScene as SimScene
from craft_ui.robot.sim.scene import build_scene as build_scene
