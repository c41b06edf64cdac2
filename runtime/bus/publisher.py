"""A typed publisher: encodes a message once, sends it reliably or not, and times it into the node's
counters (the handler's compute before the put, per hop)."""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Generic, TypeVar

import zenoh
from pydantic import BaseModel

from schemas import encode

if TYPE_CHECKING:
    from runtime.bus.node import Node

M = TypeVar("M", bound=BaseModel)


@dataclass(frozen=True)
class Handling:
    """The handler running now: on which thread, for which subscribed key, since when (ns), and the
    node's publish_ns then (what the puts of a handler's message waited for: TypedPublisher.put)."""

    thread: int
    key: str
    start_ns: int
    published_ns: int


class TypedPublisher(Generic[M]):
    """A key's publisher of one message type, from `Node.publisher`: dropping under congestion in real time, blocking
    while the node is `reliable` (lockstep)."""

    def __init__(self, node: "Node", key: str, model: type[M], publisher: zenoh.Publisher,
                 reliable: zenoh.Publisher) -> None:
        self.key = key
        self.model = model
        self._node = node
        self._publisher = publisher  # congestion control DROP: in real time a late message is worse than none
        self._reliable = reliable  # BLOCK, while the node is `reliable` (lockstep: a lost message is a wrong run)
        self._sent, self._encode_ns, self._put_ns = f"{key}.sent", f"{key}.encode_ns", f"{key}.put_ns"

    def put(self, message: M) -> None:
        """Encode and send `message`, timing the encode, the put and (from a handler) the handler's compute before it
        into the node's counters. TypeError if it is not the key's type."""
        if not isinstance(message, self.model):
            raise TypeError(f"{self.key} carries {self.model.__name__}, not {type(message).__name__}")
        start = time.perf_counter_ns()
        payload = encode(message)
        encoded = time.perf_counter_ns()
        node = self._node
        (self._reliable if node.reliable else self._publisher).put(payload)
        done = time.perf_counter_ns()
        timings = [(self._sent, 1), (self._encode_ns, encoded - start), (self._put_ns, done - encoded)]
        handling = node.handling  # read once: another thread's handler may end meanwhile
        if handling is not None and handling.thread == threading.get_ident():  # this handler's put
            hop = f"{handling.key}->{self.key}"
            timings += [(f"{hop}.computed", 1),
                        (f"{hop}.compute_ns", start - handling.start_ns - (node.publish_ns - handling.published_ns))]
        node.counters.add_all(*timings)
        node.publish_ns += done - start
