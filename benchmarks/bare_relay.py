"""One bare zenoh-python relay of `benchmarks.pipeline`'s floor: it forwards
bytes and does nothing else, in Zenoh's callback (no decoding, no hand-off to
another thread), with the publisher settings the stack's control loop uses
(runtime/bus/node.py: client mode, interactive-high priority, express), and the
scheduling host.yaml gives the process it stands in for.

    python -m benchmarks.bare_relay --connect EP --sub floor/scan --pub floor/perception/wall --size 1142
    python -m benchmarks.bare_relay --connect EP --pub floor/scan --size 9032 --source-hz 40 --control floor/run

A relay's output keeps the first 8 bytes of its input (the stamp, float64) and
is padded to `--size`; a source (`--source-hz`) stamps its own, counting scan
periods, while the last payload on `--control` was b"1".
"""
from __future__ import annotations

import argparse
import signal
import struct
import threading
import time
from typing import Callable

import zenoh

from runtime.bus import CONTROL_PRIORITY, zenoh_config
from runtime.host_tuning import set_scheduling

STAMP = struct.Struct("<d")  # the stamp every floor payload starts with
RUN = b"1"  # the control key's payload that starts the source; anything else stops it
HALT = b"0"  # the payload the benchmark stops it with


def run_source(running: threading.Event, alive: Callable[[], bool], rate_hz: float,
               publish: Callable[[float], None]) -> None:
    """A floor's source: while `alive()`, `publish(stamp)` at `rate_hz` whenever `running` is set, the
    stamp counting periods; a pause restarts the schedule rather than catching up."""
    period, count = 1.0 / rate_hz, 0
    due = time.perf_counter()
    while alive():
        if not running.wait(0.1):
            due = time.perf_counter()
            continue
        count += 1
        publish(count * period)
        due += period
        time.sleep(max(0.0, due - time.perf_counter()))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bare_relay", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--connect", required=True)
    parser.add_argument("--sub", action="append", default=[], help="key to forward from (repeatable)")
    parser.add_argument("--listen", action="append", default=[], help="key subscribed to but not forwarded")
    parser.add_argument("--pub", required=True)
    parser.add_argument("--size", type=int, required=True, help="bytes of each payload published")
    parser.add_argument("--source-hz", type=float, help="publish on our own at this rate instead of forwarding")
    parser.add_argument("--control", help="the source runs while the last payload here was b'1'")
    parser.add_argument("--realtime-priority", type=int,
                        help="SCHED_FIFO priority, as host.yaml gives the process this relay stands in for "
                             "(default: the normal scheduler)")
    args = parser.parse_args(argv)
    refused = set_scheduling(args.realtime_priority)  # before the session: its threads inherit it
    if refused is not None:
        print(f"bare_relay: normal scheduling ({refused})", flush=True)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    session = zenoh.open(zenoh_config("client", connect=(args.connect,)))
    publisher = session.declare_publisher(args.pub, priority=CONTROL_PRIORITY, express=True)
    padding = bytes(max(0, args.size - STAMP.size))

    def forward(sample: zenoh.Sample) -> None:
        publisher.put(sample.payload.to_bytes()[:STAMP.size] + padding)

    declared = [session.declare_subscriber(key, forward) for key in args.sub]
    declared += [session.declare_subscriber(key, lambda _sample: None) for key in args.listen]
    running = threading.Event()
    if args.control:
        declared.append(session.declare_subscriber(
            args.control, lambda s: running.set() if s.payload.to_bytes() == RUN else running.clear()))
    if args.source_hz:
        run_source(running, lambda: not stop.is_set(), args.source_hz,
                   lambda stamp: publisher.put(STAMP.pack(stamp) + padding))
    else:
        stop.wait()
    for entity in declared:
        entity.undeclare()
    publisher.undeclare()
    session.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
