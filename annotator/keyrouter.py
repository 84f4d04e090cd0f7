"""Keys go to the screen they were typed for, in the order they were typed.

Textual routes a key when it *arrives*: to the focused widget of the screen current at that moment. Keys
typed in one burst (``a m a n enter``: open the argument picker, type "man", choose) therefore race the
screen changes the earlier keys cause: "m a n" reach the instruction screen or a picker that is not
mounted yet, and the enter then accepts the picker's first entry (Agent, not Manner).

:class:`KeyRouter` takes every key from the terminal into a queue and hands them over one at a time: the
next key is delivered only after everything the previous one set off has been handled (every message
queue of the app and its screens empty: bindings run, pickers pushed or dismissed, result callbacks
called) and once the screen on top says it is ready (mounted, its input focused). Typing speed does not
matter, nothing is dropped, and each key lands where it would have landed had it been typed slowly.
"""

from __future__ import annotations

import asyncio
from collections import deque
from collections.abc import Awaitable, Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from textual import events
    from textual.app import App


def is_ready(screen) -> bool:
    """Our screens say when they can take keys; Textual's default screen (before the first push) cannot."""
    return getattr(screen, "ready", screen.id != "_default")


class KeyRouter:
    def __init__(self, app: App, deliver: Callable[[events.Key], Awaitable[None]]):
        self.app = app
        self.deliver = deliver  # Textual's own routing of one key (App.on_event)
        self.pending: deque[events.Key] = deque()
        self.in_flight = False
        self._wake = asyncio.Event()
        self.delivered = 0

    @property
    def busy(self) -> bool:
        """Keys waiting or one still being handled (tests wait for this to clear)."""
        return bool(self.pending) or self.in_flight

    def put(self, event: events.Key) -> None:
        self.pending.append(event)
        self._wake.set()

    def poke(self) -> None:
        """A screen became ready: look again."""
        self._wake.set()

    def discard(self) -> int:
        """Drop the keys typed ahead so far (after a command that was refused, they were meant for a picker
        that never opened); returns how many."""
        n = len(self.pending)
        self.pending.clear()
        return n

    async def run(self) -> None:
        while True:
            await self._wake.wait()
            self._wake.clear()
            while self.pending:
                if not is_ready(self.app.screen):
                    break  # the screen's mount pokes us
                event = self.pending.popleft()
                self.in_flight = True
                try:
                    await self.deliver(event)
                    self.delivered += 1
                    await self._quiet()
                finally:
                    self.in_flight = False

    def _nodes(self):
        yield self.app
        for screen in self.app.screen_stack:
            yield from screen.walk_children(with_self=True)

    def _busy(self) -> bool:
        for node in self._nodes():
            queue = node._message_queue
            # unfinished counts the message being handled too, not only those waiting
            if getattr(queue, "_unfinished_tasks", queue.qsize()) or node._next_callbacks:
                return True
        return False

    async def _quiet(self) -> None:
        """Until every message queue of the app has been empty for a few turns of the event loop."""
        quiet, turns = 0, 0
        while quiet < 3:
            # yield at once for the first turns (a key usually settles in a few); then sleep a little, so a
            # slow handler (a picker building its list) does not spin the CPU
            await asyncio.sleep(0 if turns < 50 else 0.002)
            turns += 1
            quiet = 0 if self._busy() else quiet + 1
