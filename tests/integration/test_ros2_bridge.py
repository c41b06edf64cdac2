"""The whole stack on a ROS 2 car through the ros2_bridge, for both key layouts: the sim under its own
namespace is the car's body, tests/integration/fake_car.py its ROS 2 side (CDR on the car's keys), so
perception, the wall follower, safety and the mux hear only the bridge. Judged on the sim's ground
truth as the native tests are; and the bridge refuses to run beside a ROS 2 publisher on our keys."""
from __future__ import annotations

import math
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import zenoh
from rosbags.typesys import Stores, get_typestore

from racecar.evaluation.metrics import summarize
from racecar.evaluation.observer import Observer
from racecar.stack.launch import ALIVE_TIMEOUT_S, STOP_TIMEOUT_S, Stack, StackSpec, flags
from runtime import keys
from runtime.bus import BusConfig, zenoh_config
from runtime.params import CarParams, WallFollowerParams, load
from schemas import Obstacle

SIM_NAMESPACE = "simcar"  # the car's body: nothing of the stack listens here
STACK = ("perception", "wall_follower", "safety", "mux", "ros2_bridge")
FAKE_CAR = Path(__file__).with_name("fake_car.py")
CAR = load(CarParams)
DESIRED = load(WallFollowerParams).desired_distance
FOLLOW_M = 8.0  # m of the first corridor followed before a cone steps in (its 12 m end is the turn)
CONE_AHEAD_M = 2.5  # m ahead of the LiDAR, in the car's lane: at 1 m/s a stop needs 0.16 m + the margin
CONE_RADIUS_M = 0.15
EVENT_TIMEOUT_S = 60.0  # wall seconds for each phase at 1 m/s on a loaded machine


def bumper_to_cone(state, cone) -> float:
    fx = state.x + CAR.rear_axle_to_front * math.cos(state.yaw)
    fy = state.y + CAR.rear_axle_to_front * math.sin(state.yaw)
    return math.hypot(cone[0] - fx, cone[1] - fy) - cone[2]


@pytest.mark.parametrize("layout", ["bridge", "rmw_zenoh"])
def test_the_car_follows_the_wall_and_stops_for_a_cone_through_the_bridge(tmp_path, layout):
    logs = tmp_path / "logs"
    spec = StackSpec(services=("sim", *STACK), log_dir=logs, args={
        "sim": ["--paused", f"--namespace={SIM_NAMESPACE}", "--start=right"],
        "wall_follower": ["--side=-1"],
        "ros2_bridge": flags(layout=layout, clock_topic="/clock"),  # the sim's car runs on sim time
    })
    stack = Stack(spec)
    fake_car = None
    car_mon = stack_mon = None
    try:
        stack.start()
        logs.mkdir(parents=True, exist_ok=True)
        with open(logs / "fake_car.log", "wb") as log:
            fake_car = subprocess.Popen([sys.executable, str(FAKE_CAR), f"--connect={spec.endpoint}",
                                         f"--sim-namespace={SIM_NAMESPACE}", f"--layout={layout}"],
                                        stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        car_mon = Observer(BusConfig(connect=(spec.endpoint,), namespace=SIM_NAMESPACE), name="test_car_monitor")
        stack_mon = Observer(spec.bus(), name="test_stack_monitor")
        stack_mon.wait_alive(STACK, ALIVE_TIMEOUT_S, check=stack.check_running)
        car_mon.wait_alive(("sim", "fake_car"), ALIVE_TIMEOUT_S, check=stack.check_running)
        assert car_mon.sim_control(keys.SIM_RESUME).ok

        # The wall follower drives the first corridor on what the bridge makes of the car's CDR.
        car_mon.wait_for(lambda: car_mon.states and (car_mon.states[-1].distance_driven >= FOLLOW_M
                                                     or car_mon.states[-1].collided),
                         EVENT_TIMEOUT_S, f"{FOLLOW_M} m along the wall")
        followed = summarize(list(car_mon.states), -1, DESIRED)
        # A cone steps into the lane ahead: the safety controller, hearing only the bridge, stops the car.
        here = car_mon.latest_state()
        ahead = CAR.lidar_x + CONE_AHEAD_M
        cone = (here.x + ahead * math.cos(here.yaw), here.y + ahead * math.sin(here.yaw), CONE_RADIUS_M)
        assert car_mon.sim_control(keys.SIM_OBSTACLE_ADD, Obstacle(x=cone[0], y=cone[1], radius=cone[2])).ok
        stop = car_mon.wait_for(lambda: next((s for s in car_mon.states if s.stamp > here.stamp and
                                              (s.speed == 0.0 or s.collided)), None), EVENT_TIMEOUT_S, "a stop")
        stack_mon.wait_for(lambda: any(m.active == "safety" and m.stamp >= here.stamp for m in stack_mon.mux),
                           EVENT_TIMEOUT_S, "safety in control")
        # Bad bytes on the car's scan key: truncated, another encapsulation, JSON, another type's CDR.
        stack_mon.wait_for(lambda: {"perception", "ros2_bridge"} <= set(stack_mon.health), EVENT_TIMEOUT_S,
                           "health reports")
        scan_key = next(k for k in stack_mon.health["ros2_bridge"].counters
                        if k.endswith(".received") and "scan" in k).removesuffix(".received")
        good = cdr_scan()
        bad = [good[: len(good) // 2], b"\x07\x01\x00\x00" + good[4:], b'{"stamp": 1.0}', cdr_clock()]
        rogue = stack_mon.node.session.declare_publisher(scan_key)
        for payload in bad:
            rogue.put(payload)
        stack_mon.wait_for(lambda: stack_mon.health["ros2_bridge"].counters.get(f"{scan_key}.invalid", 0) >= len(bad),
                           EVENT_TIMEOUT_S, "the bad payloads counted")
        rogue.undeclare()
        states, mux = list(car_mon.states), list(stack_mon.mux)
        health = {name: dict(report.counters) for name, report in stack_mon.health.items()}
        assert not stack.dead(), f"processes died: {stack.dead()}"
        assert fake_car.poll() is None, "the fake car died"
    finally:
        for monitor in (car_mon, stack_mon):
            if monitor is not None:
                monitor.close()
        try:
            if fake_car is not None:
                fake_car.terminate()
                try:
                    fake_car_code = fake_car.wait(STOP_TIMEOUT_S)
                except subprocess.TimeoutExpired:  # hung at exit: killed, and the test fails on its code
                    fake_car.kill()
                    fake_car_code = fake_car.wait()
        finally:
            codes = stack.stop()  # whatever the fake car did: nothing of the stack is left running
    print(f"\n{layout}: followed {followed}; stopped at {stop.stamp:.2f} s, "
          f"{bumper_to_cone(stop, cone):.3f} m from the cone; bridge counters {health['ros2_bridge']}")
    assert all(code == 0 for code in codes.values()), codes
    assert fake_car_code == 0
    # Wall following as on the native path (test_driving's bound on the same corridor).
    assert not followed.collided and followed.distance_m >= FOLLOW_M
    assert followed.mean_abs_error_m is not None and followed.mean_abs_error_m <= 0.2
    # The stop for the cone, as test_driving judges the follower's with a cone (safety in control, no
    # collision; the follower may then back away from it) and test_safety_stops_before_a_cone the gap.
    assert not any(s.collided for s in states)
    assert 0.0 < bumper_to_cone(stop, cone) < 0.5
    assert any(m.active == "safety" for m in mux if m.stamp >= here.stamp)
    # Everything came through the bridge, and nobody saw a bad payload.
    assert health["perception"].get("scan.received", 0) > 0 and not health["perception"].get("scan.invalid")
    bridge = health["ros2_bridge"]
    assert bridge[f"{scan_key}.invalid"] == 4 and not any(  # the four bad payloads, counted, and nothing else
        name.endswith(".invalid") for name in bridge if not name.startswith(scan_key)), bridge
    assert not any(name.endswith(".cdr") for name in bridge), bridge
    assert not any(name.endswith(".handler_errors") for name in bridge), bridge
    assert "drive samples without rmw_zenoh's attachment: 0" in (logs / "fake_car.log").read_text() \
        or layout == "bridge"


def cdr_scan() -> bytes:
    """What zenoh-bridge-ros2dds without a namespace puts on `scan`: a LaserScan, CDR."""
    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    scan = t["sensor_msgs/msg/LaserScan"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id="laser"),
        angle_min=-1.0, angle_max=1.0, angle_increment=0.5, time_increment=0.0, scan_time=0.025, range_min=0.02,
        range_max=10.0, ranges=np.ones(5, dtype=np.float32), intensities=np.zeros(0, dtype=np.float32))
    return bytes(store.serialize_cdr(scan, "sensor_msgs/msg/LaserScan"))


def cdr_clock() -> bytes:
    store = get_typestore(Stores.ROS2_JAZZY)
    clock = store.types["rosgraph_msgs/msg/Clock"](clock=store.types["builtin_interfaces/msg/Time"](sec=1, nanosec=0))
    return bytes(store.serialize_cdr(clock, "rosgraph_msgs/msg/Clock"))


CDR_PERIOD_S = 0.025  # the rogue publisher's rate: a 40 Hz LiDAR's


def test_the_bridge_refuses_to_run_beside_a_ros2_publisher_on_our_keys(tmp_path):
    stack = Stack(StackSpec(services=(), log_dir=tmp_path)).start()
    session = zenoh.open(zenoh_config("client", connect=(stack.spec.endpoint,)))
    done = threading.Event()

    def rogue() -> None:  # zenoh-bridge-ros2dds with no namespace: the car's /scan on our key `scan`
        publisher = session.declare_publisher(keys.SCAN)
        payload = cdr_scan()
        while not done.wait(CDR_PERIOD_S):
            publisher.put(payload)

    thread = threading.Thread(target=rogue, daemon=True)
    thread.start()
    try:
        bridge = subprocess.run([sys.executable, "-m", "services.ros2_bridge", f"--connect={stack.spec.endpoint}"],
                                capture_output=True, text=True, timeout=ALIVE_TIMEOUT_S)
    finally:
        done.set()
        thread.join(STOP_TIMEOUT_S)
        session.close()
        codes = stack.stop()
    print("\n" + bridge.stderr.strip().splitlines()[-1])
    assert bridge.returncode == 2, bridge.stderr
    assert "refusing to run" in bridge.stderr and "scan" in bridge.stderr
    assert all(code == 0 for code in codes.values()), codes
