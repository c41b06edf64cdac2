"""A node's inbox: every subscription's pending messages in one arrival-ordered queue, bounded per source."""
from __future__ import annotations

import threading
from collections import deque
from typing import Any, Callable

from runtime.bus.counters import Counters


class Source:
    """One subscription's or queryable's pending items, newest `depth` kept; `dispatch` handles one (each source
    its own kind of item: a decoded message, a query)."""

    def __init__(self, label: str, depth: int, dispatch: Callable[[Any], None]) -> None:
        self.label = label
        self.depth = depth
        self.pending: deque[list] = deque()  # its live entries [item, live], oldest first
        self.dispatch = dispatch


class Inbox:
    """Every source's pending items in one queue, handled in the order they arrived, whatever
    their key: Zenoh delivers what one session publishes at one priority in the order it was
    published, so a node handles the sim's clock, odometry and scan of one instant as they were sent
    (the lockstep clock's determinism rests on it: services/sim/lockstep.py). A source over its depth
    drops its oldest item (counted), marked dead in the queue and skipped there; the queue is
    compacted when dead entries outnumber the live ones, so a flood cannot grow memory.

    The node's thread waits in Condition.wait, whose timed lock ends at its timeout even when a
    signal is handled meanwhile; not in queue.SimpleQueue.get(timeout), which in CPython 3.11 then
    waits forever if the handling ends past the deadline (getting the GIL back from busy Zenoh threads
    can take that long): a service that never exits on SIGTERM (tests/unit/test_bus_inbox.py)."""

    COMPACT_SLACK = 64  # dead entries tolerated beyond the live ones before the queue is rebuilt

    def __init__(self, counters: Counters) -> None:
        self._cond = threading.Condition()
        self._queue: deque[tuple[Source, list]] = deque()
        self._live = 0
        self._in_flight = False  # an item popped and not yet handled
        self._woken = False  # wake() called: the next pop returns at once, empty-handed if need be
        self._counters = counters

    def push(self, source: Source, item: object) -> None:
        # Runs on a Zenoh thread: amortised constant time, never blocks for long.
        """Queue `item` of `source`, its source's oldest dropped (and counted) past its depth."""
        with self._cond:
            if len(source.pending) >= source.depth:
                source.pending.popleft()[1] = False
                self._live -= 1
                self._counters.add(f"{source.label}.dropped")
            entry = [item, True]
            source.pending.append(entry)
            self._queue.append((source, entry))
            self._live += 1
            if len(self._queue) > 2 * self._live + self.COMPACT_SLACK:
                self._queue = deque(pair for pair in self._queue if pair[1][1])
            self._cond.notify()

    def pop(self, timeout: float) -> tuple[Source, object] | None:
        """The oldest live item, waiting up to `timeout` s; `done(source)` once it is handled."""
        with self._cond:
            if not self._live:
                if not self._woken:
                    self._cond.wait(timeout)
                self._woken = False
                if not self._live:
                    return None
            while True:
                source, entry = self._queue.popleft()
                if entry[1]:
                    break
            source.pending.popleft()  # the oldest live entry of its source is this one
            self._live -= 1
            self._in_flight = True
            return source, entry[0]

    def wake(self) -> None:
        """End the node thread's wait now (or its next one) even with nothing to hand it."""
        with self._cond:
            self._woken = True
            self._cond.notify()

    def done(self, _source: Source) -> None:
        """Mark the item last popped as handled (so `idle()` may say so)."""
        with self._cond:
            self._in_flight = False

    def idle(self) -> bool:
        """Nothing waits or is being handled: a new item may be handled at once without overtaking
        an older one, of its own key or any other."""
        with self._cond:
            return not self._live and not self._in_flight

    def ready(self) -> int:
        """Items waiting now."""
        with self._cond:
            return self._live
