"""A refused access is visible: a client with a valid credential of a role that may not drive (wall_follower
publishes drive/nav, not drive/teleop) puts on drive/teleop; the router drops it, logs who was refused what,
and counts it in its health report (router/health, racecar/stack/router.py). An allowed put is not counted; a
router without credentials enforces nothing and says so."""
from __future__ import annotations

import threading
import time
from typing import Callable

import zenoh

from racecar.security.credentials import init
from racecar.stack.launch import Stack, StackSpec
from runtime import keys
from runtime.access import MONITOR, OPERATOR, client_credentials
from runtime.keys import ROUTER_HEALTH
from runtime.session import zenoh_config
from schemas import NodeHealth, decode
from tests.conftest import wait_until

INTRUDER = "wall_follower"  # a car's own service: authenticated, but its role may not publish drive/teleop
TIMEOUT_S = 20.0
PUT_EVERY_S = 0.05  # the intruder's pace while the test waits for its refusals to be counted
REFUSED = "acl.refused"
PAYLOAD = b'{"stamp": 0.0, "speed": 0.0, "steering_angle": 0.0, "source": "intruder"}'


class Watch:
    """Samples of one key as they come (the router's health reports, or drive/teleop), for waits with deadlines."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self.samples: list[bytes] = []
        self._cond = threading.Condition()
        self._sub = session.declare_subscriber(key, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:  # a Zenoh thread
        with self._cond:
            self.samples.append(sample.payload.to_bytes())
            self._cond.notify_all()

    def health(self) -> NodeHealth | None:
        with self._cond:
            return decode(NodeHealth, self.samples[-1]) if self.samples else None

    def wait(self, predicate: Callable[[], bool], timeout_s: float, what: str,
             meanwhile: Callable[[], None] = lambda: None) -> None:
        """Until `predicate()`; `meanwhile()` every PUT_EVERY_S while it does not hold (the intruder's next put)."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f"timed out after {timeout_s:g} s waiting for {what}; last: {self.health()}")
            meanwhile()
            with self._cond:
                self._cond.wait(min(remaining, PUT_EVERY_S))

    def close(self) -> None:
        self._sub.undeclare()


def client(stack: Stack, credentials: str, role: str) -> zenoh.Session:
    auth, tls = client_credentials(credentials, role)
    return zenoh.open(zenoh_config("client", connect=(stack.spec.endpoint,), auth=auth, tls=tls))


def counter(watch: Watch, name: str) -> int:
    report = watch.health()
    return report.counters.get(name, 0) if report is not None else 0


def test_a_refused_put_is_logged_with_who_and_counted_in_the_routers_health(tmp_path):
    credentials = str(tmp_path / "credentials")
    init(tmp_path / "credentials")
    stack = Stack(StackSpec(services=(), log_dir=tmp_path / "logs", credentials=credentials)).start()
    sessions: list[zenoh.Session] = []
    watches: list[Watch] = []
    try:
        monitor = client(stack, credentials, MONITOR)
        sessions.append(monitor)
        health = Watch(monitor, ROUTER_HEALTH)
        teleop = Watch(monitor, keys.DRIVE_TELEOP)  # a subscriber the intruder's session is told of: it sends
        watches += [health, teleop]
        health.wait(lambda: counter(health, "acl.enforced") and counter(health, "acl.watched"), TIMEOUT_S,
                    "the router's report: roles enforced, refusals watched")
        assert counter(health, REFUSED) == 0
        operator = client(stack, credentials, OPERATOR)
        intruder = client(stack, credentials, INTRUDER)
        sessions += [operator, intruder]
        # The operator may drive: its put arrives and nothing is refused.
        operator.put(keys.DRIVE_TELEOP, PAYLOAD)
        teleop.wait(lambda: len(teleop.samples) == 1, TIMEOUT_S, "the operator's command")
        # The intruder may not: its puts are dropped, each counted, until the report shows them.
        publisher = intruder.declare_publisher(keys.DRIVE_TELEOP)
        sent = []

        def put() -> None:
            publisher.put(PAYLOAD)
            sent.append(1)

        health.wait(lambda: counter(health, REFUSED) >= 1, TIMEOUT_S, "a refusal counted", meanwhile=put)
        report = health.health()
        assert report is not None and report.service == "router"
        assert report.counters[f"{REFUSED}.{INTRUDER}.put"] == report.counters[REFUSED] <= len(sent)
        assert not any(name.startswith(f"{REFUSED}.{OPERATOR}") for name in report.counters), report.counters
        assert len(teleop.samples) == 1, "an intruder's command got through"
        line = f"refused: user {INTRUDER} (role {INTRUDER}, session {intruder.info.zid()}) may not Put drive/teleop"
        wait_until(lambda: line in stack.log_text("router"), TIMEOUT_S, "the refusal in the router's log")
    finally:
        for watch in watches:
            watch.close()
        for session in sessions:
            session.close()
        codes = stack.stop()
    print("\n" + next(t for t in stack.log_text("router").splitlines() if "refused:" in t))
    assert codes == {"router": 0}, codes


def test_a_router_without_credentials_reports_no_roles_enforced(tmp_path):
    stack = Stack(StackSpec(services=(), log_dir=tmp_path)).start()
    session = watch = None
    try:
        session = zenoh.open(zenoh_config("client", connect=(stack.spec.endpoint,)))
        watch = Watch(session, ROUTER_HEALTH)
        watch.wait(lambda: watch.health() is not None, TIMEOUT_S, "the router's report")
        assert not watch.health().counters  # nothing enforced, nothing watched, nothing refused
    finally:
        if watch is not None:
            watch.close()
        if session is not None:
            session.close()
        codes = stack.stop()
    assert codes == {"router": 0}, codes
