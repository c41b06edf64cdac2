"""Priority arbitration with per-input timeouts, on an injected clock.

An input is valid for `timeout` seconds after its last message; the valid
input highest in `priority` wins; with none valid the output is a stop.
"""
from __future__ import annotations

from dataclasses import dataclass


TIME_EPS = 1e-9  # stamps are kept to the nanosecond; float subtraction must not flip the boundary


@dataclass(frozen=True)
class Selection:
    source: str | None  # None: no valid input
    speed: float
    steering_angle: float
    stamp: float | None = None  # the forwarded command's own stamp (None for the stop)


STOP = Selection(None, 0.0, 0.0)


class Arbiter:
    def __init__(self, priority: list[str], timeout: float) -> None:
        self.priority = list(priority)
        self.timeout = timeout
        self._last: dict[str, tuple[float, float, float, float | None]] = {}  # source -> (received_at, speed, steering, stamp)

    def offer(self, source: str, speed: float, steering_angle: float, now: float, stamp: float | None = None) -> None:
        if source not in self.priority:
            raise ValueError(f"unknown mux input {source!r}; inputs: {self.priority}")
        self._last[source] = (now, speed, steering_angle, stamp)

    def select(self, now: float) -> Selection:
        for source in self.priority:
            entry = self._last.get(source)
            if entry is not None and now - entry[0] <= self.timeout + TIME_EPS:
                return Selection(source, entry[1], entry[2], entry[3])
        return STOP

    def ages(self, now: float) -> dict[str, float | None]:
        return {s: (now - self._last[s][0]) if s in self._last else None for s in self.priority}
