"""Priority arbitration on an injected clock (pure): named inputs with timeouts, locks engaged by silence,
the winner held to the car's limits; with no valid input, a stop. The rules: docs/services/mux.md."""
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
    """A drive input as mux.yaml names it: its key, priority (higher wins), timeout, and the last command heard."""

    name: str
    key: str
    priority: int  # higher wins
    timeout: float  # s a command stays valid
    last: Received | None = None

    def valid(self, now: float) -> bool:
        """Whether its last command still counts at `now` (within its timeout)."""
        return self.last is not None and now - self.last.at <= self.timeout + TIME_EPS

    def age(self, now: float) -> float | None:
        """Seconds from its last command's time to `now`; None if none was heard."""
        return now - self.last.at if self.last is not None else None


@dataclass
class MuxLock:
    """A lock engaged by silence: while its key is unheard for `timeout` s (or never heard), inputs below its priority
    are masked and the rest held to the crawl speed."""

    name: str
    key: str
    priority: int  # inputs below it are masked while the lock is engaged
    timeout: float  # s of silence before it engages
    last_heard: float | None = None

    def engaged(self, now: float) -> bool:
        """Whether the lock masks at `now`: its key never heard, or not for longer than its timeout."""
        return self.last_heard is None or now - self.last_heard > self.timeout + TIME_EPS

    def reason(self, now: float) -> str:
        """Why the lock is engaged at `now`, for the status."""
        if self.last_heard is None:
            return f"{self.name}: nothing heard on {self.key} yet"
        return f"{self.name}: nothing heard on {self.key} for {now - self.last_heard:.2f} s"


@dataclass(frozen=True)
class Selection:
    """What the mux forwards: the winning input (None: the stop) and its command held to the car's limits and the crawl
    speed, with whether either held it."""

    source: str | None  # None: no valid input
    speed: float
    steering_angle: float
    stamp: float | None = None  # the forwarded command's own stamp (None for the stop)
    limited: bool = False  # the speed was held to the crawl speed by an engaged lock
    clamped: bool = False  # the command asked for more than the car's limits and got them


STOP = Selection(None, 0.0, 0.0)


def mux_inputs(params: MuxParams) -> list[MuxInput]:
    """The inputs `params` configures, nothing heard yet."""
    return [MuxInput(i.name, i.key, i.priority, i.timeout) for i in params.inputs]


def mux_locks(params: MuxParams) -> list[MuxLock]:
    """The locks `params` configures, never heard (so engaged)."""
    return [MuxLock(lock.name, lock.key, lock.priority, lock.timeout) for lock in params.locks]


class Arbiter:
    """Picks the valid input of highest priority that no engaged lock masks, its command held to the car's limits; a
    stop when none is valid. Time is the caller's `now`."""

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
        """An arbiter of the inputs, locks and crawl speed of `params`, holding commands to `car`'s limits."""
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
        """A command of input `source`, counted from `now` (`stamp`: its own); ValueError for an input not configured.
        """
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
        """The locks engaged at `now`."""
        return [lock for lock in self.locks if lock.engaged(now)]

    def select(self, now: float) -> Selection:
        """What to forward at `now`: the command of the highest valid unmasked input, held to the limits, or STOP."""
        engaged = self.engaged_locks(now)
        mask = max((lock.priority for lock in engaged), default=None)
        for mux_input in self.inputs:
            if mask is not None and mux_input.priority < mask:
                break  # this input and every one below it are masked
            last = mux_input.last
            if last is not None and mux_input.valid(now):
                speed, steering_angle = (last.speed, last.steering_angle) if self.car is None else \
                    self.car.within_limits(last.speed, last.steering_angle)
                clamped = (speed, steering_angle) != (last.speed, last.steering_angle)
                limited = mask is not None and abs(speed) > self.crawl_speed
                if limited:
                    speed = math.copysign(self.crawl_speed, speed)
                return Selection(mux_input.name, speed, steering_angle, last.stamp, limited, clamped)
        return STOP

    def ages(self, now: float) -> dict[str, float | None]:
        """Each input's age at `now` by name (None: never heard)."""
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
