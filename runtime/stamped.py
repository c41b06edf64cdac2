"""Pairing by stamp, not by arrival (as ROS's message_filters do): a node keeps the last few
messages of a key by their stamp, and pairs a scan with the odometry of its own instant (the
latest at or before its stamp), whichever arrived last. Zenoh keeps no order across publishers,
and a service that pairs by arrival acts on whatever a race left it; pairing by stamp gives the
same answer at any load, and lets the lockstep clock be deterministic (services/sim/lockstep.py)."""
from __future__ import annotations

from collections import deque
from typing import Generic, TypeVar

from runtime.sim_time import JUMP_BACK_S, TIME_EPS

T = TypeVar("T")
HISTORY_DEPTH = 16  # messages kept: 0.4 s of 40 Hz odometry, far more than a scan is ever late


class StampHistory(Generic[T]):
    """A key's last `depth` messages by stamp, for pairing one of another key with the message of its instant."""

    def __init__(self, depth: int = HISTORY_DEPTH) -> None:
        self._items: deque[tuple[float, T]] = deque(maxlen=depth)

    def add(self, stamp: float, message: T) -> None:
        """Keep `message`; a stamp that jumps back starts a new timeline (a new sim), forgetting the old."""
        if self._items and stamp < self._items[-1][0] - JUMP_BACK_S:
            self._items.clear()
        self._items.append((stamp, message))

    def at_or_before(self, stamp: float) -> T | None:
        """The newest message stamped at or before `stamp`; None if there is none."""
        for held, message in reversed(self._items):
            if held <= stamp + TIME_EPS:
                return message
        return None

    def before(self, stamp: float) -> T | None:
        """The newest message stamped strictly before `stamp` (what was known when it was taken)."""
        for held, message in reversed(self._items):
            if held < stamp - TIME_EPS:
                return message
        return None

    @property
    def latest(self) -> T | None:
        """The message added last, whatever its stamp; None before any."""
        return self._items[-1][1] if self._items else None
