"""Issue 9, the bad-input barrage: while the car drives the U-course, every key
a service subscribes to and every queryable it answers gets 10,000 bad payloads
(random bytes, valid JSON of the wrong schema, NaN/inf in the float fields,
10^6-element arrays, deeply nested JSON, empty payloads), generated with
Hypothesis (bad_payloads.py). Nothing may crash, every rejection must be counted
in health/<service>, memory must stay bounded, and the sim's ground truth must
show the car kept following the wall."""
from __future__ import annotations

import threading
import time
from collections import Counter, deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import bad_payloads as bad
import numpy as np
import zenoh
from pydantic import BaseModel

from racecar.stack.launch import SERVICES
from runtime import access, keys
from runtime.params import WallFollowerParams, load
from schemas import LaserScan, VehicleState, WireError, decode

MESSAGES_PER_TARGET = 10_000
BIG_ARRAYS_PER_TARGET = 5  # 2 to 5 MB each: a few, not 10,000
# And on `scan`: scans as large as LaserScan's size limit allows with every range invalid (~85,000 of
# them): one validation error per beam cost 0.2 s of CPU each until `ranges` got a max_length; 40 ms now.
FULL_SCANS_OF_BAD_BEAMS = 5
POOL_SIZE = 200  # payloads drawn per kind (and message type), cycled to reach MESSAGES_PER_TARGET
QUERIES_IN_FLIGHT = 8  # per queryable: below the bus's QUERY_DEPTH (16), so the node sheds none
QUERY_TIMEOUT_S = 30.0
PRE_DRIVE_S = 2.0  # sim seconds driven before the barrage
EVENT_TIMEOUT_S = 60.0
BARRAGE_TIMEOUT_S = 120.0
# Measured on the 2-core machine (10 runs): the barrage leaves each service 45 to 79 MB larger than
# before, and repeating it 3 more times on the same stack adds at most 8 MB: a high-water mark of the
# allocator (multi-megabyte payloads are copied out of Zenoh before they are refused), not growth. A
# queue holding the payloads (7 KB on average) would add 70 MB per key of every round, unbounded.
RSS_GROWTH_BOUND_MB = 150.0  # the safety controller compiles its sweep kernel (runtime/swept.py, about 50 MB,
                             # once) at the first sweep that reaches a return, which may come during the barrage
# Of the distance the commanded speed covers in the barrage window (measured 0.85 to 0.97 with 90,000
# payloads; 0.78 to 0.9 since perception takes odom and the follower mux/status too: 100,000 payloads,
# each odom one decoded twice). The window is as long as the queries take (about 13 s); the payloads go out in its
# first 2 s, and in that burst the mux's safety lock engages in every run, sometimes safety's "no
# scan" fail-safe too, and the car spends 0.4 to 2.4 s below half speed. Alone (no queries) the burst
# stops the car outright (progress 0.3 to 0.7 over 3 s); sent at Priority.BACKGROUND it barely slows
# it: the valid messages wait behind the bad ones in Zenoh's queues. This average does not fail on that.
MIN_PROGRESS = 0.65
MAX_MEAN_ABS_ERROR_M = 0.1
MAX_STRAIGHT_ERROR_M = 0.3
WALL_SIDE = -1  # the stack's default: the right wall of u_course, from its "right" start
FOLLOWER = load(WallFollowerParams)


# ------------------------------------------------------------------ targets
def subscriptions() -> dict[str, tuple[str, ...]]:
    """Every subscribed key and who subscribes to it: the services' grants (runtime/access.py,
    the mux's inputs and locks from mux.yaml), which the router enforces on what they declare."""
    table = access.grants()
    # a service's own health report is granted to its container's health check, not heard by the node
    subscribed = {service: tuple(k for k in table[service].subscribes if k != keys.HEALTH.format(service=service))
                  for service in access.SERVICES}
    by_key: dict[str, list[str]] = {}
    for service, service_keys in subscribed.items():
        for key in service_keys:
            if "*" not in key:  # nobody publishes on a wildcard (the lockstep sim's accounts, lockstep/*)
                by_key.setdefault(key, []).append(service)
    return {key: tuple(services) for key, services in by_key.items()}


QUERYABLES = {keys.SIM_PAUSE: "sim", keys.SIM_RESUME: "sim", keys.SIM_RESET: "sim",
              keys.SIM_OBSTACLE_ADD: "sim", keys.SIM_OBSTACLE_REMOVE: "sim", keys.FOLLOWER_PARAMS: "wall_follower"}
# An empty query is a legitimate request here (pause, resume, read the parameters): not bad input.
EMPTY_IS_A_REQUEST = {keys.SIM_PAUSE, keys.SIM_RESUME, keys.FOLLOWER_PARAMS}
INFO = {info.key: info for info in keys.KEYS}


@dataclass
class Target:
    key: str
    model: type[BaseModel] | None  # what the key carries; for a queryable its request (None: no payload)
    services: tuple[str, ...]  # the subscribers, or the one service answering the queries
    query: bool
    payloads: list[bytes]

    @property
    def reply(self) -> type[BaseModel]:
        return INFO[self.key].reply


def target_models() -> dict[str, tuple[type[BaseModel] | None, tuple[str, ...], bool]]:
    """key -> (message type, services, is a queryable)."""
    targets = {key: (keys.message_type(key), services, False) for key, services in subscriptions().items()}
    targets.update({key: (INFO[key].message, (service,), True) for key, service in QUERYABLES.items()})
    return targets


def interleaved(streams: list[list[bytes]], count: int) -> list[bytes]:
    """`count` payloads taking each stream in turn, each cycled."""
    return [streams[i % len(streams)][(i // len(streams)) % len(streams[i % len(streams)])] for i in range(count)]


def barrage_targets() -> list[Target]:
    """MESSAGES_PER_TARGET payloads per target: random bytes, deeply nested JSON, valid JSON of the
    wrong schema, non-finite floats and (where it is not a request) empty payloads, interleaved, with
    BIG_ARRAYS_PER_TARGET 10^6-element arrays (and FULL_SCANS_OF_BAD_BEAMS on a scan key) spread
    among them. Keys of one message type share their pools."""
    any_key = [bad.draw_pool(strategy(), POOL_SIZE) for strategy in bad.ANY_KEY.values()]
    pools: dict[object, list[list[bytes]]] = {}
    large: dict[object, list[bytes]] = {}
    targets = []
    for key, (model, services, query) in target_models().items():
        if model not in pools:
            pools[model] = [[p for p in pool if bad.is_invalid(model, p)] for pool in any_key] + [
                bad.draw_pool(strategy(model), POOL_SIZE) for strategy in bad.PER_TYPE.values()]
            specs = bad.draw_pool(bad.big_arrays(model), 4 * BIG_ARRAYS_PER_TARGET)[:BIG_ARRAYS_PER_TARGET]
            large[model] = [bad.big_array(spec) for spec in specs]
            if model is LaserScan:
                specs = bad.draw_pool(bad.one_error_per_element(model), FULL_SCANS_OF_BAD_BEAMS)
                large[model] += [bad.largest_under(specs[i % len(specs)], LaserScan.max_payload_bytes)
                                 for i in range(FULL_SCANS_OF_BAD_BEAMS)]
        streams = pools[model] + ([] if key in EMPTY_IS_A_REQUEST else [[b""]])
        payloads = interleaved(streams, MESSAGES_PER_TARGET - len(large[model]))
        step = MESSAGES_PER_TARGET // len(large[model])
        for n, payload in enumerate(large[model]):
            payloads.insert(n * step + step // 2, payload)
        assert len(payloads) == MESSAGES_PER_TARGET
        assert all(bad.is_invalid(model, p) for p in set(payloads))
        targets.append(Target(key, model, services, query, payloads))
    return targets


# ------------------------------------------------------------------ senders
class Barrage:
    """Publishes every subscription target's payloads (interleaved across keys, BLOCK: nothing is
    shed in transport) and sends every queryable target's as queries (QUERIES_IN_FLIGHT each, drained
    in order), on two threads."""

    def __init__(self, session: zenoh.Session, node_key: Callable[[str], str], targets: list[Target]) -> None:
        self.session = session
        self.node_key = node_key
        self.topics = [t for t in targets if not t.query]
        self.queries = [t for t in targets if t.query]
        self.published = {t.key: 0 for t in self.topics}
        self.asked = {t.key: 0 for t in self.queries}
        self.refused = {t.key: 0 for t in self.queries}  # replies with ok=False
        self.unexpected: dict[str, list[str]] = {t.key: [] for t in self.queries}  # any other reply
        self.errors: list[BaseException] = []
        self.durations: dict[str, float] = {}
        self._threads = [threading.Thread(target=self._guard, args=(self._publish,), daemon=True),
                         threading.Thread(target=self._guard, args=(self._ask,), daemon=True)]

    def run(self, timeout_s: float) -> None:
        for thread in self._threads:
            thread.start()
        deadline = time.monotonic() + timeout_s
        for thread in self._threads:
            thread.join(max(0.0, deadline - time.monotonic()))
        if self.errors:
            raise self.errors[0]
        assert not any(t.is_alive() for t in self._threads), f"the barrage took over {timeout_s} s"

    def _guard(self, work: Callable[[], None]) -> None:
        started = time.monotonic()
        try:
            work()
        except BaseException as exc:  # re-raised by run() on the test's thread
            self.errors.append(exc)
        self.durations[work.__name__.strip("_")] = round(time.monotonic() - started, 1)

    def _publish(self) -> None:
        publishers = [(t, self.session.declare_publisher(
            self.node_key(t.key), congestion_control=zenoh.CongestionControl.BLOCK,
            allowed_destination=zenoh.Locality.REMOTE))  # not to the monitor's own subscriptions
            for t in self.topics]
        try:
            for i in range(max((len(t.payloads) for t in self.topics), default=0)):
                for target, publisher in publishers:
                    if i < len(target.payloads):
                        publisher.put(target.payloads[i])
                        self.published[target.key] += 1
        finally:
            for _, publisher in publishers:
                publisher.undeclare()

    def _ask(self) -> None:
        in_flight: dict[str, deque] = {t.key: deque() for t in self.queries}
        for i in range(max((len(t.payloads) for t in self.queries), default=0)):
            for target in self.queries:
                if i >= len(target.payloads):
                    continue
                pending = in_flight[target.key]
                if len(pending) >= QUERIES_IN_FLIGHT:
                    self._drain(target, pending.popleft())
                pending.append(self.session.get(self.node_key(target.key), payload=target.payloads[i],
                                                timeout=QUERY_TIMEOUT_S))
                self.asked[target.key] += 1
        for target in self.queries:
            while in_flight[target.key]:
                self._drain(target, in_flight[target.key].popleft())

    def _drain(self, target: Target, replies: zenoh.Handler) -> None:
        for reply in replies:
            if reply.ok is None:
                self.unexpected[target.key].append(f"error reply: {reply.err.payload.to_bytes()[:200]!r}")
                continue
            try:
                answer = decode(target.reply, reply.ok.payload.to_bytes())
            except WireError as exc:
                self.unexpected[target.key].append(str(exc))
                continue
            if answer.ok:
                self.unexpected[target.key].append(f"accepted: {answer.message}")
            else:
                self.refused[target.key] += 1


# ---------------------------------------------------------------- measuring
def memory_mb(pid: int) -> tuple[float, float]:
    """(VmRSS, VmHWM) of a process, MB: resident now, and its peak."""
    fields = dict(line.split(":", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines())
    return int(fields["VmRSS"].split()[0]) / 1024, int(fields["VmHWM"].split()[0]) / 1024


def straight(state: VehicleState) -> bool:
    """In one of u_course's two long corridors, away from the turns (x > 12) and the closed end (x = 0)."""
    return 2.0 <= state.x <= 11.0 and (state.y < 2.5 or state.y > 3.5)


def expected_invalid(targets: list[Target]) -> dict[str, dict[str, int]]:
    """service -> {"<key>.invalid": payloads sent to it on that key}."""
    expected: dict[str, dict[str, int]] = {s: {} for s in SERVICES}
    for target in targets:
        for service in target.services:
            expected[service][f"{target.key}.invalid"] = len(target.payloads)
    return expected


@dataclass
class Outcome:
    targets: list[Target]
    sender: Barrage
    barrage_s: float
    counted_s: float
    counters: dict[str, dict[str, int]]
    memory_before: dict[str, tuple[float, float]]
    memory_after: dict[str, tuple[float, float]]
    dead: dict[str, int]
    states: list[VehicleState]  # ground truth from the barrage's start until all of it was counted
    collided: list[VehicleState]  # any collision, at any time
    mux: Counter
    stops: Counter


def run_barrage(stack_factory, targets: list[Target]) -> Outcome:
    """Drive, send the barrage, wait until health/<service> counts all of it: the ground truth of
    that window, and the measurements."""
    expected = expected_invalid(targets)
    with stack_factory() as (stack, mon):
        mon.wait_for(lambda: mon.states and mon.states[-1].stamp >= PRE_DRIVE_S, EVENT_TIMEOUT_S,
                     f"{PRE_DRIVE_S} s of driving")
        pids = {name: stack.processes[name].pid for name in SERVICES}
        memory_before = {name: memory_mb(pid) for name, pid in pids.items()}
        first = mon.latest_state()
        started = time.monotonic()
        sender = Barrage(mon.node.session, mon.node.key, targets)
        sender.run(BARRAGE_TIMEOUT_S)
        barrage_s = time.monotonic() - started

        def counted() -> bool:
            return all(service in mon.health
                       and all(mon.health[service].counters.get(name, 0) >= count for name, count in want.items())
                       for service, want in expected.items())

        try:
            mon.wait_for(counted, EVENT_TIMEOUT_S, "health/<service> to count the whole barrage")
        except TimeoutError:
            short = {service: {name: (mon.health[service].counters.get(name, 0) if service in mon.health else None,
                                      count) for name, count in want.items()} for service, want in expected.items()}
            raise AssertionError(f"(counted, sent) after {EVENT_TIMEOUT_S} s: {short}; dead: {stack.dead()}; "
                                 f"replies: {sender.refused}, unexpected: "
                                 f"{ {k: v[:3] for k, v in sender.unexpected.items() if v} }") from None
        counted_s = time.monotonic() - started
        counters = {service: dict(mon.health[service].counters) for service in SERVICES}
        memory_after = {name: memory_mb(pid) for name, pid in pids.items()}
        last = mon.latest_state()
        dead = stack.dead()
        states = [s for s in mon.states if first.stamp <= s.stamp <= last.stamp]
        collided = [s for s in mon.states if s.collided]
        mux = Counter((m.active, *m.locked) for m in mon.mux if first.stamp <= m.stamp <= last.stamp)
        stops = Counter(s.reason.split(":")[0].split(" for ")[0] for s in mon.safety
                        if s.engaged and first.stamp <= s.stamp <= last.stamp)
    return Outcome(targets, sender, barrage_s, counted_s, counters, memory_before, memory_after, dead,
                   states, collided, mux, stops)


def wall_errors(states: list[VehicleState], where: Callable[[VehicleState], bool] = lambda _s: True) -> np.ndarray:
    return np.array([s.wall_distance(WALL_SIDE) - FOLLOWER.desired_distance for s in states
                     if where(s) and s.wall_distance(WALL_SIDE) is not None])


def report(outcome: Outcome) -> None:
    sender, counters = outcome.sender, outcome.counters
    sizes = [len(p) for t in outcome.targets for p in t.payloads]
    print(f"\n{len(outcome.targets)} targets, {sum(sizes)} payloads ({sum(sizes) / 1e6:.0f} MB); "
          f"sent in {outcome.barrage_s:.1f} s ({sender.durations}), all counted after {outcome.counted_s:.1f} s")
    for target in outcome.targets:
        if target.query:
            service = counters[target.services[0]]
            print(f"  query {target.key:21s} asked {sender.asked[target.key]:5d}, refused "
                  f"{sender.refused[target.key]:5d}; {target.services[0]}: {service.get(f'{target.key}.invalid')}"
                  f" invalid, {service.get(f'{target.key}.queries')} answered")
        else:
            print(f"  topic {target.key:21s} sent  {sender.published[target.key]:5d}; " + "; ".join(
                f"{s}: {counters[s].get(f'{target.key}.invalid')} invalid, "
                f"{counters[s].get(f'{target.key}.received', 0)} valid, "
                f"{counters[s].get(f'{target.key}.dropped', 0)} shed" for s in target.services))
    for name in SERVICES:
        (rss0, peak0), (rss1, peak1) = outcome.memory_before[name], outcome.memory_after[name]
        print(f"  {name:14s} RSS {rss0:6.1f} -> {rss1:6.1f} MB ({rss1 - rss0:+6.1f}); "
              f"peak {peak0:6.1f} -> {peak1:6.1f}")
    states = outcome.states
    first, last = states[0], states[-1]
    errors, straight_errors = np.abs(wall_errors(states)), np.abs(wall_errors(states, straight))
    slow_s = sum(b.stamp - a.stamp for a, b in zip(states, states[1:]) if a.speed < 0.5 * FOLLOWER.velocity)
    print(f"  car: {last.distance_driven - first.distance_driven:.2f} m in {last.stamp - first.stamp:.2f} sim s "
          f"({slow_s:.2f} s of it below half speed) "
          f"from ({first.x:.1f}, {first.y:.1f}) to ({last.x:.1f}, {last.y:.1f}); wall error mean abs "
          f"{errors.mean() if errors.size else float('nan'):.4f} m, max abs "
          f"{errors.max() if errors.size else float('nan'):.3f} m, in the straights "
          f"{straight_errors.max() if straight_errors.size else float('nan'):.3f} m")
    print(f"  mux outputs by (input, locks): {dict(outcome.mux)}; safety stops: {dict(outcome.stops)}")


def check(outcome: Outcome) -> None:
    sender, counters = outcome.sender, outcome.counters
    assert not outcome.dead, f"processes died during the barrage: {outcome.dead}"
    for target in outcome.targets:
        if target.query:
            assert sender.asked[target.key] == len(target.payloads)
            assert not sender.unexpected[target.key], (target.key, sender.unexpected[target.key][:5])
            assert sender.refused[target.key] == len(target.payloads), target.key
        else:
            assert sender.published[target.key] == len(target.payloads)
    for service, want in expected_invalid(outcome.targets).items():
        got = {name: counters[service].get(name, 0) for name in want}
        assert got == want, f"{service}: counted {got}, sent {want}"
        stray = {n: c for n, c in counters[service].items()
                 if (n.endswith(".invalid") and n not in want) or n.endswith(".handler_errors")}
        assert not stray, f"{service}: {stray}"
    growth = {name: round(outcome.memory_after[name][0] - outcome.memory_before[name][0], 1) for name in SERVICES}
    assert all(g <= RSS_GROWTH_BOUND_MB for g in growth.values()), f"RSS growth (MB): {growth}"

    assert not outcome.collided, outcome.collided[0]
    states = outcome.states
    first, last = states[0], states[-1]
    assert not any(s.paused for s in states)
    driven, expected = last.distance_driven - first.distance_driven, FOLLOWER.velocity * (last.stamp - first.stamp)
    assert driven >= MIN_PROGRESS * expected, f"drove {driven:.2f} m of {expected:.2f} m"
    assert np.abs(wall_errors(states)).mean() < MAX_MEAN_ABS_ERROR_M
    straight_errors = np.abs(wall_errors(states, straight))
    assert straight_errors.size and straight_errors.max() <= MAX_STRAIGHT_ERROR_M


def test_bad_input_barrage_while_driving(stack_factory):
    outcome = run_barrage(stack_factory, barrage_targets())
    report(outcome)
    check(outcome)
