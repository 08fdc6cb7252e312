"""viser's message buffer is woken safely from threads other than its event loop's: an
``asyncio.Event.set`` from a foreign thread iterates the waiters the loop mutates ("deque mutated
during iteration", seen once in a one-hour soak); the dashboard's ``LoopSafeEvent`` hands it to the loop."""

from __future__ import annotations

import asyncio
import threading
import time

from viser.infra._async_message_buffer import AsyncMessageBuffer

from aersom_twin.dashboard import _viser_threads


class _WatchedWaiters(list):
    """A waiter collection that records which threads walk it."""

    def __init__(self) -> None:
        super().__init__()
        self.walked_in: set[int] = set()

    def __iter__(self):
        self.walked_in.add(threading.get_ident())
        return super().__iter__()


def test_a_foreign_thread_set_wakes_the_waiter_from_the_loop_thread_only():
    _viser_threads.install()
    loop = asyncio.new_event_loop()
    loop_thread = threading.Thread(target=loop.run_forever, daemon=True)
    loop_thread.start()
    try:
        buffer = AsyncMessageBuffer(loop, persistent_messages=False)
        event = buffer.message_event
        assert isinstance(event, _viser_threads.LoopSafeEvent) and isinstance(buffer.flush_event,
                                                                                _viser_threads.LoopSafeEvent)

        async def install_watch_and_wait() -> bool:
            event._waiters = _WatchedWaiters()  # the deque asyncio.Event.set walks
            waiting = loop.create_task(event.wait())
            await asyncio.sleep(0)
            return await asyncio.wait_for(waiting, 5.0)

        woke = asyncio.run_coroutine_threadsafe(install_watch_and_wait(), loop)
        deadline = time.monotonic() + 5.0
        while not event._waiters:  # the waiter is registered
            assert time.monotonic() < deadline, "the loop never waited on the event"
            time.sleep(0.001)
        event.set()  # from this (foreign) thread, as viser's push does
        assert woke.result(5.0) is True
        assert event._waiters.walked_in == {loop_thread.ident}  # never walked from this thread
    finally:
        loop.call_soon_threadsafe(loop.stop)
        loop_thread.join(5.0)
        loop.close()


def test_set_after_the_loop_closed_still_sets_the_flag():
    _viser_threads.install()
    loop = asyncio.new_event_loop()
    loop.close()
    event = _viser_threads.LoopSafeEvent(loop)
    event.set()
    assert event.is_set()
