"""Unit tests of the node's inbox (runtime/bus/inbox.py `Inbox`): the hand-off from Zenoh's threads to
the node's, bounded per source, newest kept, drops counted, sources taken in turn."""
from __future__ import annotations

import signal
import threading
import time

from runtime.bus.counters import Counters
from runtime.bus.inbox import Inbox, Source

NO_WAIT_S = 0.0
WAKE_TIMEOUT_S = 10.0  # far beyond any scheduling delay: only a lost wake-up would reach it


def source(label: str, depth: int) -> Source:
    return Source(label, depth, dispatch=lambda _item: None)


def drain(inbox: Inbox) -> list[tuple[str, object]]:
    taken = []
    while (popped := inbox.pop(NO_WAIT_S)) is not None:
        taken.append((popped[0].label, popped[1]))
    return taken


def test_a_full_source_keeps_the_newest_and_counts_what_it_drops():
    counters = Counters()
    inbox, scan = Inbox(counters), source("scan", depth=1)
    for k in range(5):
        inbox.push(scan, k)
    assert drain(inbox) == [("scan", 4)]
    assert counters["scan.dropped"] == 4


def test_a_flood_leaves_only_each_sources_depth_pending():
    counters = Counters()
    inbox, nav = Inbox(counters), source("drive/nav_0", depth=4)
    for k in range(10_000):
        inbox.push(nav, k)
    assert drain(inbox) == [("drive/nav_0", k) for k in range(9_996, 10_000)]  # in order, nothing else queued
    assert counters["drive/nav_0.dropped"] == 9_996


def test_items_are_handled_in_arrival_order_across_sources():
    inbox = Inbox(Counters())
    a, b = source("a", depth=4), source("b", depth=4)
    for label, item in (("a", 1), ("b", 10), ("a", 2), ("b", 11), ("a", 3)):
        inbox.push(a if label == "a" else b, item)
    assert drain(inbox) == [("a", 1), ("b", 10), ("a", 2), ("b", 11), ("a", 3)]


def test_a_dropped_item_leaves_the_others_in_arrival_order():
    counters = Counters()
    inbox = Inbox(counters)
    odom, scan = source("odom", depth=1), source("scan", depth=4)
    inbox.push(odom, "odom 1")
    inbox.push(scan, "scan 1")
    inbox.push(odom, "odom 2")  # replaces odom 1, which is now behind nothing
    assert drain(inbox) == [("scan", "scan 1"), ("odom", "odom 2")]
    assert counters["odom.dropped"] == 1


def test_a_flood_on_one_source_keeps_the_queue_bounded():
    inbox = Inbox(Counters())
    flood, other = source("flood", depth=2), source("other", depth=2)
    inbox.push(other, "kept")
    for k in range(10_000):
        inbox.push(flood, k)
    assert len(inbox._queue) <= 2 * inbox.ready() + Inbox.COMPACT_SLACK + 1
    assert drain(inbox) == [("other", "kept"), ("flood", 9_998), ("flood", 9_999)]


def test_an_empty_inbox_times_out_with_nothing():
    assert Inbox(Counters()).pop(NO_WAIT_S) is None


def test_a_pop_waiting_on_another_thread_gets_the_push():
    inbox, scan = Inbox(Counters()), source("scan", depth=1)
    got: list = []
    waiting = threading.Thread(target=lambda: got.append(inbox.pop(WAKE_TIMEOUT_S)))
    waiting.start()
    inbox.push(scan, "first")
    waiting.join(WAKE_TIMEOUT_S)
    assert not waiting.is_alive()
    assert got == [(scan, "first")]
    assert inbox.pop(NO_WAIT_S) is None  # the item was handed over once


SIGNAL_AFTER_S = 0.02  # into the pop's wait
HANDLER_BUSY_S = 0.1  # the handler outlasts the wait, as getting the GIL back from busy Zenoh threads may
POP_TIMEOUT_S = 0.05
RESCUE_AFTER_S = 5.0  # a pop stuck past its timeout is handed an item then, so the test fails instead of hanging


def test_a_signal_handled_past_the_deadline_still_ends_the_wait():
    """A node's thread waits in pop() while SIGTERM arrives (Shutdown's handler then sets the flag
    `spin` checks after each wait): the wait must end at its timeout even when handling the signal
    took longer than the wait had left. (queue.SimpleQueue.get(timeout) in CPython 3.11 then waits
    forever, seen as services that never exited on SIGTERM.)"""
    inbox, scan = Inbox(Counters()), source("scan", depth=1)
    rescue = threading.Timer(RESCUE_AFTER_S, lambda: inbox.push(scan, "rescue"))
    previous = signal.signal(signal.SIGALRM, lambda *_: time.sleep(HANDLER_BUSY_S))  # a slow handler, not a wait
    try:
        rescue.start()
        signal.setitimer(signal.ITIMER_REAL, SIGNAL_AFTER_S)
        assert inbox.pop(POP_TIMEOUT_S) is None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        rescue.cancel()
