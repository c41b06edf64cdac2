"""Process-level behaviour every service shares: clean exit on SIGINT and
SIGTERM, starting before the router, surviving malformed input, rejecting bad
configuration with a clear message."""
from __future__ import annotations

import math
import signal
import struct
import subprocess
import sys
import time

import numpy as np
import pytest

from racecar.evaluation.observer import Observer
from racecar.stack.launch import SERVICES, Stack, StackSpec
from runtime import keys
from runtime.params import LidarParams, load
from schemas import LaserScan, NodeHealth, WallEstimate, encode
from schemas.wire import encode_json
from tests.conftest import wait_until

TIMEOUT_S = 30.0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_every_service_closes_its_session_and_exits_zero_on_signal(tmp_path, sig):
    stack = Stack(StackSpec(services=SERVICES, log_dir=tmp_path)).start()
    try:
        with Observer(stack.spec.bus()) as mon:
            mon.wait_alive(SERVICES, TIMEOUT_S)
        for name in SERVICES:
            stack.processes[name].send_signal(sig)
        codes = {name: stack.processes[name].wait(TIMEOUT_S) for name in SERVICES}
    finally:
        stack.stop()
    assert codes == {name: 0 for name in SERVICES}
    for name in SERVICES:
        assert f"closed ({sig.name})" in stack.log_text(name)


def test_services_started_before_the_router_connect_when_it_comes_up(tmp_path):
    stack = Stack(StackSpec(services=SERVICES, log_dir=tmp_path, start_router=False)).start()
    try:
        wait_until(lambda: all("no router reachable yet" in stack.log_text(n) for n in SERVICES),
                   TIMEOUT_S, "every service to report the router missing")
        stack.start_router()
        with Observer(stack.spec.bus()) as mon:
            mon.wait_alive(SERVICES, TIMEOUT_S)
    finally:
        codes = stack.stop()
    assert all(code == 0 for code in codes.values()), codes


def _valid_scan(stamp: float) -> LaserScan:
    lidar = load(LidarParams)
    angles = lidar.beam_angles
    with np.errstate(divide="ignore"):
        ranges = np.where(np.sin(angles) < -0.1, -1.0 / np.sin(angles), np.inf)  # a right wall 1 m away
    return LaserScan(stamp=stamp, angle_min=lidar.angle_min,
                     angle_max=lidar.angle_min + lidar.angle_increment * (lidar.beams - 1),
                     angle_increment=lidar.angle_increment, scan_time=0.025, range_min=lidar.range_min,
                     range_max=lidar.range_max, ranges=ranges.tolist())


def test_malformed_scans_at_high_rate_are_counted_and_the_nodes_keep_working(tmp_path):
    consumers = ("perception", "safety")
    stack = Stack(StackSpec(services=consumers, log_dir=tmp_path)).start()
    try:
        with Observer(stack.spec.bus()) as mon:
            mon.wait_alive(consumers, TIMEOUT_S)
            walls: list[WallEstimate] = []
            mon.node.subscribe(keys.WALL, WallEstimate, walls.append, depth=64)
            good = encode(_valid_scan(1.0))  # binary (schemas/wire.py)
            text = encode_json(_valid_scan(1.0))  # the JSON form, also accepted
            bad = [b"not json", b"{}", text.replace(b'"stamp":1.0', b'"stamp":"soon"'),
                   text.replace(b'"ranges":[', b'"ranges":[1.0,'), text.replace(b'"angle_min"', b'"angle_mn"'),
                   good[:-7], b"XXXX" + good[4:], good[:8] + struct.pack("<d", math.nan) + good[16:]]
            assert all(p != good for p in bad) and text != good
            sent = 0
            for _ in range(400):
                for payload in bad:
                    mon.node.session.put(keys.SCAN, payload)
                    sent += 1

            def counted(service: str) -> bool:
                health: NodeHealth | None = mon.health.get(service)
                if health is None:
                    return False
                return health.counters.get("scan.invalid", 0) >= 1

            mon.wait_for(lambda: all(counted(s) for s in consumers), TIMEOUT_S, "the bad scans to be counted")
            # Zenoh itself may shed part of a burst this size; whatever arrived was rejected, none accepted.
            assert all("scan.received" not in mon.health[s].counters for s in consumers)
            # Still working: a valid scan after the flood is processed correctly.
            deadline = time.monotonic() + TIMEOUT_S
            while not walls and time.monotonic() < deadline:
                mon.node.session.put(keys.SCAN, good)
                time.sleep(0.1)  # resend interval: the first valid scan may still be queued behind the flood
            assert walls, "perception stopped answering after the flood"
            assert walls[-1].right is not None and walls[-1].right.distance == pytest.approx(1.0, abs=0.02)
            invalid = {s: mon.health[s].counters["scan.invalid"] for s in consumers}
            print(f"\nsent {sent} malformed scans; decoded and rejected: {invalid} (the rest dropped as stale)")
    finally:
        codes = stack.stop()
    assert all(code == 0 for code in codes.values()), codes
    assert "invalid LaserScan" in stack.log_text("perception")


@pytest.mark.parametrize("argv,message", [
    (["services.sim", "--start", "1,2"], "--start must be 3 comma-separated numbers"),
    (["services.sim", "--map", "builtin:moon"], "unknown course 'moon'"),
    (["services.sim", "--map", "missing.yaml"], "missing.yaml: cannot read"),
    (["services.sim", "--start", "0,0,0"], "overlaps the map"),
    (["services.sim", "--obstacle", "3,1,-1"], "radius must be positive"),
    (["services.mux", "--timeout", "-1"], "timeout: Input should be greater than 0"),
])
def test_bad_configuration_exits_2_with_a_clear_message(argv, message):
    result = subprocess.run([sys.executable, "-m", *argv, "--open-timeout", "1"], capture_output=True,
                            text=True, timeout=TIMEOUT_S)
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr


def test_bad_parameter_file_is_named_in_the_error(tmp_path):
    bad = tmp_path / "gains.yaml"
    bad.write_text("side: -1\nvelocity: 1.0\ndesired_distance: 1.0\nkp: fast\nkd: 0.5\nki: 0.0\n")
    result = subprocess.run([sys.executable, "-m", "services.wall_follower", "--params", str(bad)],
                            capture_output=True, text=True, timeout=TIMEOUT_S)
    assert result.returncode == 2
    assert "gains.yaml: kp:" in result.stderr
