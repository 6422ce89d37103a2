"""Where trials run: this process, a pool of local processes, or a Ray cluster.

Each executor yields results as trials finish (in any order); the caller records each at
once, so what is recorded never depends on the executor. The trial function must be
importable by the workers (a module-level function: it is pickled by reference).
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import socket
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Protocol, runtime_checkable

from craft_ui.bench.trial import TrialFn, TrialResult, TrialSpec
from craft_ui.errors import ParamError

log = logging.getLogger("craft_ui.bench")

EXECUTORS = ("process", "ray")


def all_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@runtime_checkable
class Executor(Protocol):
    """Runs trials and yields each result as its trial finishes."""

    def run(self, specs: Sequence[TrialSpec], trial_fn: TrialFn) -> Iterator[TrialResult]: ...


class ProcessExecutor:
    """``workers`` local processes (1: in this process, which also runs lambdas)."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ParamError(f"--workers: {workers} is not a count; give 1 or more")
        self.workers = workers

    def run(self, specs: Sequence[TrialSpec], trial_fn: TrialFn) -> Iterator[TrialResult]:
        if self.workers == 1 or len(specs) <= 1:
            for spec in specs:
                yield trial_fn(spec)
            return
        # Spawned, not forked: a forked worker would hold this process's open files (the
        # results folder's lock among them) and threads' locks in whatever state they were.
        pool = ProcessPoolExecutor(
            max_workers=min(self.workers, len(specs)),
            mp_context=multiprocessing.get_context("spawn"),
        )
        finished_all = False
        try:
            # Only ``workers`` trials are handed out at a time: the rest stay here, so an
            # interrupted sweep leaves nothing queued in the pool.
            todo = list(reversed(specs))
            running: set[Future[TrialResult]] = set()
            while todo or running:
                while todo and len(running) < self.workers:
                    running.add(pool.submit(trial_fn, todo.pop()))
                finished, running = wait(running, return_when=FIRST_COMPLETED)
                for fut in finished:
                    yield fut.result()
            finished_all = True
        finally:
            # Interrupted: do not wait for the trials still running (they are run again on
            # resume).
            pool.shutdown(wait=finished_all, cancel_futures=True)


class RayExecutor:
    """A Ray cluster at ``address``, or a local Ray instance with ``workers`` CPUs.

    Every node needs this package installed (the same version: each result records the
    version and commit that ran it).
    """

    def __init__(self, workers: int, address: str | None = None) -> None:
        if workers < 1:
            raise ParamError(f"--workers: {workers} is not a count; give 1 or more")
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ParamError(
                "--executor ray needs Ray: pip install 'craft_ui[ray]' (or --executor process)"
            ) from None
        self.workers = workers
        self.address = address

    def run(self, specs: Sequence[TrialSpec], trial_fn: TrialFn) -> Iterator[TrialResult]:
        import ray

        started = not ray.is_initialized()
        if started:
            if self.address:
                _check_reachable(self.address)
                try:
                    ray.init(address=self.address, log_to_driver=False)
                except (ConnectionError, RuntimeError, ValueError) as err:
                    msg = " ".join(str(err).split())[:200]
                    raise ParamError(
                        f"--address {self.address}: no Ray cluster answers there ({msg}); "
                        "check the address, or leave it out for a local instance"
                    ) from None
            else:
                ray.init(
                    num_cpus=self.workers,
                    include_dashboard=False,
                    log_to_driver=False,
                    configure_logging=False,
                )
        remote = ray.remote(num_cpus=1, max_retries=1)(trial_fn)
        pending = [remote.remote(s) for s in specs]
        try:
            while pending:
                finished, pending = ray.wait(pending, num_returns=1)
                for ref in finished:
                    yield ray.get(ref)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
            if started:
                ray.shutdown()


def _check_reachable(address: str) -> None:
    """Fail in one line when nothing listens at a Ray address (``ray.init`` would retry for
    minutes); ``auto`` and addresses without a port are left to Ray.

    Raises:
        ParamError: no connection within 5 s.
    """
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        return
    try:
        socket.create_connection((host, int(port)), timeout=5.0).close()
    except OSError as err:
        raise ParamError(
            f"--address {address}: nothing answers there ({err.strerror or err}); check the "
            "address, or leave it out for a local Ray instance"
        ) from None


def make_executor(kind: str, workers: int, address: str | None) -> Executor:
    """The executor ``--executor`` names.

    Raises:
        ParamError: an unknown kind, ``--address`` without Ray, or Ray not installed.
    """
    if kind == "process":
        if address:
            raise ParamError("--address is for --executor ray; leave it out or add --executor ray")
        return ProcessExecutor(workers)
    if kind == "ray":
        return RayExecutor(workers, address)
    raise ParamError(f"--executor: {kind!r} is not valid; valid options: {', '.join(EXECUTORS)}")
