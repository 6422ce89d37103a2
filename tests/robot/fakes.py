"""A scripted in-memory Backend for supervisor tests, and small plan builders."""

from __future__ import annotations

import math
import threading
import time

from craft_ui.board import Board
from craft_ui.planner import difficulty
from craft_ui.planner.plan import ARMS, Arm, Plan, Pose, Step
from craft_ui.robot.backend import (
    ArmState,
    BackendError,
    ConnectOnEnter,
    GripperState,
    RobotState,
    StepResult,
)


class RecordingBackend(ConnectOnEnter):
    """Executes a step by waiting ``step_s`` (interruptible by :meth:`stop`) and records every call.

    ``accepted`` lists ``(time.monotonic(), step.index)`` of each execute that was not refused;
    ``routed`` maps a step index to the routed check it reports.
    """

    name = "recording"

    def __init__(self, *, step_s: float = 0.002, routed: dict[int, bool] | None = None) -> None:
        self.step_s = step_s
        self.routed = routed or {}
        self.fail_at: dict[int, str] = {}
        self.accepted: list[tuple[float, int]] = []
        self.refused: list[int] = []
        self.stop_calls: list[float] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._connected = False
        self._moving = False

    def connect(self) -> None:
        self._connected = True
        self._stop.clear()

    def close(self) -> None:
        self._connected = False

    def stop(self) -> None:
        with self._lock:
            self._stop.set()
            self.stop_calls.append(time.monotonic())

    def execute(self, step: Step) -> StepResult:
        with self._lock:
            if not self._connected or self._stop.is_set():
                self.refused.append(step.index)
                raise BackendError("refused: stopped or not connected")
            self.accepted.append((time.monotonic(), step.index))
        self._moving = True
        try:
            if self._stop.wait(self.step_s):
                return StepResult(step.index, ok=False, stopped=True, duration_s=self.step_s)
        finally:
            self._moving = False
        if step.index in self.fail_at:
            return StepResult(step.index, ok=False, failure=self.fail_at[step.index])
        routed = self.routed.get(step.index, True) if step.completes_item else None
        return StepResult(step.index, ok=True, duration_s=self.step_s, routed=routed)

    def state(self) -> RobotState:
        arms: dict[Arm, ArmState] = {
            arm: ArmState((0.0,) * 7, Pose(0.0, 0.0, 0.1), GripperState.OPEN) for arm in ARMS
        }
        return RobotState(time_s=0.0, arms=arms, moving=self._moving)


def make_plan(
    board: Board,
    *,
    n_items: int = 3,
    steps_per_item: int = 3,
    route: str | None = None,
    bimanual_items: frozenset[int] = frozenset(),
) -> Plan:
    """A plan of ``n_items`` items of ``steps_per_item`` small moves each, over the board's
    middle; in ``bimanual_items`` the last move is the other arm's, the follower's grasp
    (phase ``Gt3``)."""
    r = board.route(route)
    steps: list[Step] = []
    for item in range(1, n_items + 1):
        for k in range(steps_per_item):
            i = len(steps)
            arm: Arm = "right" if item % 2 else "left"
            bimanual = item in bimanual_items
            follows = bimanual and k == steps_per_item - 1
            steps.append(
                Step(
                    index=i,
                    arm=("left" if arm == "right" else "right") if follows else arm,
                    role="follow" if follows else "lead",
                    primitive="bimanual" if bimanual else "unimanual",
                    fixture=item,
                    item=item,
                    phase="Gt3" if follows else f"G{k + 1}",
                    action="move",
                    pose=Pose(0.15 + 0.01 * k, 0.2 + 0.01 * item, 0.05, math.radians(10 * k)),
                    speed_m_s=0.1,
                    completes_item=k == steps_per_item - 1,
                )
            )
    return Plan(str(r), "craft", tuple(steps), difficulty(board, r))
