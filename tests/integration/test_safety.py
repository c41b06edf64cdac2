"""The safety node as a process: the stale-scan fail-safe through the mux."""
from __future__ import annotations

import time

from racecar.evaluation.observer import Observer
from racecar.stack.launch import Stack, StackSpec
from runtime import keys
from runtime.params import LidarParams, SafetyParams, load
from schemas import Clock, DriveCommand, LaserScan

TIMEOUT_S = 30.0
RESEND_S = 1.0  # wall seconds before a scan not yet handled is sent again
SAFETY = load(SafetyParams)


def empty_scan(stamp: float) -> LaserScan:
    lidar = load(LidarParams)
    return LaserScan(stamp=stamp, angle_min=lidar.angle_min, angle_max=-lidar.angle_min,
                     angle_increment=lidar.angle_increment, scan_time=1 / lidar.rate_hz, range_min=lidar.range_min,
                     range_max=lidar.range_max, ranges=[None] * lidar.beams)


def test_when_scans_stop_the_car_is_stopped_after_the_stale_timeout(tmp_path):
    stack = Stack(StackSpec(services=("safety", "mux"), log_dir=tmp_path)).start()
    try:
        with Observer(stack.spec.bus()) as mon:
            mon.wait_alive(("safety", "mux"), TIMEOUT_S)
            clock = mon.node.publisher(keys.CLOCK, Clock)
            scans = mon.node.publisher(keys.SCAN, LaserScan)
            nav = mon.driver("nav_0")
            stops: list[DriveCommand] = []
            mon.node.subscribe(keys.DRIVE_SAFETY, DriveCommand, stops.append, depth=64)
            # Half a second of sim time with scans (an empty world: nothing to stop for) and a moving nav.
            t, last_scan = 0.0, 0.0
            while t < 0.5:
                t = round(t + 0.005, 3)
                clock.put(Clock(stamp=t))
                if round(t * 1000) % 25 == 0:
                    last_scan = t
                    # Sim time moves on only once the safety node has handled this scan (re-sent, as the
                    # clock below, in case one is shed: the node keeps only the newest of each input).
                    deadline = time.monotonic() + TIMEOUT_S
                    while not (mon.safety and mon.safety[-1].stamp >= last_scan):
                        assert time.monotonic() < deadline, f"the scan at {last_scan} never handled"
                        scans.put(empty_scan(t))
                        nav(t, 1.0, 0.0)
                        try:
                            mon.wait_for(lambda: mon.safety and mon.safety[-1].stamp >= last_scan, RESEND_S,
                                         f"the scan at {last_scan} handled")
                        except TimeoutError:
                            pass
            assert not any(s.engaged for s in mon.safety), "an empty world must not stop the car"
            # The scans stop; the clock goes on (re-sent until the stop is seen, in case a tick is shed).
            deadline = time.monotonic() + TIMEOUT_S
            while not any(s.engaged for s in mon.safety) and time.monotonic() < deadline:
                t = round(t + 0.01, 3)
                clock.put(Clock(stamp=t))
                nav(t, 1.0, 0.0)
                try:  # up to 20 ms per 10 ms tick: the safety node sees sim time pass tick by tick
                    mon.wait_for(lambda: any(s.engaged for s in mon.safety), 0.02, "a stop")
                except TimeoutError:
                    pass
            stale = next(s for s in mon.safety if s.engaged)
            assert "no scan" in stale.reason
            assert stale.stamp - last_scan > SAFETY.stale_timeout
            assert stale.stamp - last_scan <= SAFETY.stale_timeout + 0.05
            mon.wait_for(lambda: mon.mux and mon.mux[-1].active == "safety", TIMEOUT_S, "safety to win the mux")
            assert mon.mux[-1].output.speed == 0.0
            # Heard on its own key, in no order with the mux's status: waited for, not assumed there.
            mon.wait_for(lambda: stops, TIMEOUT_S, "safety's stop on drive/safety")
            assert all(c.speed == 0.0 for c in stops)
    finally:
        codes = stack.stop()
    assert all(code == 0 for code in codes.values()), codes
