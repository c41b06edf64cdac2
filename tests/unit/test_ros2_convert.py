"""The ros2_bridge's pure core: every converted type through CDR bytes made by rosbags, odd but valid
scans, invalid payloads refused with CdrError/ValueError (never anything else), the key layouts and
their type hashes, the collision check, the car's clock and the car files."""
from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from runtime.params import CarParams, ParamError, Ros2Params, load, load_car
from schemas import Clock, DriveCommand, LaserScan, Odometry
from services.ros2_bridge import convert
from services.ros2_bridge.cdr import (
    ACKERMANN_DRIVE_STAMPED,
    CLOCK,
    CONVERTED,
    LASER_SCAN,
    ODOMETRY,
    CdrError,
    Codec,
    looks_like_cdr,
)
from services.ros2_bridge.layout import collisions, dds_type_name, ros_keys
from services.ros2_bridge.node import configure

CODEC = Codec("jazzy")
F32 = np.float32
UST_10LX = (1081, math.radians(270.0))  # the MIT racecar's Hokuyo: 1081 beams over 270 deg
RPLIDAR_LIKE = (720, 2 * math.pi * 719 / 720)  # 720 beams of 0.5 deg round the car


def ros_scan(count: int, fov: float, ranges=None, flipped: bool = False, stamp=(12, 500_000_000),
             range_min: float = 0.02, range_max: float = 10.0):
    increment = fov / (count - 1)
    angle_min, angle_max = -fov / 2, fov / 2
    if flipped:
        angle_min, angle_max, increment = angle_max, angle_min, -increment
    values = np.linspace(0.5, 9.5, count, dtype=F32) if ranges is None else np.asarray(ranges, dtype=F32)
    t = CODEC.types
    return t[LASER_SCAN](header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](
        sec=stamp[0], nanosec=stamp[1]), frame_id="laser"), angle_min=angle_min, angle_max=angle_max,
        angle_increment=increment, time_increment=1e-5, scan_time=0.025, range_min=range_min,
        range_max=range_max, ranges=values, intensities=np.zeros(0, dtype=F32))


def through_cdr(message, typename):
    return CODEC.decode(CODEC.encode(message, typename), typename)


# ------------------------------------------------------------------ scans
@pytest.mark.parametrize("count, fov", [UST_10LX, RPLIDAR_LIKE, (1080, 4.7)], ids=["1081", "720", "1080"])
def test_a_scan_converts_exactly(count, fov):
    msg = through_cdr(ros_scan(count, fov), LASER_SCAN)
    scan = convert.scan_from_ros(msg)
    assert scan.stamp == 12.5 and scan.frame_id == "laser" and len(scan.ranges) == count
    assert scan.ranges == [float(r) for r in msg.ranges]  # float32 -> float64 is exact
    assert scan.angle_min == float(F32(-fov / 2)) and scan.angle_increment == float(F32(fov / (count - 1)))
    np.testing.assert_array_equal(scan.angles(), float(msg.angle_min) + float(msg.angle_increment) * np.arange(count))
    assert (scan.range_min, scan.range_max, scan.scan_time) == (float(F32(0.02)), 10.0, float(F32(0.025)))


def test_non_finite_ranges_are_no_returns_and_the_range_limits_pass_unchanged():
    values = [np.nan, np.inf, -np.inf, 0.02, 10.0, 0.01, 11.0] + [1.0] * 714
    scan = convert.scan_from_ros(through_cdr(ros_scan(721, math.pi, values), LASER_SCAN))
    assert scan.ranges[:3] == [None, None, None]
    assert scan.ranges[3:7] == [float(F32(0.02)), 10.0, float(F32(0.01)), 11.0]
    valid = scan.ranges_array()[:7]  # REP 117 at the consumer: the edges are in, beyond them out
    assert np.isnan(valid[[0, 1, 2, 5, 6]]).all() and np.isfinite(valid[[3, 4]]).all()


def test_a_clockwise_scan_is_reversed_each_beam_keeping_its_angle():
    count, fov = UST_10LX
    msg = through_cdr(ros_scan(count, fov, flipped=True), LASER_SCAN)
    scan = convert.scan_from_ros(msg)
    ros_angles = float(msg.angle_min) + float(msg.angle_increment) * np.arange(count)
    assert scan.angle_increment > 0 and scan.angle_max > scan.angle_min
    np.testing.assert_allclose(scan.angles(), ros_angles[::-1], atol=1e-12)
    assert scan.ranges == [float(r) for r in msg.ranges[::-1]]


def test_our_scan_round_trips_through_cdr_to_float32():
    scan = LaserScan(stamp=3.25, angle_min=-1.0, angle_max=1.0, angle_increment=0.5, scan_time=0.025,
                     range_min=0.02, range_max=10.0, ranges=[1.0, None, 2.123456789, 9.0, 0.5])
    back = convert.scan_from_ros(through_cdr(convert.scan_to_ros(CODEC, scan), LASER_SCAN))
    assert back.stamp == scan.stamp and back.ranges[1] is None
    assert back.ranges == [None if r is None else float(F32(r)) for r in scan.ranges]


@pytest.mark.parametrize("bad", [
    dict(count=1), dict(increment=0.0), dict(range_min=5.0, range_max=1.0), dict(angle_min=math.nan),
    dict(stamp=(-5, 0)), dict(beams=20000)], ids=["one beam", "no increment", "range limits", "nan angle",
                                                 "negative stamp", "too many beams"])
def test_an_invalid_scan_is_a_value_error(bad):
    msg = ros_scan(bad.get("beams", 11), 1.0, stamp=bad.get("stamp", (1, 0)),
                   range_min=bad.get("range_min", 0.02), range_max=bad.get("range_max", 10.0))
    if "count" in bad:
        msg.ranges = np.ones(1, dtype=F32)
    if "increment" in bad:
        msg.angle_increment = 0.0
    if "angle_min" in bad:
        msg.angle_min = math.nan
    with pytest.raises(ValueError):
        convert.scan_from_ros(through_cdr(msg, LASER_SCAN))


# ------------------------------------------------------- invalid payloads
@pytest.mark.parametrize("typename", CONVERTED)
def test_invalid_bytes_are_refused_as_cdr_errors(typename):
    samples = {LASER_SCAN: ros_scan(*UST_10LX), ODOMETRY: convert.odometry_to_ros(CODEC, Odometry(
        stamp=1.0, speed=1.0, steering_angle=0.1), 0.25), CLOCK: convert.clock_to_ros(CODEC, Clock(stamp=2.0)),
        ACKERMANN_DRIVE_STAMPED: convert.drive_to_ros(CODEC, DriveCommand(stamp=1.0, speed=1.0, steering_angle=0.1,
                                                                          source="mux"))}
    good = CODEC.encode(samples[typename], typename)
    others = [CODEC.encode(m, t) for t, m in samples.items() if t != typename]
    bad = [good[: len(good) // 2], good[:3], b"", b'{"stamp": 1.0}', b"\x07\x01\x00\x00" + good[4:],
           good + b"\x00" * 8, *others]
    for payload in bad:
        with pytest.raises(CdrError):
            CODEC.decode(payload, typename)
    assert CODEC.decode(good, typename) is not None


def test_big_endian_cdr_is_read_too():
    msg = ros_scan(*UST_10LX)
    raw = bytes(CODEC.store.serialize_cdr(msg, LASER_SCAN, little_endian=False))
    assert raw[:2] == b"\x00\x00" and convert.scan_from_ros(CODEC.decode(raw, LASER_SCAN)).ranges == \
        convert.scan_from_ros(msg).ranges


def test_cdr_and_json_are_told_apart_by_their_first_bytes():
    assert looks_like_cdr(CODEC.encode(ros_scan(*UST_10LX), LASER_SCAN))
    assert looks_like_cdr(b"\x00\x00\x00\x00rest")
    assert not looks_like_cdr(b'{"stamp": 0.0}') and not looks_like_cdr(b"\x00\x01") and not looks_like_cdr(b"")


# --------------------------------------------------- odometry, drive, clock
def test_odometry_round_trips_and_recovers_the_steering_angle():
    steering = convert.SteeringEstimate(wheelbase=0.25, min_speed=0.1, max_angle=0.34)
    odom = Odometry(stamp=4.5, speed=2.0, steering_angle=0.2)
    msg = through_cdr(convert.odometry_to_ros(CODEC, odom, 0.25), ODOMETRY)
    assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")  # REP 105
    back = convert.odometry_from_ros(msg, steering)
    assert back.stamp == 4.5 and back.speed == 2.0 and back.steering_angle == pytest.approx(0.2, abs=1e-12)
    stopped = convert.odometry_from_ros(through_cdr(convert.odometry_to_ros(
        CODEC, Odometry(stamp=5.0, speed=0.0, steering_angle=0.3), 0.25), ODOMETRY), steering)
    assert stopped.speed == 0.0 and stopped.steering_angle == pytest.approx(0.2)  # unobservable at rest: held
    msg.twist.twist.linear.x = math.nan
    with pytest.raises(ValueError):
        convert.odometry_from_ros(msg, steering)


def test_odometry_is_validated_without_the_steering_estimate_and_estimated_once():
    steering = convert.SteeringEstimate(wheelbase=0.25, min_speed=0.1, max_angle=0.34)
    msg = through_cdr(convert.odometry_to_ros(CODEC, Odometry(stamp=4.5, speed=2.0, steering_angle=0.2), 0.25),
                      ODOMETRY)
    motion = convert.motion_from_ros(msg)  # what the bridge does on Zenoh's thread
    assert steering.angle == 0.0 and motion.odometry.steering_angle == 0.0  # the estimate untouched
    odometry = convert.with_steering(motion, steering)  # the node's thread
    assert odometry.steering_angle == pytest.approx(0.2, abs=1e-12) == steering.angle
    assert (odometry.stamp, odometry.speed) == (4.5, 2.0)
    msg.header.stamp.sec = -1  # before the epoch: no stamp of ours
    with pytest.raises(ValueError):
        convert.motion_from_ros(msg)


def test_a_drive_command_round_trips_as_ackermann_drive_stamped():
    command = DriveCommand(stamp=7.125, speed=-0.75, steering_angle=0.25, source="mux")
    msg = through_cdr(convert.drive_to_ros(CODEC, command), ACKERMANN_DRIVE_STAMPED)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (7, 125_000_000, "base_link")
    assert (msg.drive.steering_angle_velocity, msg.drive.acceleration, msg.drive.jerk) == (0.0, 0.0, 0.0)
    assert convert.drive_from_ros(msg) == command  # both values are exact in float32


def test_the_clock_round_trips_to_the_nanosecond():
    back = convert.clock_from_ros(through_cdr(convert.clock_to_ros(CODEC, Clock(stamp=1234.000000001)), CLOCK))
    assert back.stamp == pytest.approx(1234.000000001, abs=1e-9)


def test_the_cars_clock_follows_the_least_delayed_stamp_and_never_jitters_back():
    clock = convert.CarClock(window=2.0)
    assert clock.tick(0.0) is None
    clock.observe(100.0, arrival=10.03)  # 30 ms late
    clock.observe(100.025, arrival=10.035)  # 10 ms late: the better bound
    assert clock.tick(10.05) == pytest.approx(100.04)
    assert clock.tick(12.15) == pytest.approx(102.14)
    clock.observe(101.9, arrival=12.1)  # 140 ms late; the good bound is about to leave the window
    assert clock.tick(12.2) == pytest.approx(102.14)  # 102.0 by the late stamp alone: held, never back
    assert clock.tick(12.5) == pytest.approx(102.3)
    clock.observe(3.0, arrival=20.0)  # a restarted car, its clock from 3 s
    assert clock.tick(22.1) == pytest.approx(5.1)


# ------------------------------------------------------------------ keys
def test_type_hashes_are_computed_as_published():
    # REP 2011's example and rmw_zenoh's documented keys; ackermann's as ackermann_msgs' Jazzy build reports it.
    assert CODEC.type_hash("std_msgs/msg/String") == \
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    assert CODEC.type_hash(ACKERMANN_DRIVE_STAMPED) == \
        "RIHS01_48ca7612a08d3bb72744fd98b71b7cf2ea24c6ad50fa4e1aa0bbad963c90d8cf"
    assert Codec("humble").type_hash(LASER_SCAN) == "TypeHashNotSupported"


def test_both_layouts_keys_and_what_collides():
    params = load(Ros2Params)
    bridge = ros_keys(params, CODEC)
    assert (bridge.scan, bridge.odom, bridge.drive, bridge.clock) == (
        "ros2/scan", "ros2/vesc/odom", "ros2/vesc/high_level/input/nav_0", None)
    rmw = ros_keys(params.model_copy(update={"layout": "rmw_zenoh", "domain_id": 7}), CODEC)
    assert rmw.scan == f"7/scan/sensor_msgs::msg::dds_::LaserScan_/{CODEC.type_hash(LASER_SCAN)}"
    assert dds_type_name(ACKERMANN_DRIVE_STAMPED) == "ackermann_msgs::msg::dds_::AckermannDriveStamped_"
    assert not collisions(bridge) and not collisions(rmw)
    bare = ros_keys(params.model_copy(update={"bridge_prefix": ""}), CODEC)  # the bridge without a namespace
    assert ("scan", "scan") in collisions(bare)
    health = ros_keys(params.model_copy(update={"bridge_prefix": "", "odom_topic": "/health/vesc"}), CODEC)
    assert ("health/vesc", "health/*") in collisions(health)


def bridge_args(**values) -> argparse.Namespace:
    base = dict(car=None, layout=None, bridge_prefix=None, domain_id=None, distro=None, clock_topic=None)
    return argparse.Namespace(**{**base, **values})


def test_the_bridge_refuses_a_configuration_whose_keys_collide_with_ours():
    with pytest.raises(ValueError, match="would share our keys.*scan on scan"):
        configure(bridge_args(bridge_prefix=""))
    with pytest.raises(ParamError):
        configure(bridge_args(car="no_such_car"))
    config = configure(bridge_args(car="f1tenth", layout="rmw_zenoh"))
    assert config.ros.drive.startswith("0/drive/ackermann_msgs::msg::dds_::AckermannDriveStamped_/RIHS01_")


def test_the_car_files_load_over_the_packaged_ones():
    mit, f1 = load_car("mit_racecar"), load_car("f1tenth")
    assert mit.car == load(CarParams)  # car.yaml is the MIT racecar's
    assert mit.ros2.drive_topic == "/vesc/high_level/input/nav_0" and f1.ros2.drive_topic == "/drive"
    assert f1.car.wheelbase == pytest.approx(0.3302) and f1.ros2.odom_wheelbase == 0.25
