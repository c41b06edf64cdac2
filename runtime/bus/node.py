"""A service's connection to the bus (see docs/concepts/nodes.md for how it handles messages): typed
publishers and subscribers, queryables, liveliness, health, the lockstep clock's accounts, and close."""
from __future__ import annotations

import logging
import os
import socket
import threading
import time
from functools import partial
from typing import Callable, TypeVar

import zenoh
from pydantic import BaseModel

from runtime import access, keys
from runtime.bus.config import BusConfig
from runtime.bus.counters import Counters
from runtime.bus.inbox import Inbox, Source
from runtime.bus.publisher import Handling, TypedPublisher
from runtime.bus.shutdown import Shutdown
from runtime.session import open_session, zenoh_config
from schemas import LoopAck, NodeHealth, WireError, decode, encode
from schemas.wire import media_type

M = TypeVar("M", bound=BaseModel)
T = TypeVar("T")
HOST = socket.gethostname()  # in each node's health report (racecar nodes)
QUERY_DEPTH = 16  # queries kept per queryable while the node is busy
CONTROL_PRIORITY = zenoh.Priority.INTERACTIVE_HIGH  # the control loop's keys (keys.CONTROL_LOOP)
HEALTH_PERIOD_S = 1.0  # wall seconds between NodeHealth messages (and checks of the router link)
WARN_EVERY_S = 5.0  # repeated warnings of one kind are folded into one line this often


class Node:
    """A service's connection to the bus. Build it, declare what it uses, then
    `spin()` until SIGINT/SIGTERM; `close()` (or the context manager) releases
    everything and closes the session, which a process must do to exit."""

    def __init__(self, name: str, bus: BusConfig, shutdown: Shutdown | None = None, health: bool = True) -> None:
        """`health=False` for a tool (monitor, teleop): it reports no NodeHealth, being no part of the car."""
        self.name = name
        self.bus = bus
        self.log = logging.getLogger(name)
        self.shutdown = shutdown or Shutdown()
        self.counters = Counters()
        self._inbox = Inbox(self.counters)
        # The node's turn to run its code: its own thread holds it except while it waits for input in
        # spin_once, and lends it then to the Zenoh thread that brings a message (_handle_now).
        self._turn = threading.Lock()
        self._turn.acquire()
        self.publish_ns = 0  # time the node's thread spent publishing, for the handlers' timings
        self.handling: Handling | None = None  # the handler running now, if any
        self._warned: dict[str, float] = {}
        self._warn_lock = threading.Lock()
        self._declared: list = []
        role = bus.role or name
        auth, tls = access.client_credentials(bus.credentials, role) if bus.credentials else (None, None)
        config = zenoh_config(bus.mode, connect=bus.connect, base_file=bus.zenoh_config, auth=auth, tls=tls)
        self.user = auth["user"] if auth else None  # whom the router knows this node as
        self.session = open_session(config, bus.open_timeout_s, bus.connect, self.user,
                                    lambda: self.shutdown.requested)
        self._subscribed: list[str] = []  # relative keys, for the loop's accounts (LoopAck)
        self._published: list[str] = []
        self._loop_names: tuple[str, ...] | None = None  # the counters loop_counts() reads, in its order
        self._health = self.publisher(keys.HEALTH.format(service=name), NodeHealth) if health else None
        self.incarnation = os.urandom(8).hex()
        # Called with the turn held after every item handled, its counters counted (the lockstep sim's
        # check of its barrier, which then `wake()`s its own thread).
        self.on_handled: Callable[[], None] | None = None
        self._ack_pub: zenoh.Publisher | None = None
        self._ack_listening = False  # a lockstep sim runs (keys.LOCKSTEP_ACTIVE): account after every input
        self._ack_due = False  # one account owed now (the sim has just appeared)
        self.lockstep = False  # set by a lockstep sim: it sends everything reliably
        self._home_thread: int | None = None  # the node's own thread (spin_once's)
        if health:  # a car's node takes part in the control loop; a tool does not
            self._declare_loop_ack()
        self._next_health = 0.0
        self.router_connected = True  # open_session succeeded, so a router (or peer) answered
        self._token: zenoh.LivelinessToken | None = None
        self._closed = False

    def __enter__(self) -> "Node":
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # the lockstep clock's accounts
    def _declare_loop_ack(self) -> None:
        """Account for this node's traffic while a lockstep sim runs: its liveliness token says so (a
        tool subscribed to `**` does not: it would otherwise switch the car's sends to BLOCK)."""
        zpub = self.session.declare_publisher(self.key(keys.LOOP_ACK.format(service=self.name)),
                                              encoding=zenoh.Encoding(media_type(LoopAck)),
                                              priority=CONTROL_PRIORITY, express=True,
                                              congestion_control=zenoh.CongestionControl.BLOCK)
        self._ack_pub = zpub

        def on_lockstep(sample: zenoh.Sample) -> None:  # a Zenoh thread: flags only
            if self._ack_pub is not None:
                self._ack_due = self._ack_listening = sample.kind == zenoh.SampleKind.PUT

        self._declared.append(zpub)
        self._declared.append(self.session.liveliness().declare_subscriber(
            self.key(keys.LOCKSTEP_ACTIVE), on_lockstep, history=True))

    def announce_lockstep(self, prefix: str = "") -> zenoh.LivelinessToken:
        """The lockstep sim's token (keys.LOCKSTEP_ACTIVE): while it is there the loop's nodes account.
        `prefix`: a fleet sim's car (`car1/`), whose stack listens under its own namespace."""
        token = self.session.liveliness().declare_token(self.key(prefix + keys.LOCKSTEP_ACTIVE))
        self._declared.append(token)
        return token

    def stop_loop_acks(self) -> None:
        """For the node that reads the accounts (the sim): it owes none itself."""
        self._ack_listening = self._ack_due = False
        self._ack_pub = None

    def loop_counts(self) -> tuple[dict[str, int], dict[str, int]]:
        """(sent, consumed): messages published per key and, per subscribed key, messages handled,
        rejected or dropped, since this node started (what a LoopAck carries)."""
        published, subscribed = self._published, self._subscribed
        if self._loop_names is None or len(self._loop_names) != len(published) + 3 * len(subscribed):
            self._loop_names = (*(f"{key}.sent" for key in published),
                                *(f"{key}.{fate}" for key in subscribed for fate in ("handled", "invalid", "dropped")))
        values = self.counters.values(self._loop_names)
        n = len(published)
        sent = dict(zip(published, values[:n]))
        consumed = {key: values[n + 3 * i] + values[n + 3 * i + 1] + values[n + 3 * i + 2]
                    for i, key in enumerate(subscribed)}
        return sent, consumed

    def _send_loop_ack(self) -> None:
        """With the turn held (nothing half handled): this node's accounts, to the lockstep sim."""
        pub = self._ack_pub
        if pub is None:
            return
        self._ack_due = False
        sent, consumed = self.loop_counts()
        pub.put(encode(LoopAck(service=self.name, incarnation=self.incarnation, sent=sent, consumed=consumed)))

    def wake(self) -> None:
        """End the node thread's wait in spin_once now, from any thread (a handler run on Zenoh's)."""
        self._inbox.wake()

    # keys
    def key(self, relative: str) -> str:
        """`relative` under this node's namespace, the key expression on the bus."""
        return f"{self.bus.namespace}/{relative}" if self.bus.namespace else relative

    # declarations
    def publisher(self, key: str, model: type[M], *, priority: zenoh.Priority | None = None) -> TypedPublisher[M]:
        """A typed publisher; the control loop's keys default to a higher priority (keys.CONTROL_LOOP)."""
        if priority is None:
            priority = CONTROL_PRIORITY if key in keys.CONTROL_LOOP else zenoh.Priority.DATA
        full, encoding = self.key(key), zenoh.Encoding(media_type(model))
        zpub = self.session.declare_publisher(full, encoding=encoding, priority=priority, express=True)
        reliable = self.session.declare_publisher(full, encoding=encoding, priority=priority, express=True,
                                                  congestion_control=zenoh.CongestionControl.BLOCK)
        self._declared += [zpub, reliable]
        self._published.append(key)
        return TypedPublisher(self, key, model, zpub, reliable)

    @property
    def reliable(self) -> bool:
        """Whether this node's messages are sent with congestion control BLOCK rather than DROP: while a
        lockstep sim runs (or it is one), where a message lost to a full queue is an experiment gone
        wrong; never in real time, where a publisher stalled on a frozen peer would stall the car."""
        return self._ack_listening or self.lockstep



    def subscribe(self, key: str, model: type[M], handler: Callable[[M], None], depth: int = 1) -> None:
        """Call `handler(message)` on the node thread for each valid message.
        `depth` is how many unprocessed messages are kept (1: only the newest,
        right for sensor data). Invalid payloads are logged and counted."""
        self.subscribe_decoded(key, partial(decode, model), handler, depth)

    def subscribe_decoded(self, key: str, decode: Callable[[bytes], T], handler: Callable[[T], None],
                          depth: int = 1, on_sample: Callable[[str, bytes], None] | None = None) -> None:
        """`subscribe` with the payload's decoder given: ours (schemas.decode), or a ROS 2 car's CDR.
        `decode(payload)` runs on Zenoh's thread and raises ValueError (WireError is one) for a bad
        payload, which is logged and counted (`<key>.invalid`); `on_sample(key, payload)` first sees
        every payload raw."""
        received, decode_ns = f"{key}.received", f"{key}.decode_ns"
        queue_ns, handle_ns, publish_ns, handled = (f"{key}.queue_ns", f"{key}.handle_ns", f"{key}.publish_ns",
                                                    f"{key}.handled")
        handle_cpu_ns = f"{key}.handle_cpu_ns"

        def on_zenoh(sample: zenoh.Sample) -> None:  # a Zenoh thread: decode, count, queue
            start = time.perf_counter_ns()
            payload = sample.payload.to_bytes()
            if on_sample is not None:
                on_sample(key, payload)
            try:
                message = decode(payload)
            except ValueError as exc:
                self.invalid(key, f"dropped payload on {self.key(key)}: {exc}")
                return
            decoded = time.perf_counter_ns()
            self.counters.add_all((received, 1), (decode_ns, decoded - start))
            if not self._handle_now(source, (message, decoded)):
                self._inbox.push(source, (message, decoded))

        def dispatch(item: tuple[T, int]) -> None:  # the node's thread
            message, queued = item
            start, cpu_start = time.perf_counter_ns(), time.thread_time_ns()
            published = self.publish_ns
            self.handling = Handling(threading.get_ident(), key, start, published)
            try:
                handler(message)
            finally:
                self.handling = None
                done, cpu_done = time.perf_counter_ns(), time.thread_time_ns()
                self.counters.add_all((handled, 1), (queue_ns, start - queued), (handle_ns, done - start),
                                      (publish_ns, self.publish_ns - published), (handle_cpu_ns, cpu_done - cpu_start))

        source = Source(key, depth, dispatch)
        self._declared.append(self.session.declare_subscriber(self.key(key), on_zenoh))
        self._subscribed.append(key)

    def tap(self, key: str, on_payload: Callable[[bytes], None]) -> None:
        """Every payload on `key` (relative), raw, on Zenoh's thread: for checks, not for handling."""
        self._declared.append(self.session.declare_subscriber(
            self.key(key), lambda sample: on_payload(sample.payload.to_bytes())))

    def raw_publisher(self, key: str, encoding: str) -> zenoh.Publisher:
        """A publisher of bytes already encoded (a ROS 2 car's CDR) on `key` (relative), at the
        control loop's priority; `put(payload, attachment=...)` on it directly."""
        zpub = self.session.declare_publisher(self.key(key), encoding=zenoh.Encoding(encoding),
                                              priority=CONTROL_PRIORITY, express=True)
        self._declared.append(zpub)
        return zpub

    def queryable(self, key: str, request: type[M] | None, handler: Callable[..., BaseModel],
                  on_error: Callable[[str], BaseModel], optional: bool = False) -> None:
        """Answer queries on `key` on the node thread: `handler(message)` (or
        `handler()` when `request` is None; `handler(None)` for an empty payload
        when `optional`) returns the reply. An invalid payload, or a
        ValueError/KeyError from the handler, is answered with `on_error(text)`
        and counted; the node carries on."""

        def dispatch(query: object) -> None:
            payload = query.payload.to_bytes() if query.payload is not None else b""  # type: ignore[attr-defined]
            try:
                if request is None:
                    if payload:
                        raise WireError(f"{self.key(key)} takes no payload, got {len(payload)} bytes")
                    reply = handler()
                elif optional and not payload:
                    reply = handler(None)
                else:
                    reply = handler(decode(request, payload))
            except (WireError, ValueError, KeyError) as exc:
                self.invalid(key, f"refused query on {self.key(key)}: {exc}")
                reply = on_error(str(exc).strip("'\""))
            query.reply(query.key_expr, encode(reply))  # type: ignore[attr-defined]
            self.counters.add(f"{key}.queries")

        source = Source(key, QUERY_DEPTH, dispatch)
        queryable = self.session.declare_queryable(self.key(key), lambda query: self._inbox.push(source, query))
        self._declared.append(queryable)

    def ask(self, key: str, request: BaseModel | None, reply_type: type[M], timeout_s: float) -> M | None:
        """Query `key` (relative) with `request` (None: no payload); the first good reply, decoded, or
        None if nothing answered within `timeout_s` (no such queryable, or the router forbids asking).
        WireError if the reply is not a `reply_type`. Blocks: not for a handler."""
        payload = encode(request) if request is not None else None
        for reply in self.session.get(self.key(key), payload=payload, timeout=timeout_s):
            if reply.ok is not None:
                return decode(reply_type, reply.ok.payload.to_bytes())
        return None

    def announce(self) -> None:
        """Declare this node's liveliness token: call once its subscriptions
        exist, so whoever waits on `alive/<name>` knows the node is listening."""
        self._token = self.session.liveliness().declare_token(self.key(keys.ALIVE.format(service=self.name)))

    def announce_as(self, prefix: str) -> None:
        """A liveliness token under `prefix` too (a fleet sim's car, `car1/`): its stack's tools, under their
        namespace, see this node as theirs."""
        self._declared.append(self.session.liveliness().declare_token(
            self.key(prefix + keys.ALIVE.format(service=self.name))))

    # running
    @property
    def running(self) -> bool:
        """Whether no shutdown has been asked for yet."""
        return not self.shutdown.requested

    def spin_once(self, timeout: float) -> bool:
        """Handle at most one pending item, waiting up to `timeout` s for one. While it waits,
        a message that comes is handled at once on the Zenoh thread that brought it."""
        self._home_thread = threading.get_ident()
        self._publish_health()
        if self._ack_due and not self._inbox.ready():
            self._send_loop_ack()
        self._turn.release()
        try:
            popped = self._inbox.pop(timeout)
        finally:
            self._turn.acquire()  # after a handler running on a Zenoh thread meanwhile, if any
        if popped is None:
            return False
        source, item = popped
        try:
            self._dispatch(source, item)
        finally:
            self._inbox.done(source)
        return True

    def spin_until(self, deadline_monotonic: float) -> None:
        """Handle items until the monotonic deadline (or shutdown); past it already (a loop behind
        its schedule), still the items waiting now, so a late loop reads its newest input."""
        while self.running:
            remaining = deadline_monotonic - time.monotonic()
            if remaining <= 0:
                for _ in range(self._inbox.ready()):
                    self.spin_once(0.0)
                return
            self.spin_once(min(remaining, 0.05))

    def _handle_now(self, source: Source, item: object) -> bool:
        """On a Zenoh thread: handle the item here and now if the node's thread is only waiting
        for input (its turn is free) and no older item of any source is waiting or being handled;
        else False, and it goes to the inbox. Saves waking the node's thread (the inbox's
        hand-off, a thread switch, is the larger part of a hop's cost on a loaded 2-core machine:
        benchmarks/pipeline.py). Never blocks: the turn is tried, not waited for."""
        if not self._inbox.idle() or not self._turn.acquire(blocking=False):
            return False
        try:
            if not self._inbox.idle():  # the node's thread popped an item meanwhile
                return False
            self._dispatch(source, item)
            return True
        finally:
            self._turn.release()

    def _dispatch(self, source: Source, item: object) -> None:
        try:
            source.dispatch(item)
        except Exception:  # a bug in a handler must not take the car's node down
            self.counters.add(f"{source.label}.handler_errors")
            self.log.exception("handler for %s failed", self.key(source.label))
        if self._ack_listening:
            if threading.get_ident() != self._home_thread:
                # Handled on a Zenoh thread: the node's thread accounts once it has the turn back, by when
                # the rest of the burst this came in (the sim's clock, scan, odometry) is handled too.
                self._ack_due = True
                self._inbox.wake()
            elif not self._inbox.ready():  # all it had is handled: tell the sim
                self._send_loop_ack()
        if self.on_handled is not None:
            self.on_handled()

    def spin(self) -> None:
        """Handle items until SIGINT/SIGTERM (or `shutdown.request()`)."""
        self.log.info("running")
        while self.running:
            self.spin_once(0.05)

    def invalid(self, key: str, text: str) -> None:
        """Count and log (rate-limited) a rejected payload or query on `key`; any thread."""
        self.counters.add(f"{key}.invalid")
        self.warn(f"{key}.invalid", text)

    def warn(self, kind: str, text: str) -> None:
        """Log a warning, at most once per WARN_EVERY_S per kind, with a count; any thread."""
        now = time.monotonic()
        with self._warn_lock:
            due = now - self._warned.get(kind, -WARN_EVERY_S) >= WARN_EVERY_S
            if due:
                self._warned[kind] = now
        if due:
            self.log.warning("%s (seen %d times)", text, self.counters[kind] or 1)

    def _publish_health(self) -> None:
        now = time.monotonic()
        if self._health is not None and now >= self._next_health:
            self._next_health = now + HEALTH_PERIOD_S
            self._check_router()
            self._health.put(NodeHealth(service=self.name, wall_time=time.time(), counters=self.counters.snapshot(),
                                        role=self.user, host=HOST, pid=os.getpid(),
                                        publishes=list(self._published), subscribes=list(self._subscribed)))
            self._ack_due = self._ack_listening  # the accounts again, in case one was lost

    def _check_router(self) -> None:
        """Log losing and regaining the router once each; Zenoh reconnects by itself
        (RECONNECT_RETRY) and restores this node's declarations."""
        if self.bus.mode != "client":
            return
        connected = bool(self.session.info.routers_zid())
        if connected != self.router_connected:
            self.router_connected = connected
            if connected:
                self.log.info("router back: reconnected")
            else:
                self.counters.add("router.lost")
                self.log.warning("lost the router; reconnecting in the background")

    def close(self) -> None:
        """Undeclare what the node declared and close its session; once, later calls do nothing."""
        if self._closed:
            return
        self._closed = True
        try:
            for entity in ([self._token] if self._token is not None else []) + self._declared[::-1]:
                try:
                    entity.undeclare()
                except Exception as exc:  # noqa: BLE001 - e.g. "Already borrowed": in use on a Zenoh thread
                    # The session's close undeclares it anyway; one refusal must not leave the session open,
                    # which would hang the process at exit.
                    self.counters.add("close.undeclare_failed")
                    self.log.warning("at close, %s refused to undeclare (%s); closing the session regardless",
                                     type(entity).__name__, exc)
        finally:
            self.session.close()
        self.log.info("closed (%s)", self.shutdown.signal_name or "done")
