"""Image ⇄ board: calibration, cable tracing, grasp selection, synthetic overhead renderer.

Depends only on ``craft_ui.board``, ``craft_ui.geometry`` and ``craft_ui.errors``.
"""

from craft_ui.annotate.calibration import Calibration as Calibration
from craft_ui.annotate.calibration import calibrate_from_holes as calibrate_from_holes
from craft_ui.annotate.calibration import camera_from_pose as camera_from_pose
from craft_ui.annotate.calibration import fit_homography as fit_homography
from craft_ui.annotate.calibration import hole_at_pixel as hole_at_pixel
from craft_ui.annotate.calibration import homography_from_pose as homography_from_pose
from craft_ui.annotate.errors import CalibrationError as CalibrationError
from craft_ui.annotate.errors import ClickError as ClickError
from craft_ui.annotate.errors import GraspError as GraspError
from craft_ui.annotate.errors import ImageError as ImageError
from craft_ui.annotate.errors import PerceptionError as PerceptionError
from craft_ui.annotate.errors import RenderError as RenderError
from craft_ui.annotate.errors import TraceError as TraceError
from craft_ui.annotate.grasp import image_grasp_selector as image_grasp_selector
from craft_ui.annotate.grid import GridFit as GridFit
from craft_ui.annotate.grid import detect_grid as detect_grid
from craft_ui.annotate.render import Rendering as Rendering
from craft_ui.annotate.render import RenderOptions as RenderOptions
from craft_ui.annotate.render import RenderTruth as RenderTruth
from craft_ui.annotate.render import default_camera as default_camera
from craft_ui.annotate.render import render_overhead as render_overhead
from craft_ui.annotate.render import write_rendering as write_rendering
from craft_ui.annotate.segment import SPECK_EXTENT_WIDTHS as SPECK_EXTENT_WIDTHS
from craft_ui.annotate.segment import cable_mask as cable_mask
from craft_ui.annotate.segment import load_image as load_image
from craft_ui.annotate.trace import TraceOptions as TraceOptions
from craft_ui.annotate.trace import TraceResult as TraceResult
from craft_ui.annotate.trace import camera_for_image as camera_for_image
from craft_ui.annotate.trace import trace_cable as trace_cable
from craft_ui.annotate.tracers import Tracer as Tracer
from craft_ui.annotate.tracers import learned_available as learned_available
from craft_ui.annotate.tracers import make_tracer as make_tracer
