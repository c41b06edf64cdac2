"""A read-only view of a running car from anywhere on the network: records
ground truth, mux and safety status, and node health, and lets a caller wait
for a condition with a deadline. Used by `racecar up` and the tests."""
from __future__ import annotations

import threading
import time
from typing import Callable, TypeVar

from pydantic import BaseModel

from racecar.evaluation.deadline import Deadline
from runtime import keys
from runtime.bus import BusConfig, Node, Shutdown
from runtime.params import MuxParams, load
from schemas import (
    DriveCommand,
    FleetStatus,
    FollowerStatus,
    MuxStatus,
    NodeHealth,
    SafetyStatus,
    SimControlReply,
    SimStatus,
    VehicleState,
)

T = TypeVar("T")
HISTORY_DEPTH = 4096  # unprocessed messages kept per key: ground truth must not be dropped (a lockstep run
#                      at 4x sends 160 states a second; this is 25 s of them behind)


class Observer:
    def __init__(self, bus: BusConfig, name: str = "monitor") -> None:
        self._shutdown = Shutdown()  # not installed: the owner decides when to stop
        self.node = Node(name, bus, self._shutdown, health=False)  # a tool: no part of the car, no health
        self._cond = threading.Condition()
        self.states: list[VehicleState] = []
        self.mux: list[MuxStatus] = []
        self.safety: list[SafetyStatus] = []
        self.follower: list[FollowerStatus] = []
        self.health: dict[str, NodeHealth] = {}
        self.sim_status: SimStatus | None = None
        self.fleet: list[FleetStatus] = []  # a fleet sim's accounts of its cars together (sim/fleet)
        self.node.subscribe(keys.SIM_STATE, VehicleState, self._append(self.states), depth=HISTORY_DEPTH)
        self.node.subscribe(keys.MUX_STATUS, MuxStatus, self._append(self.mux), depth=HISTORY_DEPTH)
        self.node.subscribe(keys.SAFETY_STATUS, SafetyStatus, self._append(self.safety), depth=HISTORY_DEPTH)
        self.node.subscribe(keys.FOLLOWER_STATUS, FollowerStatus, self._append(self.follower), depth=HISTORY_DEPTH)
        self.node.subscribe(keys.HEALTH.format(service="*"), NodeHealth, self._on_health, depth=HISTORY_DEPTH)
        self.node.subscribe(keys.SIM_STATUS, SimStatus, self._on_sim_status, depth=4)
        self.node.subscribe(keys.SIM_FLEET, FleetStatus, self._append(self.fleet), depth=4)
        self._thread = threading.Thread(target=self.node.spin, name="monitor", daemon=True)
        self._thread.start()

    def _append(self, target: list) -> Callable[[object], None]:
        def handler(message: object) -> None:
            with self._cond:
                target.append(message)
                self._cond.notify_all()
        return handler

    def _on_health(self, message: NodeHealth) -> None:
        with self._cond:
            self.health[message.service] = message
            self._cond.notify_all()

    def _on_sim_status(self, message: SimStatus) -> None:
        with self._cond:
            self.sim_status = message
            self._cond.notify_all()

    # ------------------------------------------------------------ waiting
    def wait_for(self, predicate: Callable[[], T], timeout_s: float, what: str,
                 progress: Callable[[], object] | None = None, stall_s: float | None = None) -> T:
        """Wait until `predicate()` (evaluated under the monitor's lock) is truthy, for `timeout_s`; with
        `progress` and `stall_s`, for as long as progress's value keeps changing, and `stall_s` after
        its last change (evaluation/deadline.py)."""
        deadline = Deadline(time.monotonic(), timeout_s, stall_s, progress() if progress is not None else None)
        with self._cond:
            while True:
                value = predicate()
                if value:
                    return value
                now = time.monotonic()
                if progress is not None:
                    deadline.watch(now, progress())
                remaining = deadline.remaining(now)
                if remaining <= 0:
                    raise TimeoutError(deadline.expired_message(what))
                self._cond.wait(min(remaining, 0.1))

    def heard(self, key: str) -> int:
        """Messages on `key` (relative) this monitor has handled or dropped."""
        return self.node.counters[f"{key}.handled"] + self.node.counters[f"{key}.dropped"]

    def latest_state(self) -> VehicleState | None:
        with self._cond:
            return self.states[-1] if self.states else None

    def alive(self) -> set[str]:
        prefix = self.node.key(keys.ALIVE.format(service=""))
        replies = self.node.session.liveliness().get(self.node.key(keys.ALIVE.format(service="*")), timeout=2.0)
        return {str(r.ok.key_expr)[len(prefix):] for r in replies if r.ok is not None}

    def wait_alive(self, services: tuple[str, ...], timeout_s: float,
                   check: Callable[[], None] | None = None) -> None:
        """Wait until every service declares its liveliness token; `check()` may
        raise to give up sooner (a process that died)."""
        deadline = time.monotonic() + timeout_s
        while True:
            if check is not None:
                check()
            missing = set(services) - self.alive()
            if not missing:
                return
            if time.monotonic() >= deadline:
                raise TimeoutError(f"services not alive after {timeout_s} s: {', '.join(sorted(missing))}")
            time.sleep(0.1)  # poll interval of the liveliness query

    # ------------------------------------------------------------ control
    def query(self, key: str, request: BaseModel | None, reply_type: type[T], timeout_s: float = 5.0) -> T:
        """Query a queryable (sim/reset, wall_follower/params, ...) and return its decoded reply."""
        reply = self.node.ask(key, request, reply_type, timeout_s)
        if reply is None:
            raise TimeoutError(f"no reply on {self.node.key(key)} within {timeout_s} s")
        return reply

    def sim_control(self, key: str, request: BaseModel | None = None, timeout_s: float = 5.0) -> SimControlReply:
        return self.query(key, request, SimControlReply, timeout_s)

    def driver(self, source: str) -> Callable[[float, float, float], None]:
        """A function publishing DriveCommand(stamp, speed, steering) on the mux input `source`."""
        pub = self.node.publisher(load(MuxParams).input(source).key, DriveCommand)
        return lambda stamp, speed, steering: pub.put(
            DriveCommand(stamp=stamp, speed=speed, steering_angle=steering, source=source))

    def drive_until(self, source: str, speed: float, steering: float, done: Callable[[], object],
                    timeout_s: float, what: str) -> object:
        """Publish a command on `source` for every new ground-truth sample
        (the rate a controller would), until `done()` is truthy; returns it."""
        drive = self.driver(source)
        seen = 0
        deadline = time.monotonic() + timeout_s
        while True:
            result = done()
            if result:
                return result
            self.wait_for(lambda: len(self.states) > seen, deadline - time.monotonic(), what)
            seen = len(self.states)
            drive(self.states[-1].stamp, speed, steering)

    def close(self) -> None:
        self._shutdown.request()
        self._thread.join(timeout=5.0)
        self.node.close()

    def __enter__(self) -> "Observer":
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
