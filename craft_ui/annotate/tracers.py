"""Which tracer reads the overhead image: the classical grayscale threshold or the learned
segmentation network, behind one interface.

Both find the cable's pixels and hand them to the same skeleton-graph walk
(:func:`~craft_ui.annotate.trace.trace_cable`), so they give the same
:class:`~craft_ui.annotate.trace.TraceResult` and status (complete / lost / ambiguous)
and raise the same errors. ``auto`` picks the learned tracer where torch (the ``learned``
extra) is installed, else the classical one; torch is imported only when the learned
tracer is made.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Literal, Protocol, get_args, runtime_checkable

import numpy as np
import numpy.typing as npt

from craft_ui.annotate.errors import PerceptionError
from craft_ui.annotate.segment import Segmenter, cable_mask
from craft_ui.annotate.trace import TraceOptions, TraceResult, trace_cable
from craft_ui.board import Board, Camera, Route

TracerName = Literal["classical", "learned", "auto"]
TRACER_NAMES: tuple[str, ...] = get_args(TracerName)


@runtime_checkable
class Tracer(Protocol):
    """Traces the cable from F0 in an overhead image (see :func:`trace_cable` for the
    arguments, result and errors)."""

    @property
    def name(self) -> str:
        """ "classical" or "learned"."""
        ...

    def trace(
        self,
        image: npt.NDArray[np.uint8],
        board: Board,
        camera: Camera | None = None,
        *,
        route: Route | None = None,
        options: TraceOptions | None = None,
        hidden: npt.NDArray[np.bool_] | None = None,
    ) -> TraceResult: ...


class SegmentingTracer:
    """The skeleton-graph tracer on the mask of a given segmenter."""

    def __init__(self, name: str, segmenter: Segmenter) -> None:
        self._name = name
        self.segmenter = segmenter

    @property
    def name(self) -> str:
        return self._name

    def trace(
        self,
        image: npt.NDArray[np.uint8],
        board: Board,
        camera: Camera | None = None,
        *,
        route: Route | None = None,
        options: TraceOptions | None = None,
        hidden: npt.NDArray[np.bool_] | None = None,
    ) -> TraceResult:
        return trace_cable(
            image,
            board,
            camera,
            route=route,
            options=options,
            segmenter=self.segmenter,
            hidden=hidden,
        )


def learned_available() -> bool:
    """Whether torch (the ``learned`` extra) is installed; nothing is imported."""
    return importlib.util.find_spec("torch") is not None


_LEARNED: dict[str, SegmentingTracer] = {}


def make_tracer(name: str = "auto", *, weights: str | Path | None = None) -> Tracer:
    """The tracer called ``name``: "classical", "learned" or "auto" (learned where torch
    is installed). The learned network is loaded once per weights file and shared.

    Raises:
        PerceptionError: an unknown name, or "learned" without torch, or unreadable weights.
    """
    if name not in TRACER_NAMES:
        raise PerceptionError(f"unknown tracer {name!r}; use one of {', '.join(TRACER_NAMES)}")
    if name == "classical" or (name == "auto" and not learned_available()):
        return SegmentingTracer("classical", cable_mask)
    if not learned_available():
        raise PerceptionError(
            "the learned tracer needs torch; install the extra (pip install 'craft_ui[learned]') "
            "or use --tracer classical"
        )
    key = str(weights) if weights is not None else ""
    if key not in _LEARNED:
        from craft_ui.annotate.learned.segmenter import LearnedSegmenter

        _LEARNED[key] = SegmentingTracer("learned", LearnedSegmenter(weights))
    return _LEARNED[key]
