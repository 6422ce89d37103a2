"""The CRAFT planner: pure functions from a board and a route to a plan of gripper steps.

No I/O, no clock, no viser, no mujoco: everything here is deterministic geometry.
"""

from craft_ui.planner.baseline import build_baseline_plan as build_baseline_plan
from craft_ui.planner.build import PLANNERS as PLANNERS
from craft_ui.planner.build import build_plan_for_board as build_plan_for_board
from craft_ui.planner.build import default_cable_lay as default_cable_lay
from craft_ui.planner.build import free_end_step as free_end_step
from craft_ui.planner.build import replan_free_end as replan_free_end
from craft_ui.planner.craft import build_plan as build_plan
from craft_ui.planner.difficulty import Difficulty as Difficulty
from craft_ui.planner.difficulty import difficulty as difficulty
from craft_ui.planner.difficulty import tier_of as tier_of
from craft_ui.planner.difficulty import turning_angle_deg as turning_angle_deg
from craft_ui.planner.grasp import GraspSelector as GraspSelector
from craft_ui.planner.grasp import segment_grasp as segment_grasp
from craft_ui.planner.grasp import segment_grasp_selector as segment_grasp_selector
from craft_ui.planner.params import PARAM_RANGES as PARAM_RANGES
from craft_ui.planner.params import PlannerParams as PlannerParams
from craft_ui.planner.plan import PLAN_SCHEMA as PLAN_SCHEMA
from craft_ui.planner.plan import Plan as Plan
from craft_ui.planner.plan import PlanInputs as PlanInputs
from craft_ui.planner.plan import Pose as Pose
from craft_ui.planner.plan import Step as Step
from craft_ui.planner.swap import SwapTrigger as SwapTrigger
from craft_ui.planner.swap import hand_swaps as hand_swaps
from craft_ui.planner.swap import side_arm as side_arm
