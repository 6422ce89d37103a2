"""Every simulated run looks at the cable through the overhead camera unless told
otherwise: ``craft-ui sim``, ``craft-ui run --backend sim``, the bench and the GUI's
simulated backend and rehearsal take the image looks; the simulator's own cable is read
only with ``--look truth`` (a diagnostic)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from craft_ui.annotate import TraceError, TraceResult
from craft_ui.bench.sweep import trial_specs
from craft_ui.bench.trial import TrialSpec
from craft_ui.board import Board, Camera, load_board
from craft_ui.cli import bench_options, build_parser, main
from craft_ui.errors import CraftError


@pytest.fixture(scope="module")
def board() -> Board:
    return load_board("tier1_clip")


def test_sim_and_run_look_at_images_unless_told_truth(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from craft_ui.robot.sim import cli as sim_cli
    from craft_ui.robot.sim import harness

    got: dict[str, Any] = {}

    def fake(board: Board, route: str | None, **kwargs: Any) -> Any:
        got.update(kwargs)
        raise CraftError("stop before simulating")

    monkeypatch.setattr(sim_cli, "simulate", fake)
    monkeypatch.setattr(harness, "sim_run_setup", fake)
    for argv, want in (
        (["sim", "tier1_clip"], "image"),
        (["sim", "tier1_clip", "--look", "truth"], "truth"),
        (["run", "tier1_clip", "--backend", "sim"], "image"),
        (["run", "tier1_clip", "--backend", "sim", "--look", "truth"], "truth"),
    ):
        got.clear()
        assert main(argv) == 2 and "stop before simulating" in capsys.readouterr().err
        assert got["look"] == want, argv
    assert sim_cli.SimOptions().look == "image"


def test_the_bench_looks_at_images_unless_told_truth() -> None:
    from craft_ui.bench import cli as bench_cli

    def config(*argv: str) -> Any:
        return bench_cli.sweep_config(bench_options(build_parser().parse_args(["bench", *argv])))

    image = config("--tiers", "1", "--configs", "1", "--planner", "craft")
    assert {s.look for s in trial_specs(image)} == {"image"}
    assert image.to_json()["look"] == "image"
    truth = config("--tiers", "1", "--configs", "1", "--planner", "craft", "--look", "truth")
    assert {s.look for s in trial_specs(truth)} == {"truth"}
    # Folders and lines written before the option looked at the simulator's cable: they
    # resume, and read back, as truth looks.
    assert "look" not in truth.to_json()
    line = trial_specs(image)[0].to_json()
    del line["look"]
    assert TrialSpec.from_json(line).look == "truth"


def test_a_trial_runs_with_its_spec_s_looks(monkeypatch: pytest.MonkeyPatch) -> None:
    from craft_ui.bench import trial
    from craft_ui.robot.sim import harness

    got: list[str] = []

    def fake(board: Board, route: str | None, **kwargs: Any) -> Any:
        got.append(kwargs["look"])
        raise CraftError("stop before simulating")

    monkeypatch.setattr(harness, "simulate", fake)
    for look in ("image", "truth"):
        spec = TrialSpec("tier1_clip", None, 1, 1.0, "craft", "craft", 0, 0, False, look)
        trial.run_trial(spec)
    assert got == ["image", "truth"]


def test_the_gui_s_simulated_backend_traces_the_free_end_in_its_image(board: Board) -> None:
    from craft_ui.app.execution.wiring import backend_perception
    from craft_ui.robot.looks import end_offset
    from craft_ui.robot.sim import SimBackend

    backend = SimBackend(board, seed=0)
    backend.connect()
    try:
        p = backend_perception("sim", backend)
        assert p.capture is not None and p.cable is not None and p.free_end_after_release
        seen = p.cable()
        truth = backend.settled_cable()
    finally:
        backend.close()
    # A traced centreline (board plane, the tracer's spacing), not the simulator's
    # vertices, and it ends where the cable does.
    assert seen.shape[1] == 2 and len(seen) != len(truth)
    assert end_offset(truth, seen).off_cable_m < 0.01


def test_a_default_run_whose_look_fails_is_perception_lost(board: Board) -> None:
    from craft_ui.robot.failure import FailureCategory
    from craft_ui.robot.sim.harness import simulate

    def blind(
        image: npt.NDArray[np.uint8], b: Board, camera: Camera, *, hidden: object = None
    ) -> TraceResult:
        raise TraceError("no cable found next to F0")

    run = simulate(board, tracer=blind)
    assert run.failure is not None and run.failure.startswith("item 1: perception lost")
    assert run.failure_category is FailureCategory.PERCEPTION
