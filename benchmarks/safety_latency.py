"""The safety node's reaction time: a scan published on the bus to its stop
arriving on drive/safety, through a real router, for the predictive
controller and (the baseline, same run) the seed's threshold controller.

    python -m benchmarks.safety_latency [--scans N]

Each scan shows a cone 0.5 m ahead of a car driving at 1 m/s, so both
controllers stop; the next scan is sent once the previous stop has arrived.
Prints median and p99 in milliseconds (bus transport both ways included).
"""
from __future__ import annotations

import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from benchmarks import cli
from racecar.evaluation.observer import Observer
from racecar.stack.launch import Stack, StackSpec
from runtime import keys
from runtime.bus import BusConfig, Node
from runtime.params import LidarParams, load
from schemas import DriveCommand, LaserScan, Odometry
from services.sim.geometry import cast_circles, cast_segments

REPLY_TIMEOUT_S = 2.0


def cone_scan(stamp: float) -> LaserScan:
    lidar = load(LidarParams)
    angles = lidar.beam_angles
    walls = np.array([[-5.0, -1.0, 20.0, -1.0]])  # the followed wall, 1 m to the right
    ranges = np.minimum(cast_segments((0.0, 0.0), angles, walls), cast_circles((0.0, 0.0), angles,
                                                                                np.array([[0.65, 0.0, 0.15]])))
    ranges[ranges > lidar.range_max] = np.inf
    return LaserScan(stamp=stamp, angle_min=lidar.angle_min, angle_max=float(angles[-1]),
                     angle_increment=lidar.angle_increment, scan_time=1 / lidar.rate_hz, range_min=lidar.range_min,
                     range_max=lidar.range_max, ranges=ranges.tolist())


def measure(controller: str, scans: int, log_dir: Path) -> list[float]:
    stack = Stack(StackSpec(services=("safety",), log_dir=log_dir, args={"safety": ["--controller", controller]}))
    stack.start()
    latencies: list[float] = []
    try:
        with Observer(BusConfig(connect=(stack.spec.endpoint,)), name="bench") as mon:
            mon.wait_alive(("safety",), 30.0)
            node: Node = mon.node
            scan_pub = node.publisher(keys.SCAN, LaserScan)
            odom_pub = node.publisher(keys.ODOM, Odometry)
            nav_pub = node.publisher(keys.DRIVE_NAV, DriveCommand)
            arrived: dict[float, float] = {}
            ready = threading.Condition()

            def on_stop(sample) -> None:  # runs on a Zenoh thread: note the time, nothing else
                stamp = DriveCommand.model_validate_json(sample.payload.to_bytes()).stamp
                with ready:
                    arrived[stamp] = time.perf_counter()
                    ready.notify()

            sub = node.session.declare_subscriber(node.key(keys.DRIVE_SAFETY), on_stop)
            payloads = [cone_scan(1.0 + 0.025 * k) for k in range(scans + 20)]
            for k, scan in enumerate(payloads):
                odom_pub.put(Odometry(stamp=scan.stamp, speed=1.0, steering_angle=0.0))
                nav_pub.put(DriveCommand(stamp=scan.stamp, speed=1.0, steering_angle=0.0, source="nav_0"))
                sent = time.perf_counter()
                scan_pub.put(scan)
                with ready:
                    ready.wait_for(lambda: scan.stamp in arrived, REPLY_TIMEOUT_S)
                if scan.stamp in arrived and k >= 20:  # the first 20 warm up
                    latencies.append((arrived[scan.stamp] - sent) * 1000.0)
            sub.undeclare()
    finally:
        stack.stop()
    return latencies


def main(argv: list[str] | None = None) -> int:
    parser = cli.parser("safety_latency", __doc__, 300, "scans per controller")
    args = parser.parse_args(argv)
    log_dir = Path(tempfile.mkdtemp(prefix="racecar-bench-"))
    print(f"scan published -> stop received on drive/safety, through a router on loopback; {args.scans} scans")
    results = {}
    for controller in ("seed", "predictive"):
        ms = measure(controller, args.scans, log_dir / controller)
        results[controller] = np.median(ms)
        print(f"  {controller:<11} median {np.median(ms):6.2f} ms   p99 {np.percentile(ms, 99):6.2f} ms   "
              f"({len(ms)} stops)")
    print(f"predictive / seed (median) = {results['predictive'] / results['seed']:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
