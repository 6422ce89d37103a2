"""The backends the panel offers, and what a connected backend's runs can see: the
simulator's overhead render, or the real robot's overhead camera, as the one runner's
:class:`Perception`."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Literal

from craft_ui.board import Board
from craft_ui.robot.backend import Backend, HasCamera, SeesSettledCable
from craft_ui.robot.runner import Perception, camera_perception, sim_perception

if TYPE_CHECKING:
    from craft_ui.robot.real.camera import OverheadView

BackendKind = Literal["sim", "real", "none"]
BACKEND_KINDS: tuple[BackendKind, ...] = ("sim", "real", "none")
BackendFactory = Callable[[Board, str], Backend]
"""Builds a backend for a board; the string is the controller address (real backend)."""


def _make_sim(board: Board, _address: str) -> Backend:
    from craft_ui.robot.sim import SimBackend

    return SimBackend(board, seed=0, realtime=True)


def real_factory(camera: str | None = None) -> BackendFactory:
    """The real YuMi, with the overhead camera ``camera`` (``craft-ui serve --camera``: a
    device index or URL, or a folder of images) opened afresh on each connect, or none."""

    def make(board: Board, address: str) -> Backend:
        from craft_ui.robot.real import YuMiBackend, YuMiConfig
        from craft_ui.robot.real.camera import open_overhead_view

        view = None if camera is None else open_overhead_view(board, camera)
        return YuMiBackend(board, YuMiConfig.from_address(address), view=view)

    return make


DEFAULT_FACTORIES: Mapping[str, BackendFactory] = {"sim": _make_sim, "real": real_factory()}
"""The backends the panel offers; each imports its package only when chosen."""


PerceptionFactory = Callable[[str, Backend], Perception]
"""What the runs on a connected backend (kind, backend) can see."""


def backend_perception(kind: str, backend: Backend) -> Perception:
    """The simulator looks at its own render (the arms drawn and masked from their poses,
    as over a real board), the free end traced there once the cable is at rest; a real
    robot through its overhead camera where it has one; otherwise the run is blind and its
    grasps stay as planned. The same choice ``craft-ui run`` makes."""
    if kind == "sim" and isinstance(backend, SeesSettledCable):
        return sim_perception(backend)
    if isinstance(backend, HasCamera) and backend.view is not None:
        return camera_perception(backend.view)
    return Perception()


def live_camera(view: OverheadView) -> bool:
    """Whether an image may be taken for display: a live camera gives a new frame each
    time, while a folder of images gives each of its images once, to the run's looks."""
    from craft_ui.robot.real.camera import LiveImageSource

    return isinstance(view.source, LiveImageSource)
