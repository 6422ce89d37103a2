"""The GUI's services trace photos with the tracer the operator chose (``serve --tracer``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from craft_ui.annotate import PerceptionError, make_tracer, render_overhead
from craft_ui.app import services
from craft_ui.app.state import Photo
from craft_ui.board import Board


def test_the_chosen_tracer_traces_the_photo(board: Board, monkeypatch: pytest.MonkeyPatch) -> None:
    r = render_overhead(board)
    board = board.with_(camera=r.truth.camera)
    photo = Photo(path=Path("overhead.png"), rgb=r.image_rgb, mtime_ns=0)
    asked: list[str] = []

    class Recording:
        """The classical tracer, remembering that it was the one asked."""

        name = "recording"

        def trace(self, image: Any, board: Board, camera: Any = None, **kw: Any) -> Any:
            asked.append("trace")
            return make_tracer("classical").trace(image, board, camera, **kw)

    def make(name: str) -> Any:
        asked.append(name)
        return Recording()

    monkeypatch.setattr(services, "make_tracer", make)
    trace_photo = services.default_services(tracer="learned").trace
    assert trace_photo is not None
    trace = trace_photo(board, photo, board.route(None))
    assert asked == ["learned", "trace"]
    assert trace is not None and trace.status == "complete" and trace.grasp_follow is not None


def test_an_unknown_tracer_is_one_line_naming_the_choices() -> None:
    with pytest.raises(PerceptionError, match="unknown tracer 'bogus'; use one of"):
        services.default_services(tracer="bogus")
