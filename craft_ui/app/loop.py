"""The GUI's one way of running requests off viser's threads: a queue and the single
thread that applies what is queued, in order.

viser runs sync callbacks on a thread pool, concurrently; a callback only puts an item on
a :class:`SerialLoop` and returns. The loop's thread takes everything queued so far as one
batch and hands it to ``run_batch``; :meth:`SerialLoop.wait_idle` returns once every item
queued before it has been through ``run_batch``. The app's loop (intents, then one redraw
per batch) and the execution session's (connect, run, step…, which may block for seconds
and so must not hold up the GUI) are two instances of it.
"""

from __future__ import annotations

import dataclasses
import queue
import threading
from collections.abc import Callable, Sequence
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclasses.dataclass(frozen=True)
class _Barrier:
    """Marks a point in the queue; set once everything before it has been applied."""

    done: threading.Event


class _Wake:
    """Wakes the thread to see that the loop is closing."""


class SerialLoop(Generic[T]):
    """A queue of ``T`` and the thread that applies it (see the module docstring).

    Args:
        name: the thread's name.
        run_batch: applies a batch of items, in order, on the loop's thread. It handles
            its own errors: one that escapes ends the loop.
        wait_s: how long the thread may wait for the next item (None: until one comes);
            asked before every wait.
        on_timeout: the item to apply when a wait times out (the app's playback tick).
    """

    def __init__(
        self,
        name: str,
        run_batch: Callable[[Sequence[T]], None],
        *,
        wait_s: Callable[[], float | None] = lambda: None,
        on_timeout: Callable[[], T] | None = None,
    ) -> None:
        self._run_batch = run_batch
        self._wait_s = wait_s
        self._on_timeout = on_timeout
        self._queue: queue.Queue[T | _Barrier | _Wake] = queue.Queue()
        self._closing = threading.Event()
        # Until the thread starts, its owner (the thread building the GUI) stands in for it.
        self._owner = threading.current_thread()
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def put(self, item: T) -> None:
        """Queue ``item`` (safe from any thread)."""
        self._queue.put(item)

    def in_loop(self) -> bool:
        """Whether the caller is the loop's thread (its owner, before it starts)."""
        me = threading.current_thread()
        return me is (self._thread if self._thread.is_alive() else self._owner)

    def wait_idle(self, timeout_s: float, what: str) -> None:
        """Block until every item queued so far has been applied; raises TimeoutError
        saying that ``what`` did not finish its queue in time."""
        done = threading.Event()
        self._queue.put(_Barrier(done))
        if not done.wait(timeout_s):
            raise TimeoutError(f"{what} did not finish its queue in time")

    def close(self, join_s: float) -> None:
        """End the thread once the batch it is applying is done (items still queued are
        dropped)."""
        self._closing.set()
        self._queue.put(_Wake())
        if self._thread.is_alive():
            self._thread.join(timeout=join_s)

    def _next(self) -> T | _Barrier | _Wake:
        timeout = self._wait_s()
        if self._on_timeout is None or timeout is None:
            return self._queue.get()
        try:
            return self._queue.get(timeout=timeout)
        except queue.Empty:
            return self._on_timeout()

    def _loop(self) -> None:
        while not self._closing.is_set():
            batch = [self._next()]
            while True:
                try:
                    batch.append(self._queue.get_nowait())
                except queue.Empty:
                    break
            items = [x for x in batch if not isinstance(x, _Barrier | _Wake)]
            if not all(isinstance(x, _Wake) for x in batch):
                self._run_batch(items)  # a barrier alone still gets its redraw
            for x in batch:
                if isinstance(x, _Barrier):
                    x.done.set()
