"""The simulated run of one route with the paper's protocol: build the scene (seed), read the
settled cable as the initial cable (perfect perception), plan with ``build_plan_for_board``,
execute every step, stop at the first failed step or routed check; and the video writer that
records it.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from craft_ui.board import Board
from craft_ui.errors import CraftError
from craft_ui.planner.params import PlannerParams
from craft_ui.planner.plan import Plan
from craft_ui.robot.backend import BackendError
from craft_ui.robot.failure import FailureCategory, FailureFacts, FailureStage, classify_failure
from craft_ui.robot.sim.backend import SimBackend
from craft_ui.robot.sim.config import SimConfig, SimError
from craft_ui.robot.sim.render import render_overhead
from craft_ui.robot.sim.scene import SimScene

log = logging.getLogger("craft_ui.sim")

VIDEO_FPS = 10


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
) -> SimRun:
    """Run one route in simulation with the paper's protocol (stop at the first failure).

    Raises:
        CraftError: a bad route, planner parameter or board (what to fix is in the message).
    """
    from craft_ui.planner import build_plan_for_board, free_end_step, replan_free_end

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
    cable = backend.cable_xyz()
    plan: Plan = build_plan_for_board(
        board, route, params=params or PlannerParams(), planner=planner, initial_cable=cable[:, :2]
    )
    routed = [False] * n_items
    failure: FailureFacts | None = None
    first_failed: int | None = None
    sc = backend.scene
    t_start = sc.time_s
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    executed = 0
    steps = list(plan.steps)
    # The route's motions drag the tail about: a final connector's steps are planned again
    # from the simulated cable as it lies, once at rest, when the route reaches them and
    # after each fetch of the free end (what an overhead trace would give).
    revised = plan
    i = 0
    while i < len(steps):  # the steps from a look on may be replaced, more or fewer
        if i == free_end_step(revised):
            try:
                seen = replan_free_end(board, revised, backend.settled_cable()[:, :2])
            except CraftError as err:
                failure = FailureFacts(
                    FailureStage.PLAN,
                    f"item {n_items}: planning the free end from the cable as it lies: {err}",
                )
                break
            if seen is not None:
                steps[i:] = seen.steps[i:]
                revised = seen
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
    )
    if backend_out is None:
        backend.close()
    return result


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
