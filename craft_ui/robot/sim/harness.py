"""A simulated run of one route with the paper's protocol: the scene built from a seed, the
simulator's looks at the cable, and the one runner (:func:`craft_ui.robot.runner.run_route`:
look, plan with ``build_plan_for_board``, execute every step through the supervisor, stop at
the first failed step, look or routed check); and the video writer that records it.

``craft-ui sim``, the bench's trials and ``craft-ui run --backend sim`` take the same
backend and looks from here (:func:`sim_run_setup`), so they run the same.

The looks (:func:`sim_looks`): ``look="image"``, the default, looks as a run on a real
board does (:func:`image_looks`, :mod:`craft_ui.robot.looks`): the initial cable is traced
in the overhead camera's image (arms drawn, and masked from their poses), the follower's
grasp for every U/Y-clip insertion is refined from a fresh image by the runner's refiner,
and a final connector's free end is traced in an image once the cable is at rest (the empty
arms moved aside first). ``look="truth"`` is a diagnostic: it reads the simulator's own
cable instead and never refines a grasp (perfect perception, not a run as on a robot), to
tell a perception failure from one of the plan or the motion.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Route
from craft_ui.errors import ParamError
from craft_ui.planner.params import PlannerParams
from craft_ui.robot.backend import BackendError
from craft_ui.robot.runner import Perception, RunResult, run_route
from craft_ui.robot.sim.backend import SimBackend
from craft_ui.robot.sim.config import SimConfig, SimError
from craft_ui.robot.sim.render import render_overhead
from craft_ui.robot.sim.scene import SimScene

if TYPE_CHECKING:
    from craft_ui.robot.looks import MaskedCapture, Tracer

log = logging.getLogger("craft_ui.sim")

VIDEO_FPS = 10

PARK_SPEED_M_S = 0.15
"""Speed of an empty arm's move aside before a look (the planner's free-move speed)."""

LookMode = Literal["image", "truth"]
LOOK_MODES: tuple[LookMode, ...] = ("image", "truth")
"""``image``: every look is a traced overhead image (the default, as on a real board);
``truth``: the simulator's own cable (a diagnostic: perfect perception)."""


def sim_looks(
    backend: SimBackend,
    board: Board,
    route: Route,
    look: LookMode = "image",
    tracer: Tracer | None = None,
) -> Perception:
    """The simulator's looks for a run of ``route`` (see the module docstring).

    Raises:
        ParamError: an unknown look mode.
    """
    if look not in LOOK_MODES:
        raise ParamError(f"unknown look {look!r}; use one of {', '.join(LOOK_MODES)}")
    if look == "truth":
        return Perception(cable=backend.settled_cable, initial=backend.cable_xyz)
    return image_looks(backend, board, route, tracer)


def image_looks(
    backend: SimBackend, board: Board, route: Route | None = None, tracer: Tracer | None = None
) -> Perception:
    """The simulator's image looks (see the module docstring); with no ``route``, none
    before the initial grasps (a plan made elsewhere, as the GUI's, from the view it was
    shown)."""
    eyes = _Eyes(board, backend, route, tracer)
    return Perception(
        capture=eyes.capture,
        cable=eyes.free_end,
        initial=eyes.initial_cable if route is not None else None,
        free_end_after_release=True,
    )


def sim_run_setup(
    board: Board,
    route_text: str | None = None,
    *,
    seed: int = 0,
    gripper: str = "craft",
    config: SimConfig | None = None,
    look: LookMode = "image",
    tracer: Tracer | None = None,
) -> tuple[SimBackend, Perception]:
    """The simulated backend (not connected) and its looks for one run.

    Raises:
        CraftError: a bad route, gripper or look mode.
    """
    route = board.route(route_text)
    backend = SimBackend(board, seed=seed, gripper=gripper, config=config)
    return backend, sim_looks(backend, board, route, look, tracer)


def simulate(
    board: Board,
    route_text: str | None = None,
    *,
    planner: str = "craft",
    params: PlannerParams | None = None,
    seed: int = 0,
    gripper: str = "craft",
    config: SimConfig | None = None,
    look: LookMode = "image",
    tracer: Tracer | None = None,
    frame_sink: Callable[[SimScene], None] | None = None,
    after: Callable[[SimBackend], None] | None = None,
) -> RunResult:
    """Run one route in simulation with the paper's protocol (stop at the first failure):
    :func:`sim_run_setup`, connect, :func:`~craft_ui.robot.runner.run_route`.

    Args:
        look: ``image`` (the default) or ``truth`` (a diagnostic), see the module docstring.
        tracer: the tracer of the image looks (annotate's :func:`trace_cable` if None).
        frame_sink: called with the scene every 1 / :data:`VIDEO_FPS` s of simulated time.
        after: called with the backend once the run has ended, before it is closed.

    Raises:
        CraftError: a bad route, planner parameter, look mode or board (what to fix is in
            the message).
    """
    backend, perception = sim_run_setup(
        board, route_text, seed=seed, gripper=gripper, config=config, look=look, tracer=tracer
    )
    try:
        try:
            backend.connect()
        except BackendError as err:
            raise SimError(str(err)) from None
        if frame_sink is not None:
            backend.add_observer(frame_sink, 1.0 / VIDEO_FPS)
        result = run_route(board, route_text, backend, perception, planner=planner, params=params)
        if after is not None:
            after(backend)
        return result
    finally:
        backend.close()


class _Eyes:
    """The image looks of one simulated run (:mod:`craft_ui.robot.looks` on the simulator's
    camera), the initial and free-end looks measured against the simulator's cable at that
    moment and logged."""

    def __init__(
        self, board: Board, backend: SimBackend, route: Route | None, tracer: Tracer | None
    ) -> None:
        from craft_ui.annotate import trace_cable
        from craft_ui.robot import looks

        self.board = board
        self.backend = backend
        self.route = route
        self.tracer = tracer or trace_cable
        self.capture: MaskedCapture = looks.sim_capture(backend, board)

    def _log(self, kind: str, item: int, off_cable_m: float, yaw_error_deg: float) -> None:
        log.debug(
            "look %s, item %d: %.1f mm off the true cable, yaw %.1f° off",
            kind,
            item,
            1000 * off_cable_m,
            yaw_error_deg,
        )

    def initial_cable(self) -> npt.NDArray[np.float64]:
        """The cable traced before the initial grasps (it must reach the lead's grasp)."""
        from craft_ui.annotate.trace import grasp_arcs_m, grasp_at
        from craft_ui.robot.looks import LookError, grasp_offset, look_at_cable

        assert self.route is not None, "an initial look needs the route"
        seen = look_at_cable(
            self.capture, self.board, tracer=self.tracer, reach_m=0.0, what="the initial grasps"
        )
        arcs = grasp_arcs_m(self.board, seen.cable_xy_m, self.route)
        if seen.trace.length_m < arcs[1]:
            raise LookError(
                f"perception lost: looking for the initial grasps, the trace of the cable ends "
                f"{seen.trace.length_m:.3f} m from F0, short of the lead's grasp at {arcs[1]:.3f} m"
            )
        truth = self.backend.cable_xyz()
        for kind, arc in zip(("initial follow", "initial lead"), arcs, strict=True):
            g = grasp_at(seen.cable_xy_m, arc, 0.006)
            if g is not None:
                self._log(kind, 0, *grasp_offset(truth, g.xy_board_m, g.cable_yaw_rad))
        return seen.cable_xy_m

    def clear_view(self) -> None:
        """Move the arms that hold nothing to where they were parked, beside the board, out
        of the camera's view (their joints as parked, so each elbow is too): a whole-cable look needs the cable from F0 to its end in view,
        and an empty arm left over the board hides more of it than a trace can bridge (the
        mask says where an arm is, not where the cable runs beneath it). An arm that holds
        the cable stays where it is."""
        from craft_ui.planner.plan import ARMS
        from craft_ui.robot.backend import GripperState
        from craft_ui.robot.sim.failures import StepFailed, Stopped
        from craft_ui.robot.sim.scene import park_position

        state = self.backend.state()
        for arm in ARMS:
            if state.arms[arm].gripper is not GripperState.OPEN:
                continue
            q_park = self.backend.scene.park_q_rad[arm]
            if float(np.max(np.abs(self.backend.motion.q_cmd[arm] - q_park))) < 1e-3:
                continue
            try:
                self.backend.motion.park(arm, park_position(self.board, arm), PARK_SPEED_M_S)
            except (StepFailed, Stopped, SimError) as err:
                # The look still happens; the mask covers wherever the arm stopped.
                log.debug("could not park the %s arm before a look: %s", arm, err)

    def free_end(self) -> npt.NDArray[np.float64]:
        """The whole cable traced once it has come to rest (the empty arms moved aside
        first), for the free end."""
        from craft_ui.robot.looks import end_offset, look_at_cable

        self.clear_view()
        # What a camera waits for before it looks (a fetched tail swings for a second).
        truth = self.backend.settled_cable()
        seen = look_at_cable(self.capture, self.board, tracer=self.tracer, what="the free end")
        last = len(self.route) - 1 if self.route is not None else -1
        self._log("free end", last, *end_offset(truth, seen.cable_xy_m))
        return seen.cable_xy_m


class VideoWriter:
    """Collects overhead frames and writes them as mp4 (needs ffmpeg), GIF, or a PNG folder."""

    def __init__(self, path: Path, width: int = 640, height: int = 480) -> None:
        self.path = path
        self.width = width
        self.height = height
        self.frames: list[np.ndarray] = []

    def __call__(self, sc: SimScene) -> None:
        rgb, _ = render_overhead(sc, self.width, self.height)
        self.frames.append(rgb)

    def write(self) -> Path:
        import imageio.v3 as iio

        if not self.frames:
            raise SimError("no frames were recorded")
        suffix = self.path.suffix.lower()
        if suffix == ".mp4":
            try:
                iio.imwrite(self.path, np.stack(self.frames), fps=VIDEO_FPS, codec="libx264")
                return self.path
            except Exception as err:  # no ffmpeg backend
                gif = self.path.with_suffix(".gif")
                log.warning("cannot write mp4 (%s); writing %s instead", err, gif)
                self.path = gif
                suffix = ".gif"
        if suffix == ".gif":
            iio.imwrite(self.path, np.stack(self.frames), duration=1000 / VIDEO_FPS, loop=0)
            return self.path
        self.path.mkdir(parents=True, exist_ok=True)
        for k, f in enumerate(self.frames):
            iio.imwrite(self.path / f"frame_{k:05d}.png", f)
        return self.path
