"""Priority arbitration with per-input timeouts, on an injected clock (pure).

Each input is a `MuxInput` configured like an ackermann_cmd_mux subscriber
(name, key, priority, timeout). An input is valid for its `timeout` after its
last command; the valid input of highest priority wins; with none valid the
output is a stop.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

from runtime.params import MuxParams

TIME_EPS = 1e-9  # stamps are kept to the nanosecond; float subtraction must not flip the boundary


@dataclass(frozen=True)
class Received:
    """An input's last command and when (mux clock) it arrived."""

    at: float
    speed: float
    steering_angle: float
    stamp: float | None  # the command's own stamp


@dataclass
class MuxInput:
    name: str
    key: str
    priority: int  # higher wins
    timeout: float  # s a command stays valid
    last: Received | None = None

    def valid(self, now: float) -> bool:
        return self.last is not None and now - self.last.at <= self.timeout + TIME_EPS

    def age(self, now: float) -> float | None:
        return now - self.last.at if self.last is not None else None


@dataclass(frozen=True)
class Selection:
    source: str | None  # None: no valid input
    speed: float
    steering_angle: float
    stamp: float | None = None  # the forwarded command's own stamp (None for the stop)


STOP = Selection(None, 0.0, 0.0)


def mux_inputs(params: MuxParams) -> list[MuxInput]:
    return [MuxInput(i.name, i.key, i.priority, i.timeout) for i in params.inputs]


class Arbiter:
    def __init__(self, inputs: Iterable[MuxInput]) -> None:
        self.inputs = sorted(inputs, key=lambda i: -i.priority)  # highest first; a copy of the caller's list
        self._by_name = {i.name: i for i in self.inputs}

    @classmethod
    def from_params(cls, params: MuxParams) -> "Arbiter":
        return cls(mux_inputs(params))

    @property
    def priority(self) -> list[str]:
        """Input names, highest priority first."""
        return [i.name for i in self.inputs]

    def offer(self, source: str, speed: float, steering_angle: float, now: float, stamp: float | None = None) -> None:
        mux_input = self._by_name.get(source)
        if mux_input is None:
            raise ValueError(f"unknown mux input {source!r}; inputs: {self.priority}")
        mux_input.last = Received(now, speed, steering_angle, stamp)

    def select(self, now: float) -> Selection:
        for mux_input in self.inputs:
            if mux_input.valid(now):
                last = mux_input.last
                return Selection(mux_input.name, last.speed, last.steering_angle, last.stamp)
        return STOP

    def ages(self, now: float) -> dict[str, float | None]:
        return {i.name: i.age(now) for i in self.inputs}
