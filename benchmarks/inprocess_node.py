"""A stand-in for runtime.bus.Node with what the sim service uses of it,
without Zenoh, for running the sim's own loop in a benchmark: publishers
encode each message as the bus does and drop it (a hook sees each scan); the
one subscription's input waits in a bounded inbox until the loop spins, as in
Node; spin_until handles nothing once past its deadline, as Node's does. It
also times each step's work and counts the steps that end after their
deadline."""
from __future__ import annotations

import logging
import time
from collections import deque
from typing import Callable

from pydantic import BaseModel

from runtime import keys
from runtime.bus import Counters
from schemas import LaserScan, encode

SPIN_SLICE_S = 0.05  # as runtime.bus.Node.spin_until: the longest single wait for input


class EncodingPublisher:
    def __init__(self, node: InProcessNode, key: str) -> None:
        self.node, self.key = node, key

    def put(self, message: BaseModel) -> None:
        encode(message)  # the bus's cost on the sim's thread; the payload goes nowhere
        if self.key == keys.SCAN:
            self.node.on_scan(message)


class InProcessNode:
    def __init__(self, on_scan: Callable[[LaserScan], None]) -> None:
        self.log = logging.getLogger("sim")
        self.counters = Counters()
        self.on_scan = on_scan
        self.handler: Callable[[BaseModel], None] | None = None  # drive/out's, the one subscription
        self.inbox: deque[BaseModel] = deque()
        self.stopped = False
        self.steps_done: Callable[[], int] = lambda: 0  # the sim's step count, once there is a sim
        self.work_s: dict[int, float] = {}  # step -> wall time from the end of the last step's wait to its own
        self.late_steps = 0  # steps whose work ended after their deadline
        self._worked_from: float | None = None

    @property
    def running(self) -> bool:
        return not self.stopped

    def stop_loop_acks(self) -> None:
        """The stand-in owes no lockstep accounts: it has no bus."""

    lockstep = False  # set by a lockstep sim; nothing here is sent anyway
    on_handled = None

    def publisher(self, key: str, _model: type) -> EncodingPublisher:
        return EncodingPublisher(self, key)

    def subscribe(self, key: str, _model: type, handler: Callable[[BaseModel], None], depth: int = 1) -> None:
        if key != keys.DRIVE_OUT or self.handler is not None:
            raise ValueError(f"the stand-in node serves one subscription, {keys.DRIVE_OUT}; not {key}")
        self.handler = handler
        self.inbox = deque(maxlen=depth)  # the newest `depth` kept, as Node's inbox keeps them

    def queryable(self, *_declaration: object) -> None:
        """Sim control (pause, reset, obstacles) is not exercised here."""

    def announce(self) -> None:
        """No liveliness token without a bus."""

    def warn(self, kind: str, text: str) -> None:
        """The sim counts what it warns of (stale commands) in `counters`."""

    def deliver(self, message: BaseModel) -> None:
        """A message on the one subscription, as Zenoh's thread would queue it."""
        if len(self.inbox) == self.inbox.maxlen:
            self.counters.add(f"{keys.DRIVE_OUT}.dropped")
        self.inbox.append(message)

    def spin_once(self, timeout: float) -> bool:
        if self.inbox:
            self.handler(self.inbox.popleft())
            return True
        time.sleep(timeout)  # nothing can arrive meanwhile: input comes from the sim's own thread
        return False

    def spin_until(self, deadline_monotonic: float) -> None:
        now = time.monotonic()
        if self._worked_from is not None:
            self.work_s[self.steps_done()] = now - self._worked_from
        if now > deadline_monotonic:
            self.late_steps += 1
        while self.running:
            remaining = deadline_monotonic - time.monotonic()
            if remaining <= 0:
                break
            self.spin_once(min(remaining, SPIN_SLICE_S))
        self._worked_from = time.monotonic()
