"""The ros2_bridge's added latency: a scan from the car to our `scan` subscribers and a drive command
from our `drive/out` to the car, through the bridge (CDR on the car's zenoh-bridge-ros2dds keys, one
more hop and a conversion each way) against the native path (our JSON straight through the router),
in one run, interleaved, one router on loopback.

    python -m benchmarks.ros2_bridge [--scans N]

Payloads are encoded before the clock starts (the car's bridge has its CDR from DDS already; the
sim has its JSON): what is timed is the bus and, on the bridge path, the bridge process itself.
Publisher and subscriber are separate sessions, so every sample crosses the router.
Prints median and p95 in milliseconds per path and direction, and the bridge/native ratio.
"""
from __future__ import annotations

import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from benchmarks import cli
from benchmarks.safety_latency import cone_scan
from racecar.evaluation.observer import Observer
from racecar.stack.launch import Stack, StackSpec, flags
from runtime import keys
from runtime.bus import BusConfig, Node, Shutdown
from runtime.params import Ros2Params, load
from schemas import DriveCommand, encode
from services.ros2_bridge import convert
from services.ros2_bridge.cdr import LASER_SCAN, Codec

NATIVE, BRIDGED = "native", "bridged"  # each path under its own namespace, so neither hears the other
WARM_UP = 20  # samples per path left out: first declarations, the bridge's first conversions
REPLY_TIMEOUT_S = 2.0


class Arrivals:
    """Arrival times by sample id, noted on Zenoh's threads."""

    def __init__(self) -> None:
        self.times: dict[tuple[str, int], float] = {}
        self.cond = threading.Condition()

    def note(self, what: str, sample_id: int) -> None:
        with self.cond:
            self.times[(what, sample_id)] = time.perf_counter()
            self.cond.notify_all()

    def wait(self, what: str, sample_id: int) -> float | None:
        with self.cond:
            self.cond.wait_for(lambda: (what, sample_id) in self.times, REPLY_TIMEOUT_S)
            return self.times.get((what, sample_id))


def main(argv: list[str] | None = None) -> int:
    parser = cli.parser("ros2_bridge", __doc__, 400, "samples per path and direction")
    args = parser.parse_args(argv)
    log_dir = Path(tempfile.mkdtemp(prefix="racecar-bench-"))
    ros2, codec = load(Ros2Params), Codec()
    spec = StackSpec(services=("ros2_bridge",), namespace=BRIDGED, log_dir=log_dir,
                     args={"ros2_bridge": flags(layout="bridge")})
    stack = Stack(spec).start()

    try:
        with Observer(BusConfig(connect=(spec.endpoint,), namespace=BRIDGED), name="bench") as mon:
            mon.wait_alive(("ros2_bridge",), 60.0, check=stack.check_running)
            bench = Node("bench", BusConfig(connect=(spec.endpoint,)), Shutdown(), health=False)
            session = bench.session
            arrivals = Arrivals()
            car_drive = f"{BRIDGED}/{ros2.bridge_prefix}/{ros2.drive_topic.strip('/')}"
            subscribers = [
                session.declare_subscriber(f"{NATIVE}/{keys.SCAN}", lambda s: arrivals.note(
                    "native scan", round(sample_id(s.payload.to_bytes(), json=True)))),
                session.declare_subscriber(f"{BRIDGED}/{keys.SCAN}", lambda s: arrivals.note(
                    "bridge scan", round(sample_id(s.payload.to_bytes(), json=True)))),
                session.declare_subscriber(f"{NATIVE}/{keys.DRIVE_OUT}", lambda s: arrivals.note(
                    "native drive", round(sample_id(s.payload.to_bytes(), json=True)))),
                session.declare_subscriber(car_drive, lambda s: arrivals.note(
                    "bridge drive", round(sample_id(s.payload.to_bytes(), json=False, codec=codec)))),
            ]
            # Published from another session than the one that listens: every sample crosses the router.
            pubs = {what: mon.node.session.declare_publisher(key) for what, key in (
                ("native scan", f"{NATIVE}/{keys.SCAN}"),
                ("bridge scan", f"{BRIDGED}/{ros2.bridge_prefix}/{ros2.scan_topic.strip('/')}"),
                ("native drive", f"{NATIVE}/{keys.DRIVE_OUT}"), ("bridge drive", f"{BRIDGED}/{keys.DRIVE_OUT}"))}
            latencies: dict[str, list[float]] = {what: [] for what in pubs}
            for k in range(WARM_UP + args.scans):
                stamp = 1.0 + k * 0.025  # the sample's id: its stamp in 25 ms steps
                scan = cone_scan(stamp)
                command = DriveCommand(stamp=stamp, speed=1.0, steering_angle=0.1, source="mux")
                payloads = {"native scan": encode(scan),
                            "bridge scan": codec.encode(convert.scan_to_ros(codec, scan), LASER_SCAN),
                            "native drive": encode(command), "bridge drive": encode(command)}
                for what, payload in payloads.items():
                    sent = time.perf_counter()
                    pubs[what].put(payload)
                    arrived = arrivals.wait(what, k)
                    if arrived is not None and k >= WARM_UP:
                        latencies[what].append((arrived - sent) * 1000.0)
            for sub in subscribers:
                sub.undeclare()
            bench.close()
    finally:
        stack.stop()
    print(f"one-way latency through a router on loopback, {args.scans} samples per row (ms)")
    medians = {}
    for what, ms in latencies.items():
        medians[what] = float(np.median(ms))
        print(f"  {what:<13} median {np.median(ms):6.3f}   p95 {np.percentile(ms, 95):6.3f}   ({len(ms)} received)")
    for direction in ("scan", "drive"):
        native, bridge = medians[f"native {direction}"], medians[f"bridge {direction}"]
        print(f"{direction}: bridge adds {bridge - native:.3f} ms (median), bridge / native = {bridge / native:.2f}x")
    return 0


def sample_id(payload: bytes, json: bool, codec: Codec | None = None) -> float:
    """A sample's id back from its payload: its stamp in 25 ms steps from 1 s."""
    if json:
        stamp = float(payload.split(b'"stamp":', 1)[1].split(b",", 1)[0])
    else:
        stamp = convert.drive_from_ros(codec.decode(payload, "ackermann_msgs/msg/AckermannDriveStamped")).stamp
    return (stamp - 1.0) / 0.025


if __name__ == "__main__":
    raise SystemExit(main())
