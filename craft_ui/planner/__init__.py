"""The CRAFT planner: pure functions from a board and a route to a plan of gripper steps.

No I/O, no clock, no viser, no mujoco: everything here is deterministic geometry.
"""

from craft_ui.planner.difficulty import Difficulty as Difficulty
from craft_ui.planner.difficulty import difficulty as difficulty
from craft_ui.planner.difficulty import tier_of as tier_of
from craft_ui.planner.difficulty import turning_angle_deg as turning_angle_deg
from craft_ui.planner.params import PARAM_RANGES as PARAM_RANGES
from craft_ui.planner.params import PlannerParams as PlannerParams
from craft_ui.planner.plan import PLAN_SCHEMA as PLAN_SCHEMA
from craft_ui.planner.plan import Plan as Plan
from craft_ui.planner.plan import Pose as Pose
from craft_ui.planner.plan import Step as Step
