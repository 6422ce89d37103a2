"""The GUI's serial loop: items applied in order on one thread, wait_idle, timeouts."""

from __future__ import annotations

import threading
from collections.abc import Sequence

import pytest

from craft_ui.app.loop import SerialLoop


def test_items_are_applied_in_order_on_the_loop_thread_and_wait_idle_sees_them() -> None:
    seen: list[tuple[int, str]] = []
    loop: SerialLoop[int] = SerialLoop(
        "test-loop", lambda batch: seen.extend((x, threading.current_thread().name) for x in batch)
    )
    assert loop.in_loop()  # before it starts, the thread that built it stands in
    loop.start()
    for k in range(50):
        loop.put(k)
    loop.wait_idle(5.0, "the test loop")
    assert [x for x, _ in seen] == list(range(50))
    assert {name for _, name in seen} == {"test-loop"}
    assert not loop.in_loop()
    loop.close(join_s=2.0)


def test_a_wait_that_times_out_applies_the_timeout_item() -> None:
    got: list[str] = []
    ticked = threading.Event()

    def run(batch: Sequence[str]) -> None:
        got.extend(batch)
        if "tick" in batch:
            ticked.set()

    loop: SerialLoop[str] = SerialLoop(
        "tick-loop", run, wait_s=lambda: 0.01, on_timeout=lambda: "tick"
    )
    loop.start()
    assert ticked.wait(2.0)
    loop.close(join_s=2.0)
    assert set(got) == {"tick"}


def test_wait_idle_times_out_while_a_batch_blocks() -> None:
    release = threading.Event()

    def block(_batch: Sequence[int]) -> None:
        release.wait(5.0)

    loop: SerialLoop[int] = SerialLoop("blocked-loop", block)
    loop.start()
    loop.put(1)
    with pytest.raises(TimeoutError, match="the blocked loop did not finish its queue in time"):
        loop.wait_idle(0.2, "the blocked loop")
    release.set()
    loop.close(join_s=2.0)
