"""A node's message, error, drop and timing counters, shared by Zenoh's threads and the node's."""
from __future__ import annotations

import threading
from collections import Counter


class Counters:
    """Message, error and drop counters, safe to bump from Zenoh's threads and the node's."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._counts: Counter = Counter()

    def add(self, name: str, count: int = 1) -> int:
        """Add `count` to counter `name`; its new value."""
        with self._lock:
            self._counts[name] += count
            return self._counts[name]

    def add_all(self, *pairs: tuple[str, int]) -> None:
        """Several counters under one lock: the hot path's timings, a message at a time."""
        with self._lock:
            for name, count in pairs:
                self._counts[name] += count

    def __getitem__(self, name: str) -> int:
        with self._lock:
            return self._counts[name]

    def values(self, names: tuple[str, ...]) -> list[int]:
        """Several counters read under one lock, without copying the rest."""
        with self._lock:
            counts = self._counts
            return [counts[name] if name in counts else 0 for name in names]

    def snapshot(self) -> dict[str, int]:
        """Every counter's value now, as a copy."""
        with self._lock:
            return dict(self._counts)
