"""STOP latency and stream rate: ``python -m craft_ui.bench.stop_latency``.

For each backend (``sim``: the MuJoCo simulation paced to the wall clock; ``real``: the YuMi
backend streaming EGM to the fake controller on 127.0.0.1), over ``--trials`` trials: start
a long move, call ``stop()`` 50–150 ms into it, and measure

* **latency**: from the ``stop()`` call to the last command sent (0 when the last command
  left before the call). Real: the last EGM packet the backend sent. Sim: the last change
  of the arm's servo targets, seen from a per-tick observer.
* **stop() return**: how long the call itself took (the real backend also stops RAPID over
  RWS, after the stream is already cut).
* **execute return**: from the call until the interrupted ``execute`` returned.

It also reports the commanded versus achieved command rate over one unstopped move (mean,
median and 1st percentile of the instantaneous rate, and the 99th-percentile gap).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import random
import statistics
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from craft_ui.board import Board, load_board
from craft_ui.errors import CraftError
from craft_ui.planner.plan import Pose, Step
from craft_ui.robot.backend import Backend, StepResult

_TARGETS_M = ((0.32, 0.22, 0.05), (0.12, 0.02, 0.12))
"""Two far-apart right-arm targets (board frame): each trial moves toward the other one."""


@dataclasses.dataclass(frozen=True)
class LatencyFigures:
    """STOP latency figures of one backend over its trials (seconds)."""

    backend: str
    trials: int
    latency_median_s: float
    latency_worst_s: float
    stop_return_median_s: float
    stop_return_worst_s: float
    execute_return_median_s: float
    execute_return_worst_s: float
    commanded_rate_hz: float
    achieved_rate_mean_hz: float
    achieved_rate_median_hz: float
    achieved_rate_p1_hz: float
    gap_p99_s: float


class _CommandClock:
    """When commands left a backend, as ``time.monotonic()`` stamps."""

    def __init__(self) -> None:
        self.times: list[float] = []
        self._lock = threading.Lock()

    def mark(self, t: float) -> None:
        with self._lock:
            self.times.append(t)

    def last(self) -> float | None:
        with self._lock:
            return self.times[-1] if self.times else None

    def window(self, t0: float, t1: float) -> list[float]:
        with self._lock:
            return [t for t in self.times if t0 <= t <= t1]


def _move(index: int, xyz: tuple[float, float, float], speed_m_s: float) -> Step:
    return Step(index, "right", "lead", "unimanual", 1, 1, "G1", "move", Pose(*xyz, 0.0), speed_m_s)


def _trial(
    backend: Backend, clock: Callable[[], float | None], index: int, rng: random.Random
) -> tuple[float, float, float, tuple[float, float]]:
    """One STOP trial; returns (latency, stop() duration, execute return, move window)."""
    target = _TARGETS_M[index % 2]
    results: list[StepResult] = []
    done_at: list[float] = []

    def run() -> None:
        results.append(backend.execute(_move(index, target, 0.05)))
        done_at.append(time.monotonic())

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    # Wait for the TCP itself to move: a step may first plan (IK) before anything is sent.
    start = np.array(backend.state().arms["right"].tcp.xyz)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and worker.is_alive():
        if np.linalg.norm(np.array(backend.state().arms["right"].tcp.xyz) - start) > 0.001:
            break
        time.sleep(0.001)
    t_move = time.monotonic()
    time.sleep(rng.uniform(0.05, 0.15))
    t_call = time.monotonic()
    backend.stop()
    t_return = time.monotonic()
    worker.join(timeout=10.0)
    time.sleep(0.05)  # anything still on its way would show up here
    last = clock()
    if not results or not results[0].stopped:
        raise CraftError(f"{backend.name}: trial {index}: the move was not stopped ({results})")
    latency = max(0.0, (last or t_call) - t_call)
    return (
        latency,
        t_return - t_call,
        (done_at[0] if done_at else t_return) - t_call,
        (t_move, t_call),
    )


def _rates(times: Sequence[float]) -> tuple[float, float, float, float]:
    """(mean rate, median rate, 1st-percentile rate, 99th-percentile gap) of a series of stamps."""
    t = np.asarray(times)
    gaps = np.diff(t)
    gaps = gaps[gaps > 0]
    if len(gaps) < 2:
        return 0.0, 0.0, 0.0, float("nan")
    return (
        float((len(t) - 1) / (t[-1] - t[0])),
        float(1.0 / np.median(gaps)),
        float(1.0 / np.percentile(gaps, 99)),
        float(np.percentile(gaps, 99)),
    )


def _measure(
    name: str,
    backend: Backend,
    stamps: Callable[[float, float], list[float]],
    last: Callable[[], float | None],
    commanded_hz: float,
    trials: int,
) -> LatencyFigures:
    """STOP trials, then one unstopped move whose command stamps give the stream rate."""
    rng = random.Random(0)
    lat, ret, exe = [], [], []
    for k in range(trials):
        backend.connect()
        latency, stop_s, exec_s, _window = _trial(backend, last, k, rng)
        lat.append(latency)
        ret.append(stop_s)
        exe.append(exec_s)
    backend.connect()
    t0 = time.monotonic()
    result = backend.execute(_move(trials, _TARGETS_M[trials % 2], 0.1))
    t1 = time.monotonic()
    if not result.ok:
        raise CraftError(f"{name}: the stream-rate move failed: {result.failure}")
    # Only the moving part: a step may plan (IK) before its first command.
    window = stamps(t0, t1)
    mean_hz, median_hz, p1_hz, gap_p99 = _rates(_longest_run(window, gap_s=0.05))
    return LatencyFigures(
        backend=name,
        trials=trials,
        latency_median_s=statistics.median(lat),
        latency_worst_s=max(lat),
        stop_return_median_s=statistics.median(ret),
        stop_return_worst_s=max(ret),
        execute_return_median_s=statistics.median(exe),
        execute_return_worst_s=max(exe),
        commanded_rate_hz=commanded_hz,
        achieved_rate_mean_hz=mean_hz,
        achieved_rate_median_hz=median_hz,
        achieved_rate_p1_hz=p1_hz,
        gap_p99_s=gap_p99,
    )


def bench_real(board: Board, trials: int) -> LatencyFigures:
    """The real backend against the fake controller on 127.0.0.1."""
    from craft_ui.robot import yumi_kinematics as yk
    from craft_ui.robot.real import FakeYuMiController

    with FakeYuMiController(initial_q_rad=yk.READY_RAD) as fake:
        backend = fake.backend(board, rws_timeout_s=0.5)
        backend.connect()

        def stamps(t0: float, t1: float) -> list[float]:
            return [t for t in backend.command_times("right") if t0 <= t <= t1]

        try:
            return _measure(
                "real",
                backend,
                stamps,
                lambda: backend.last_command_monotonic_s,
                1.0 / backend.config.egm_period_s,
                trials,
            )
        finally:
            backend.close()


def _longest_run(times: Sequence[float], gap_s: float) -> list[float]:
    """The longest stretch of stamps without a gap over ``gap_s``."""
    best: list[float] = []
    run: list[float] = []
    for t in times:
        if run and t - run[-1] > gap_s:
            run = []
        run.append(t)
        if len(run) > len(best):
            best = run
    return list(best)


def bench_sim(board: Board, trials: int) -> LatencyFigures:
    """The MuJoCo backend, paced to the wall clock."""
    from craft_ui.robot.sim import SimBackend

    backend = SimBackend(board, seed=0, realtime=True)
    backend.connect()
    clock = _CommandClock()
    previous: list[Any] = [None]

    def observe(scene: Any) -> None:
        ctrl = scene.arm_command("right")
        if previous[0] is None or not np.array_equal(ctrl, previous[0]):
            clock.mark(time.monotonic())
        previous[0] = ctrl

    backend.add_observer(observe, 0.0)
    try:
        return _measure(
            "sim", backend, clock.window, clock.last, 1.0 / backend.config.control_period_s, trials
        )
    finally:
        backend.close()


def _print(fig: LatencyFigures) -> None:
    ms = 1000.0
    print(f"{fig.backend}: STOP over {fig.trials} trials")
    print(
        f"  latency (call → last command): median {fig.latency_median_s * ms:.2f} ms, "
        f"worst {fig.latency_worst_s * ms:.2f} ms"
    )
    print(
        f"  stop() returned after:         median {fig.stop_return_median_s * ms:.2f} ms, "
        f"worst {fig.stop_return_worst_s * ms:.2f} ms"
    )
    print(
        f"  execute() returned after:      median {fig.execute_return_median_s * ms:.2f} ms, "
        f"worst {fig.execute_return_worst_s * ms:.2f} ms"
    )
    print(
        f"  stream: commanded {fig.commanded_rate_hz:.0f} Hz, achieved mean "
        f"{fig.achieved_rate_mean_hz:.0f} Hz, median {fig.achieved_rate_median_hz:.0f} Hz (1st percentile {fig.achieved_rate_p1_hz:.0f} Hz, "
        f"99th-percentile gap {fig.gap_p99_s * ms:.1f} ms)"
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m craft_ui.bench.stop_latency", description=(__doc__ or "").split("\n\n")[0]
    )
    parser.add_argument("--backend", default="sim,real", help="comma-separated: sim, real")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--board", default=None, help="board (default: the default board)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead")
    args = parser.parse_args(argv)
    try:
        names = [n.strip() for n in args.backend.split(",") if n.strip()]
        unknown = set(names) - {"sim", "real"}
        if unknown:
            raise CraftError(f"unknown backend(s) {sorted(unknown)}; valid: sim, real")
        if args.trials < 1:
            raise CraftError(f"--trials must be ≥ 1, got {args.trials}")
        board = load_board(args.board)
        figures = [
            bench_sim(board, args.trials) if n == "sim" else bench_real(board, args.trials)
            for n in names
        ]
    except CraftError as err:
        sys.stderr.write(f"stop_latency: error: {err}\n")
        return 2
    if args.json:
        sys.stdout.write(json.dumps({f.backend: dataclasses.asdict(f) for f in figures}) + "\n")
    else:
        for f in figures:
            _print(f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
