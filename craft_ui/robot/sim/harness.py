"""The simulated run of one route with the paper's protocol: build the scene (seed), look at
the cable, plan with ``build_plan_for_board``, execute every step, stop at the first failed
step or routed check; and the video writer that records it.

The run looks as one on a real board does (``look="image"``, :mod:`craft_ui.robot.looks`):
the initial cable is traced in the overhead camera's image (arms drawn, and masked from
their poses), the follower's grasp for every U/Y-clip insertion is refined from a fresh
image by the GUI supervisor's refiner, and a final connector's free end is traced in an
image once the cable is at rest. ``look="truth"`` reads the simulator's own cable instead
and never refines a grasp (perfect perception, not a run as on a robot). It stays the
default while image looks lose two static boards (tier4_long's tail lies off the plate,
where the tracer does not look; tier4_spiral drops the cable after a 3.4° different cage).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Route
from craft_ui.errors import CraftError, ParamError
from craft_ui.planner.params import PlannerParams
from craft_ui.planner.plan import Plan, Step
from craft_ui.robot.backend import BackendError
from craft_ui.robot.failure import FailureCategory, FailureFacts, FailureStage, classify_failure
from craft_ui.robot.sim.backend import SimBackend
from craft_ui.robot.sim.config import SimConfig, SimError
from craft_ui.robot.sim.render import render_overhead
from craft_ui.robot.sim.scene import SimScene

if TYPE_CHECKING:
    from craft_ui.robot.looks import GraspOffset, Tracer

log = logging.getLogger("craft_ui.sim")

VIDEO_FPS = 10

PARK_SPEED_M_S = 0.15
"""Speed of an empty arm's move aside before a look (the planner's free-move speed)."""

LookMode = Literal["image", "truth"]
LOOK_MODES: tuple[LookMode, ...] = ("image", "truth")
"""``image``: every look is a traced overhead image (the default, as on a real board);
``truth``: the simulator's own cable (a diagnostic: perfect perception)."""


class LookRecord(NamedTuple):
    """One look of a run against the simulator's cable at that moment.

    Attributes:
        kind: ``initial follow`` / ``initial lead`` (the trace at the initial grasps' arc
            lengths), ``follower`` (a clip insertion's refined grasp), ``follower hidden``
            (the robot hid P̃_l: the planned grasp kept), ``free end``.
        item: the route item it was taken for (0 for the initial look).
        offset: the image's grasp (or free end) against the true cable.
        planned: for ``follower``, the planned grasp against the true cable; else None.
    """

    kind: str
    item: int
    offset: GraspOffset
    planned: GraspOffset | None = None


@dataclasses.dataclass(frozen=True)
class SimRun:
    """The outcome of one simulated routing run (the ``craft-ui sim --json`` object).

    Attributes:
        routed: per route item after F0, whether its routed check passed (items not reached
            are False).
        completion_ratio: routed items up to the first failure, over the items after F0.
        execution_time_s: simulated robot time from the first motion to the last step.
        wall_time_s: wall-clock time of the execution (scene building and planning excluded).
        failure: why the run stopped early, or None.
        failure_category: the kind of that failure (:mod:`craft_ui.robot.failure`), or None.
        steps_executed: steps run (including a failed one).
        sim_time_s: simulated time stepped (for the real-time factor).
        physics_steps: MuJoCo steps taken during execution.
        cpu_time_s: CPU time of this process during the execution (on a shared machine the
            wall time also counts waiting for a core).
        looks: the run's looks against the true cable (empty with ``look="truth"``).
    """

    routed: tuple[bool, ...]
    completion_ratio: float
    execution_time_s: float
    wall_time_s: float
    failure: str | None
    failure_category: FailureCategory | None = None
    steps_executed: int = 0
    sim_time_s: float = 0.0
    physics_steps: int = 0
    cpu_time_s: float = 0.0
    looks: tuple[LookRecord, ...] = ()

    def to_json(self) -> dict[str, Any]:
        return {
            "routed": list(self.routed),
            "completion_ratio": self.completion_ratio,
            "execution_time_s": self.execution_time_s,
            "wall_time_s": self.wall_time_s,
            "failure": self.failure,
            "failure_category": self.failure_category,
        }


def simulate_route(
    board: Board,
    route_text: str | None = None,
    *,
    planner: str = "craft",
    params: PlannerParams | None = None,
    seed: int = 0,
    gripper: str = "craft",
    config: SimConfig | None = None,
    frame_sink: Callable[[SimScene], None] | None = None,
    backend_out: list[SimBackend] | None = None,
    look: LookMode = "truth",
    tracer: Tracer | None = None,
) -> SimRun:
    """Run one route in simulation with the paper's protocol (stop at the first failure).

    Args:
        look: ``image`` (every look a traced overhead image) or ``truth`` (the simulator's
            cable; a diagnostic), see the module docstring.
        tracer: the tracer of the image looks (annotate's :func:`trace_cable` if None).

    Raises:
        CraftError: a bad route, planner parameter, look mode or board (what to fix is in
            the message).
    """
    from craft_ui.planner import build_plan_for_board, free_end_step, replan_free_end
    from craft_ui.robot.supervisor import follower_grasp_phase, is_follower_grasp

    if look not in LOOK_MODES:
        raise ParamError(f"unknown look {look!r}; use one of {', '.join(LOOK_MODES)}")
    route = board.route(route_text)
    n_items = len(route) - 1
    backend = SimBackend(board, seed=seed, gripper=gripper, config=config)
    try:
        backend.connect()
    except BackendError as err:
        raise SimError(str(err)) from None
    if backend_out is not None:
        backend_out.append(backend)
    if frame_sink is not None:
        backend.add_observer(frame_sink, 1.0 / VIDEO_FPS)
    eyes = _Eyes(board, backend, route, tracer) if look == "image" else None
    sc = backend.scene
    t_start = sc.time_s
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    routed = [False] * n_items
    failure: FailureFacts | None = None
    first_failed: int | None = None
    executed = 0
    try:
        cable = backend.cable_xyz()[:, :2] if eyes is None else eyes.initial_cable()
    except CraftError as err:  # the look's LookError: perception lost
        cable, failure = None, FailureFacts(FailureStage.LOOK, f"item 1: {err}")
    if cable is not None:
        plan_wall0, plan_cpu0 = time.perf_counter(), time.process_time()
        plan: Plan = build_plan_for_board(
            board, route, params=params or PlannerParams(), planner=planner, initial_cable=cable
        )
        # Planning is not execution (the looks are: a real run spends that time too).
        wall0 += time.perf_counter() - plan_wall0
        cpu0 += time.process_time() - plan_cpu0
        steps = list(plan.steps)
        # The route's motions drag the tail about: a final connector's steps are planned
        # again from the cable as it lies, once at rest, when the route reaches them and
        # after each fetch of the free end.
        revised = plan
        refined_items: set[int] = set()
        i = 0
        while i < len(steps):  # the steps from a look on may be replaced, more or fewer
            if i == free_end_step(revised):
                released = None
                if eyes is not None and steps[i].action == "release":
                    # The look is wanted before the leader lets go of the cable at the last
                    # fixture, whose arm then lies over the cable it has just routed: the
                    # camera looks once it has let go and moved aside (the release is the
                    # same step in every plan of the free end, so it runs as planned).
                    released = steps[i]
                    res = backend.execute(released)
                    executed += 1
                    if not res.ok:
                        failure = FailureFacts(
                            FailureStage.STEP, res.failure or "the step failed", stopped=res.stopped
                        )
                        break
                try:
                    seen_cable = backend.settled_cable()[:, :2] if eyes is None else eyes.free_end()
                    seen = replan_free_end(board, revised, seen_cable)
                except CraftError as err:
                    failure = FailureFacts(
                        FailureStage.LOOK if _is_look_error(err) else FailureStage.PLAN,
                        f"item {n_items}: planning the free end from the cable as it lies: {err}",
                    )
                    break
                if seen is not None:
                    steps[i:] = seen.steps[i:]
                    revised = seen
                if released is not None and steps[i] == released:
                    i += 1
                    if i >= len(steps):
                        break
            step = steps[i]
            if eyes is not None and is_follower_grasp(step) and step.item not in refined_items:
                # The paper's IV-B.2 (c): the follower's grasp from a fresh image, taken
                # after the leader has laid the cable over the clip.
                refined_items.add(step.item)
                positions = follower_grasp_phase(steps, i)
                try:
                    grasp = eyes.follower_grasp([steps[k] for k in positions])
                except CraftError as err:
                    failure = FailureFacts(FailureStage.LOOK, f"item {step.item}: {err}")
                    break
                for k, s in zip(positions, grasp, strict=True):
                    steps[k] = s
                step = steps[i]
            i += 1
            res = backend.execute(step)
            executed += 1
            if not res.ok:
                failure = FailureFacts(
                    FailureStage.STEP, res.failure or "the step failed", stopped=res.stopped
                )
                break
            if res.routed is not None and 1 <= step.item <= n_items:
                routed[step.item - 1] = res.routed
                if not res.routed:
                    check = backend.last_check
                    fid = step.fixture
                    why = check.detail if check else "not routed"
                    failure = FailureFacts(
                        FailureStage.CHECK, f"item {step.item} (fixture {fid}) not routed: {why}"
                    )
                    first_failed = step.item
                    break
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    sim_t = sc.time_s - t_start
    done = 0
    for k, ok in enumerate(routed):
        if not ok or (first_failed is not None and k + 1 >= first_failed):
            break
        done += 1
    ratio = done / n_items if n_items else 1.0
    # Items after the first failure count as not routed (the paper's protocol).
    routed_out = tuple(ok and k < done for k, ok in enumerate(routed))
    result = SimRun(
        routed=routed_out,
        completion_ratio=ratio,
        execution_time_s=sim_t,
        wall_time_s=wall,
        failure=failure.reason if failure else None,
        failure_category=classify_failure(failure) if failure else None,
        steps_executed=executed,
        sim_time_s=sim_t,
        physics_steps=round(sim_t / backend.config.timestep_s),
        cpu_time_s=cpu,
        looks=tuple(eyes.records) if eyes is not None else (),
    )
    if backend_out is None:
        backend.close()
    return result


def _is_look_error(err: CraftError) -> bool:
    from craft_ui.robot.looks import LookError

    return isinstance(err, LookError)


class _Eyes:
    """The image looks of one simulated run (:mod:`craft_ui.robot.looks` on the simulator's
    camera), each measured against the simulator's cable at that moment and logged."""

    def __init__(
        self, board: Board, backend: SimBackend, route: Route, tracer: Tracer | None
    ) -> None:
        from craft_ui.annotate import trace_cable
        from craft_ui.robot import looks
        from craft_ui.robot.runner import overhead_grasp_refiner

        self.board = board
        self.backend = backend
        self.route = route
        self.tracer = tracer or trace_cable
        self.capture = looks.sim_capture(backend, board)
        self.refine = overhead_grasp_refiner(board, self.capture)
        self.records: list[LookRecord] = []

    def _record(self, rec: LookRecord) -> None:
        self.records.append(rec)
        planned = (
            f" (planned {1000 * rec.planned.off_cable_m:.1f} mm, {rec.planned.yaw_error_deg:.1f}°)"
            if rec.planned is not None
            else ""
        )
        log.debug(
            "look %s, item %d: %.1f mm off the true cable, yaw %.1f° off%s",
            rec.kind,
            rec.item,
            1000 * rec.offset.off_cable_m,
            rec.offset.yaw_error_deg,
            planned,
        )

    def initial_cable(self) -> npt.NDArray[np.float64]:
        """The cable traced before the initial grasps (it must reach the lead's grasp)."""
        from craft_ui.annotate.trace import grasp_arcs_m, grasp_at
        from craft_ui.robot.looks import LookError, grasp_offset, look_at_cable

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
                self._record(
                    LookRecord(kind, 0, grasp_offset(truth, g.xy_board_m, g.cable_yaw_rad))
                )
        return seen.cable_xy_m

    def follower_grasp(self, steps: list[Step]) -> list[Step]:
        """The follower's grasp phase with its poses from a fresh image."""
        from craft_ui.annotate import GraspError
        from craft_ui.robot.looks import LookError, grasp_offset

        q = steps[0].pose
        try:
            refined = list(self.refine(steps))
        except GraspError as err:
            if not self.capture.hides((q.x_m, q.y_m)):
                raise LookError(
                    f"perception lost: looking for the follower's grasp: {err}"
                ) from None
            # The robot (the leader's own forearm, over the cable it has just pulled) hides
            # P̃_l: nothing says the cable is elsewhere, so the planned grasp stands, as the
            # GUI's supervisor keeps it when its refiner fails.
            log.debug(
                "item %d: P̃_l hidden by the robot, planned grasp kept (%s)", steps[0].item, err
            )
            truth = self.backend.cable_xyz()
            off = grasp_offset(truth, (q.x_m, q.y_m), q.yaw_rad)
            self._record(LookRecord("follower hidden", steps[0].item, off, off))
            return steps
        truth = self.backend.cable_xyz()
        p = refined[0].pose
        self._record(
            LookRecord(
                "follower",
                steps[0].item,
                grasp_offset(truth, (p.x_m, p.y_m), p.yaw_rad),
                grasp_offset(truth, (q.x_m, q.y_m), q.yaw_rad),
            )
        )
        return refined

    def clear_view(self) -> None:
        """Move the arms that hold nothing to where they were parked, beside the board, out
        of the camera's view: a whole-cable look needs the cable from F0 to its end in view,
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
            park = park_position(self.board, arm)
            tcp = state.arms[arm].tcp
            if math.dist(tcp.xyz, park) < 0.02:
                continue
            try:
                self.backend.motion.move(arm, park, 0.0, PARK_SPEED_M_S, follow=False)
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
        self._record(
            LookRecord("free end", len(self.route) - 1, end_offset(truth, seen.cable_xy_m))
        )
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
