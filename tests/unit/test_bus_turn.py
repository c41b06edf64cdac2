"""The node's turn (runtime/bus/node.py): a message that comes while the node's thread only waits in
spin_once is handled there and then on the Zenoh thread that brought it; one that comes while the
node's own code runs waits in the inbox for it; either way one handler at a time, in order.
Real Zenoh sessions in this process: a router on a free loopback port and two client nodes."""
from __future__ import annotations

import threading
import time

import pytest
import zenoh

from racecar.stack.launch import free_port
from runtime.bus import BusConfig, Node, zenoh_config
from schemas import DriveCommand
from tests.conftest import wait_until

KEY = "drive/nav_0"
TIMEOUT_S = 10.0  # far beyond any delivery on loopback: only a lost message reaches it
SPIN_SLICE_S = 0.05
BURST = 500  # messages put back to back, more than the receiver handles between two arrivals


@pytest.fixture
def bus():
    """(sender, receiver) client nodes on a router of their own."""
    port = free_port()
    router = zenoh.open(zenoh_config("router", listen=(f"tcp/127.0.0.1:{port}",)))
    config = BusConfig(connect=(f"tcp/127.0.0.1:{port}",), open_timeout_s=TIMEOUT_S)
    sender, receiver = Node("sender", config, health=False), Node("receiver", config, health=False)
    try:
        yield sender, receiver
    finally:
        sender.close()
        receiver.close()
        router.close()


class Handled:
    """What a handler saw: each message's speed, the thread it ran on, and how many handlers ran at once."""

    def __init__(self) -> None:
        self.speeds: list[float] = []
        self.threads: list[threading.Thread] = []
        self.running, self.most_at_once = 0, 0
        self.got = threading.Event()
        self.lock = threading.Lock()

    def __call__(self, command: DriveCommand) -> None:
        with self.lock:
            self.running += 1
            self.most_at_once = max(self.most_at_once, self.running)
        self.speeds.append(command.speed)
        self.threads.append(threading.current_thread())
        with self.lock:
            self.running -= 1
        self.got.set()


def command(speed: float) -> DriveCommand:
    return DriveCommand(stamp=0.0, speed=speed, steering_angle=0.0, source="nav_0")


def wait_for_subscriber(sender: Node, receiver: Node, handled: Handled):
    """Publish until the receiver's subscription is matched and a first message handled."""
    pub = sender.publisher(KEY, DriveCommand)
    deadline = time.monotonic() + TIMEOUT_S
    while not handled.speeds:
        assert time.monotonic() < deadline, "the subscription never got a message"
        pub.put(command(-1.0))
        receiver.spin_once(SPIN_SLICE_S)
    return pub


def test_a_message_that_comes_while_the_node_waits_is_handled_on_zenohs_thread(bus):
    sender, receiver = bus
    handled = Handled()
    receiver.subscribe(KEY, DriveCommand, handled, depth=4)
    pub = wait_for_subscriber(sender, receiver, handled)
    handled.got.clear()
    before = len(handled.speeds)

    def wait_in_spin_once() -> None:
        deadline = time.monotonic() + TIMEOUT_S
        while not handled.got.is_set() and time.monotonic() < deadline:
            receiver.spin_once(SPIN_SLICE_S)

    waiting = threading.Thread(target=wait_in_spin_once)
    waiting.start()
    pub.put(command(1.0))
    assert handled.got.wait(TIMEOUT_S)
    waiting.join(TIMEOUT_S)
    assert handled.speeds[before:] == [1.0]
    assert handled.threads[-1] is not waiting and handled.threads[-1] is not threading.main_thread()


def test_a_message_that_comes_while_the_nodes_code_runs_waits_for_it_in_order(bus):
    sender, receiver = bus
    handled = Handled()
    receiver.subscribe(KEY, DriveCommand, handled, depth=4)
    pub = wait_for_subscriber(sender, receiver, handled)
    before, received = len(handled.speeds), receiver.counters[f"{KEY}.received"]
    for speed in (1.0, 2.0, 3.0):  # the main thread holds the node's turn: it is not in spin_once
        pub.put(command(speed))
    wait_until(lambda: receiver.counters[f"{KEY}.received"] >= received + 3, TIMEOUT_S, "the three messages")
    assert len(handled.speeds) == before  # decoded and queued, not handled behind the node's back
    while receiver.spin_once(0.0):
        pass
    assert handled.speeds[before:] == [1.0, 2.0, 3.0]
    assert all(thread is threading.main_thread() for thread in handled.threads[before:])


def test_handlers_never_overlap_under_a_burst(bus):
    sender, receiver = bus
    handled = Handled()
    receiver.subscribe(KEY, DriveCommand, handled, depth=2 * BURST)
    pub = wait_for_subscriber(sender, receiver, handled)
    stop = threading.Event()

    def spin_until_stopped() -> None:
        while not stop.is_set():
            receiver.spin_once(SPIN_SLICE_S)

    spinning = threading.Thread(target=spin_until_stopped)
    spinning.start()
    # Sent reliably (congestion control BLOCK, as in lockstep): in real time a burst on a loaded machine may
    # lose its last message to the sender's full queue, and the wait below would wait for it in vain.
    sender.lockstep = True
    try:
        for k in range(BURST):
            pub.put(command(float(k)))
        wait_until(lambda: BURST - 1.0 in handled.speeds, TIMEOUT_S, "the burst's last message")
    finally:
        stop.set()
        spinning.join(TIMEOUT_S)
    burst = [s for s in handled.speeds if s >= 0.0]
    assert burst == sorted(burst)  # one subscription's messages in order, inline or queued
    assert handled.most_at_once == 1


class RefusingEntity:
    """A declaration whose undeclare fails, as a publisher in use on a Zenoh thread does ("Already borrowed")."""

    def undeclare(self) -> None:
        raise RuntimeError("Already borrowed")


def test_close_closes_the_session_even_when_a_declaration_refuses_to_undeclare(bus, caplog):
    _, receiver = bus
    receiver.publisher(KEY, DriveCommand)
    receiver._declared.insert(0, RefusingEntity())
    receiver.close()
    assert receiver.session.is_closed()
    assert receiver.counters["close.undeclare_failed"] == 1
    assert "refused to undeclare (Already borrowed)" in caplog.text


def busy_for(seconds: float) -> None:
    """Work that takes `seconds` of the handler's time (what a handler computes), not a wait for anything."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def test_a_put_from_a_handler_is_timed_from_the_handlers_start_less_its_earlier_puts(bus):
    sender, receiver = bus
    first, second = receiver.publisher("first", DriveCommand), receiver.publisher("second", DriveCommand)
    work_s = 0.002
    handled = Handled()

    def handler(message: DriveCommand) -> None:
        busy_for(work_s)
        first.put(message)
        busy_for(work_s)
        second.put(message)
        handled(message)

    receiver.subscribe(KEY, DriveCommand, handler, depth=4)
    wait_for_subscriber(sender, receiver, handled)
    c = receiver.counters.snapshot()
    n = c[f"{KEY}.handled"]
    first_hop, second_hop = f"{KEY}->first", f"{KEY}->second"
    assert c[f"{first_hop}.computed"] == c[f"{second_hop}.computed"] == n >= 1
    assert c[f"{first_hop}.compute_ns"] >= n * work_s * 1e9 and c[f"{second_hop}.compute_ns"] >= 2 * n * work_s * 1e9
    # The second put's wait excludes the first put: with both puts it fits in the handler's time.
    puts = sum(c[f"{key}.{stage}_ns"] for key in ("first", "second") for stage in ("encode", "put"))
    assert c[f"{second_hop}.compute_ns"] + puts <= c[f"{KEY}.handle_ns"]
    assert not any(name.endswith(".computed") for name in sender.counters.snapshot())  # puts from no handler


def test_a_put_from_another_thread_during_a_handler_is_not_timed_as_the_handlers(bus):
    sender, receiver = bus
    out = receiver.publisher("out", DriveCommand)
    handled, inside, release = Handled(), threading.Event(), threading.Event()

    def handler(message: DriveCommand) -> None:
        if message.speed >= 0.0:  # not the probe messages of wait_for_subscriber
            inside.set()
            assert release.wait(TIMEOUT_S)
        handled(message)

    receiver.subscribe(KEY, DriveCommand, handler, depth=4)
    pub = wait_for_subscriber(sender, receiver, handled)
    pub.put(command(1.0))
    def spin_until_released() -> None:  # the node's thread, here another than the test's
        while not release.is_set():
            receiver.spin_once(SPIN_SLICE_S)

    spinner = threading.Thread(target=spin_until_released)
    spinner.start()
    assert inside.wait(TIMEOUT_S), "the handler never ran"
    out.put(command(0.0))  # this thread, while the handler runs on another
    release.set()
    spinner.join(TIMEOUT_S)
    assert receiver.counters["out.sent"] == 1
    assert not any(name.endswith(".computed") for name in receiver.counters.snapshot())
