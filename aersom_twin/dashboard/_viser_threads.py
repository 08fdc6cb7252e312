"""A thread-safety fix for viser 1.1.1's message buffer (the version pinned in pyproject.toml).

``viser.infra.AsyncMessageBuffer.push`` runs in whatever thread queues a message (our scene
stream, the GUI refresh, the sim's notifications) and calls ``message_event.set()`` there. An
``asyncio.Event``'s ``set`` iterates the deque of waiters that the event loop's thread appends to
and removes from in ``wait()``, so once in a long while the pushing thread dies with "deque
mutated during iteration" (the one-hour soak saw it once). The buffer's events are replaced by
``LoopSafeEvent``: a ``set`` from another thread is handed to the event's loop, which is what
viser's own ``call_soon_threadsafe(message_event.set)`` beside it already does.
"""

from __future__ import annotations

import asyncio
import functools

from viser.infra import _async_message_buffer


class LoopSafeEvent(asyncio.Event):
    """An ``asyncio.Event`` of ``loop`` whose ``set`` may be called from any thread."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        super().__init__()
        self.owner_loop = loop

    def set(self) -> None:
        try:
            in_loop = asyncio.get_running_loop() is self.owner_loop
        except RuntimeError:  # no loop runs in this thread
            in_loop = False
        if in_loop or self.owner_loop.is_closed():
            super().set()
            return
        try:
            self.owner_loop.call_soon_threadsafe(super().set)
        except RuntimeError:  # the loop closed meanwhile (teardown): nobody waits any more
            super().set()


def install() -> None:
    """Every ``AsyncMessageBuffer`` made from now on gets loop-safe events (idempotent)."""
    cls = _async_message_buffer.AsyncMessageBuffer
    if getattr(cls, "_aersom_loop_safe", False):
        return
    original_init = cls.__init__

    @functools.wraps(original_init)
    def init(self, *args, **kwargs) -> None:
        original_init(self, *args, **kwargs)
        self.message_event = LoopSafeEvent(self.event_loop)
        self.flush_event = LoopSafeEvent(self.event_loop)

    cls.__init__ = init
    cls._aersom_loop_safe = True
