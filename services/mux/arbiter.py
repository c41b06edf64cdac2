"""Priority arbitration with per-input timeouts and heartbeat locks, on an
injected clock (pure).

Each input is a `MuxInput` configured like an ackermann_cmd_mux subscriber
(name, key, priority, timeout). An input is valid for its `timeout` after its
last command (from its stamp); the valid input of highest priority wins; with none valid the
output is a stop.

Each lock is a `MuxLock`, like a twist_mux lock but engaged by silence: while
its key has not been heard for `timeout`, every input of lower priority is
masked, and what it leaves unmasked is held to `crawl_speed`.

Whatever wins is held to the car's limits (car.yaml, `CarParams.within_limits`, the sim's actuators'
clamp too): a follower or an operator asking for more than the car can do gets the car's most, and
the status says it was clamped.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

from runtime.params import CarParams, MuxParams
from runtime.sim_time import TIME_EPS


@dataclass(frozen=True)
class Received:
    """An input's last command and since when (mux clock) it counts: its stamp, or its arrival if
    that came first (the node offers it so)."""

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


@dataclass
class MuxLock:
    name: str
    key: str
    priority: int  # inputs below it are masked while the lock is engaged
    timeout: float  # s of silence before it engages
    last_heard: float | None = None

    def engaged(self, now: float) -> bool:
        return self.last_heard is None or now - self.last_heard > self.timeout + TIME_EPS

    def reason(self, now: float) -> str:
        if self.last_heard is None:
            return f"{self.name}: nothing heard on {self.key} yet"
        return f"{self.name}: nothing heard on {self.key} for {now - self.last_heard:.2f} s"


@dataclass(frozen=True)
class Selection:
    source: str | None  # None: no valid input
    speed: float
    steering_angle: float
    stamp: float | None = None  # the forwarded command's own stamp (None for the stop)
    limited: bool = False  # the speed was held to the crawl speed by an engaged lock
    clamped: bool = False  # the command asked for more than the car's limits and got them


STOP = Selection(None, 0.0, 0.0)


def mux_inputs(params: MuxParams) -> list[MuxInput]:
    return [MuxInput(i.name, i.key, i.priority, i.timeout) for i in params.inputs]


def mux_locks(params: MuxParams) -> list[MuxLock]:
    return [MuxLock(lock.name, lock.key, lock.priority, lock.timeout) for lock in params.locks]


class Arbiter:
    def __init__(self, inputs: Iterable[MuxInput], locks: Iterable[MuxLock] = (),
                 crawl_speed: float = math.inf, car: CarParams | None = None) -> None:
        """`car`: whose limits every forwarded command is held to (None: none)."""
        self.inputs = sorted(inputs, key=lambda i: -i.priority)  # highest first; a copy of the caller's list
        self._by_name = {i.name: i for i in self.inputs}
        self.locks = list(locks)
        self._locks_by_name = {lock.name: lock for lock in self.locks}
        self.crawl_speed = crawl_speed
        self.car = car

    @classmethod
    def from_params(cls, params: MuxParams, car: CarParams | None = None) -> "Arbiter":
        return cls(mux_inputs(params), mux_locks(params), params.crawl_speed, car)

    def retuned(self, params: MuxParams) -> "Arbiter":
        """An arbiter with new timeouts, priorities or crawl speed that keeps what this one has
        heard, so a change at run time does not drop the input in control for a tick."""
        new = Arbiter.from_params(params, self.car)
        for mux_input in new.inputs:
            if mux_input.name in self._by_name:
                mux_input.last = self._by_name[mux_input.name].last
        for lock in new.locks:
            if lock.name in self._locks_by_name:
                lock.last_heard = self._locks_by_name[lock.name].last_heard
        return new

    @property
    def priority(self) -> list[str]:
        """Input names, highest priority first."""
        return [i.name for i in self.inputs]

    def offer(self, source: str, speed: float, steering_angle: float, now: float, stamp: float | None = None) -> None:
        mux_input = self._by_name.get(source)
        if mux_input is None:
            raise ValueError(f"unknown mux input {source!r}; inputs: {self.priority}")
        mux_input.last = Received(now, speed, steering_angle, stamp)

    def forget(self) -> None:
        """Drop every command and heartbeat heard (they belong to a sim that is gone)."""
        for mux_input in self.inputs:
            mux_input.last = None
        for lock in self.locks:
            lock.last_heard = None

    def heard(self, lock: str, now: float) -> None:
        """A heartbeat of `lock` arrived at `now`."""
        self._locks_by_name[lock].last_heard = now

    def engaged_locks(self, now: float) -> list[MuxLock]:
        return [lock for lock in self.locks if lock.engaged(now)]

    def select(self, now: float) -> Selection:
        engaged = self.engaged_locks(now)
        mask = max((lock.priority for lock in engaged), default=None)
        for mux_input in self.inputs:
            if mask is not None and mux_input.priority < mask:
                break  # this input and every one below it are masked
            if mux_input.valid(now):
                last = mux_input.last
                speed, steering_angle = (last.speed, last.steering_angle) if self.car is None else \
                    self.car.within_limits(last.speed, last.steering_angle)
                clamped = (speed, steering_angle) != (last.speed, last.steering_angle)
                limited = mask is not None and abs(speed) > self.crawl_speed
                if limited:
                    speed = math.copysign(self.crawl_speed, speed)
                return Selection(mux_input.name, speed, steering_angle, last.stamp, limited, clamped)
        return STOP

    def ages(self, now: float) -> dict[str, float | None]:
        return {i.name: i.age(now) for i in self.inputs}

    def lock_reason(self, now: float) -> str | None:
        """Why inputs are masked now (None: no lock engaged)."""
        engaged = self.engaged_locks(now)
        if not engaged:
            return None
        mask = max(lock.priority for lock in engaged)
        masked = [i.name for i in self.inputs if i.priority < mask]
        return (f"{'; '.join(lock.reason(now) for lock in engaged)}: {', '.join(masked) or 'nothing'} masked, "
                f"the rest held to {self.crawl_speed:g} m/s")
