"""The Backend contract, run against every backend: the simulator and the real YuMi backend on a fake controller."""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from craft_ui.board import Board, load_board
from craft_ui.planner.plan import Pose, Step
from craft_ui.robot import yumi_kinematics as yk
from craft_ui.robot.backend import (
    Backend,
    BackendError,
    Describes,
    GripperState,
    Preflights,
    RobotState,
    SeesSettledCable,
    StepResult,
)

# A reachable target for the right arm over the default board, board frame.
TARGET_M = (0.20, 0.10, 0.10)
FAR_TARGET_M = (0.30, 0.22, 0.06)


@pytest.fixture(scope="module")
def board() -> Board:
    return load_board(None)


def _sim_factory(board: Board) -> Iterator[Backend]:
    try:
        from craft_ui.robot.sim import SimBackend  # type: ignore[attr-defined]
    except ImportError as err:
        pytest.skip(f"craft_ui.robot.sim does not provide SimBackend yet ({err})")
    yield SimBackend(board, seed=0)


def _real_factory(board: Board) -> Iterator[Backend]:
    from craft_ui.robot.real import FakeYuMiController

    with FakeYuMiController(initial_q_rad=yk.READY_RAD) as fake:
        backend = fake.backend(board, rws_timeout_s=0.3)
        yield backend
        backend.close()


FACTORIES: dict[str, Callable[[Board], Iterator[Backend]]] = {
    "sim": _sim_factory,
    "real": _real_factory,
}


OPTIONAL_FEATURES: dict[str, set[type]] = {
    # The simulator sees its cable settle (perfect perception); the real backend plans every
    # joint path before anything moves and names the controller it is connected to.
    "sim": {SeesSettledCable},
    "real": {Preflights, Describes},
}


@pytest.mark.parametrize("kind", sorted(FACTORIES))
def test_a_backend_offers_exactly_its_optional_features(kind: str, board: Board) -> None:
    gen = FACTORIES[kind](board)
    b = next(gen)
    try:
        assert isinstance(b, Backend)
        for feature in (SeesSettledCable, Preflights, Describes):
            assert isinstance(b, feature) == (feature in OPTIONAL_FEATURES[kind]), feature
    finally:
        b.close()
        with contextlib.suppress(StopIteration):
            next(gen)


@pytest.fixture(params=sorted(FACTORIES))
def backend(request: pytest.FixtureRequest, board: Board) -> Iterator[Backend]:
    gen = FACTORIES[request.param](board)
    b = next(gen)
    yield b
    b.close()
    with contextlib.suppress(StopIteration):
        next(gen)


def _move(index: int, xyz: tuple[float, float, float], speed_m_s: float = 0.1) -> Step:
    return Step(index, "right", "lead", "unimanual", 1, 1, "G1", "move", Pose(*xyz, 0.0), speed_m_s)


def _assert_state_shape(st: RobotState, board: Board) -> None:
    assert isinstance(st, RobotState)
    assert set(st.arms) == {"left", "right"}
    assert math.isfinite(st.time_s) and st.time_s >= 0
    for arm in st.arms.values():
        assert len(arm.joints_rad) == 7 and all(math.isfinite(q) for q in arm.joints_rad)
        assert all(math.isfinite(v) for v in (*arm.tcp.xyz, arm.tcp.yaw_rad))
        assert isinstance(arm.gripper, GripperState)
    if st.cable_xyz_m is not None:
        assert (
            st.cable_xyz_m.ndim == 2 and st.cable_xyz_m.shape[1] == 3 and len(st.cable_xyz_m) >= 2
        )
        # Board frame, F0 first: the cable starts at the connector.
        assert np.linalg.norm(st.cable_xyz_m[0, :2] - board.xy_of(0)) < 0.05


def test_is_a_backend(backend: Backend) -> None:
    assert isinstance(backend, Backend)
    assert isinstance(backend.name, str) and backend.name


def test_connect_and_close_are_idempotent(backend: Backend) -> None:
    backend.connect()
    backend.connect()
    backend.close()
    backend.close()


def test_context_manager_connects_and_closes(backend: Backend, board: Board) -> None:
    with backend as b:
        assert b is backend
        _assert_state_shape(b.state(), board)
    with pytest.raises(BackendError):
        backend.execute(_move(0, TARGET_M))


def test_execute_a_short_move_reaches_the_target_in_the_board_frame(
    backend: Backend, board: Board
) -> None:
    with backend:
        t0 = backend.state().time_s
        r = backend.execute(_move(0, TARGET_M))
        assert isinstance(r, StepResult)
        assert r.ok and not r.stopped and r.failure is None, r.failure
        assert r.step_index == 0 and r.duration_s > 0
        st = backend.state()
        _assert_state_shape(st, board)
        assert not st.moving
        assert st.time_s >= t0
        np.testing.assert_allclose(st.arms["right"].tcp.xyz, TARGET_M, atol=0.005)


def test_stop_from_another_thread_mid_step_stops_it_and_refuses_later_steps(
    backend: Backend,
) -> None:
    with backend:
        results: list[StepResult] = []
        worker = threading.Thread(
            target=lambda: results.append(backend.execute(_move(0, FAR_TARGET_M, speed_m_s=0.02)))
        )
        worker.start()
        deadline = time.monotonic() + 20.0
        while not backend.state().moving and time.monotonic() < deadline and worker.is_alive():
            time.sleep(0.002)
        assert worker.is_alive(), "the step ended before it could be stopped"
        time.sleep(0.05)
        backend.stop()
        worker.join(timeout=5.0)
        assert not worker.is_alive(), "execute did not return after stop()"
        assert results[0].stopped and not results[0].ok
        assert not backend.state().moving
        with pytest.raises(BackendError):
            backend.execute(_move(1, TARGET_M))
        backend.stop()  # again: harmless


def test_stop_while_idle_is_harmless(backend: Backend) -> None:
    backend.stop()
    with backend:
        backend.stop()
        with pytest.raises(BackendError):
            backend.execute(_move(0, TARGET_M))
        backend.connect()
        assert backend.execute(_move(0, TARGET_M)).ok
