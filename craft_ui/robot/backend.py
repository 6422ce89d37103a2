"""The one interface the supervisor and the app use to drive a robot, simulated or real.

Backends (``craft_ui.robot.sim``, ``craft_ui.robot.real``) implement :class:`Backend`; one
contract test suite (``tests/robot/test_backend_contract.py``) runs against each.
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Sequence
from types import TracebackType
from typing import TYPE_CHECKING, Protocol, Self, runtime_checkable

import numpy as np
import numpy.typing as npt

from craft_ui.planner.plan import Arm, Pose, Step

if TYPE_CHECKING:
    from craft_ui.robot.real.camera import OverheadView


class GripperState(enum.StrEnum):
    """What a gripper's jaws are doing."""

    OPEN = "open"
    CAGE = "cage"
    """Closed loosely: the cable is held inside but slides through."""
    GRIP = "grip"
    """Closed on the cable: it does not slide."""


@dataclasses.dataclass(frozen=True)
class ArmState:
    """One arm's measured state.

    Attributes:
        joints_rad: the 7 joint angles in ABB's physical order (1, 2, 7, 3, 4, 5, 6).
        tcp: TCP pose in the board frame.
        gripper: jaw state.
    """

    joints_rad: tuple[float, ...]
    tcp: Pose
    gripper: GripperState


@dataclasses.dataclass(frozen=True)
class RobotState:
    """A snapshot of the robot (and, in simulation, the cable).

    Attributes:
        time_s: robot time since connect (simulated time in sim), seconds.
        arms: state per arm.
        moving: whether a step is executing.
        cable_xyz_m: the cable centreline in the board frame, shape (N, 3), F0 first;
            None where the backend cannot see the cable (real robot without perception).
    """

    time_s: float
    arms: dict[Arm, ArmState]
    moving: bool
    cable_xyz_m: npt.NDArray[np.float64] | None = None


@dataclasses.dataclass(frozen=True)
class StepResult:
    """The outcome of :meth:`Backend.execute`.

    Attributes:
        step_index: the step's index.
        ok: it ran to the end.
        stopped: :meth:`Backend.stop` interrupted it.
        failure: one line saying what went wrong, or None.
        duration_s: robot time the step took.
        routed: for a step with ``completes_item``, the routed check of that item (None if
            the backend cannot check, or the step completes no item).
    """

    step_index: int
    ok: bool
    stopped: bool = False
    failure: str | None = None
    duration_s: float = 0.0
    routed: bool | None = None


class BackendError(Exception):
    """A backend cannot do what was asked (not connected, controller gone, motors off…).

    Its message is one line for the operator.
    """


@runtime_checkable
class Backend(Protocol):
    """A dual-arm robot that executes plan steps.

    Lifecycle: ``connect()`` / ``close()``, or use it as a context manager. ``execute``
    blocks until the step is done, failed or stopped. ``stop()`` may be called from any
    thread at any time: it halts motion at once, makes a running ``execute`` return with
    ``stopped=True``, and every later ``execute`` is refused until ``connect()`` again.
    """

    name: str
    """Short name shown to the operator ("sim", "real")."""

    def connect(self) -> None: ...

    def close(self) -> None: ...

    def execute(self, step: Step) -> StepResult: ...

    def stop(self) -> None: ...

    def state(self) -> RobotState: ...

    def __enter__(self) -> Backend: ...

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None: ...


@runtime_checkable
class SeesSettledCable(Protocol):
    """A backend that can wait for its cable to come to rest and read it (the simulator)."""

    def settled_cable(self) -> npt.NDArray[np.float64]:
        """The cable centreline once at rest, board frame, shape (N, 3), F0 first."""
        ...


@runtime_checkable
class Preflights(Protocol):
    """A backend that can plan every step's joint path before anything moves."""

    def preflight(self, steps: Sequence[Step]) -> str | None:
        """None where every step is reachable, else one line naming the first that is not."""
        ...


class CheckDetail(Protocol):
    """A routed check's verdict in one line."""

    @property
    def detail(self) -> str: ...


@runtime_checkable
class ExplainsChecks(Protocol):
    """A backend that says why its last routed check came out as it did (the simulator)."""

    @property
    def last_check(self) -> CheckDetail | None: ...


@runtime_checkable
class HasCamera(Protocol):
    """A backend with an overhead camera of its own (a real robot set up with one)."""

    @property
    def view(self) -> OverheadView | None:
        """The camera's view of the board, or None where none is set up."""
        ...


@runtime_checkable
class Describes(Protocol):
    """A backend that can say in one line where it is connected."""

    def describe(self) -> str: ...


class ConnectOnEnter:
    """``with backend:`` connects on entry and closes on exit, for classes that define
    ``connect()`` and ``close()`` (every backend; shared so they cannot drift apart)."""

    def connect(self) -> None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        self.connect()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
