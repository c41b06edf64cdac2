"""Recordings for the replay tests (unit and integration): a ROS 2 bag written with
mcap-ros2-support, as a real car's would be, and a recording of the pure cores (sim,
perception, wall follower, safety in one process) written as `racecar record` writes one."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from racecar.recording.record import Recording
from runtime import keys
from runtime.params import (
    CarParams,
    LidarParams,
    PerceptionParams,
    SafetyParams,
    SimParams,
    WallFollowerParams,
    load,
    whole_steps,
)
from schemas import Clock, DriveCommand, LaserScan, Odometry, decode, encode
from services.perception.estimate import Perception
from services.safety.assessment import motion
from services.safety.policies import make_policy
from services.sim.courses import get_course
from services.sim.simulator import Simulator
from services.wall_follower.followers import make_follower

SEPARATOR = "=" * 80
TIME_MSG = "int32 sec\nuint32 nanosec\n"
HEADER_MSG = f"builtin_interfaces/Time stamp\nstring frame_id\n{SEPARATOR}\nMSG: builtin_interfaces/Time\n{TIME_MSG}"
LASER_SCAN_MSG = (
    "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n"
    "float32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\n"
    f"float32[] ranges\nfloat32[] intensities\n{SEPARATOR}\nMSG: std_msgs/Header\n{HEADER_MSG}")
ODOMETRY_MSG = (
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
    "geometry_msgs/TwistWithCovariance twist\n"
    f"{SEPARATOR}\nMSG: std_msgs/Header\n{HEADER_MSG}"
    f"{SEPARATOR}\nMSG: geometry_msgs/PoseWithCovariance\ngeometry_msgs/Pose pose\nfloat64[36] covariance\n"
    f"{SEPARATOR}\nMSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"
    f"{SEPARATOR}\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
    f"{SEPARATOR}\nMSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
    f"{SEPARATOR}\nMSG: geometry_msgs/TwistWithCovariance\ngeometry_msgs/Twist twist\nfloat64[36] covariance\n"
    f"{SEPARATOR}\nMSG: geometry_msgs/Twist\ngeometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n"
    f"{SEPARATOR}\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n")

BAG_START_NS = 1_700_000_000 * 1_000_000_000  # a real car's header stamps are Unix time
BAG_BEAMS = 541  # a Hokuyo UST-10LX at 0.5 degree: not our sim's 1081, so perception must take the bag's geometry
BAG_RATE_HZ = 20.0
BAG_SPEED = 1.0  # m/s, odometry's forward speed
BAG_YAW_RATE = 0.2  # rad/s
WALL_RIGHT_M = 1.0  # a straight wall this far on the right, parallel to the car


def ros_stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def corridor_ranges(angles: np.ndarray) -> list[float]:
    """A straight wall WALL_RIGHT_M on the right; nothing (inf, as ROS drivers say it) elsewhere;
    a NaN beam straight ahead, as some drivers report a failed return."""
    with np.errstate(divide="ignore"):
        right = np.where(np.sin(angles) < -1e-3, WALL_RIGHT_M / -np.sin(angles), np.inf)
    ranges = [float(r) if r < 30.0 else math.inf for r in right]
    ranges[len(ranges) // 2] = math.nan
    return ranges


def write_ros2_bag(path: Path, scans: int, odom_topic: str | None = "/odom", clockwise: bool = False) -> Path:
    """A ROS 2 MCAP bag as a real car records one: CDR LaserScan on /scan at BAG_RATE_HZ, and
    Odometry on `odom_topic` (None: none) just before each scan."""
    from mcap_ros2.writer import Writer

    fov = math.radians(270.0)
    increment = fov / (BAG_BEAMS - 1)
    angles = -fov / 2 + increment * np.arange(BAG_BEAMS)
    ranges = corridor_ranges(angles)
    if clockwise:  # a scanner turning the other way: angles from +135 to -135 degrees
        ranges, start, increment = ranges[::-1], fov / 2, -increment
    else:
        start = -fov / 2
    period_ns = int(1e9 / BAG_RATE_HZ)
    with open(path, "wb") as f:
        writer = Writer(f)
        scan_schema = writer.register_msgdef("sensor_msgs/msg/LaserScan", LASER_SCAN_MSG)
        odom_schema = writer.register_msgdef("nav_msgs/msg/Odometry", ODOMETRY_MSG)
        for i in range(scans):
            stamp = BAG_START_NS + i * period_ns
            log_time = stamp + period_ns // 10  # recorded a little after it was taken
            if odom_topic is not None:
                writer.write_message(odom_topic, odom_schema, {
                    "header": {"stamp": ros_stamp(stamp), "frame_id": "odom"}, "child_frame_id": "base_link",
                    "pose": {"pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
                                      "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                             "covariance": [0.0] * 36},
                    "twist": {"twist": {"linear": {"x": BAG_SPEED, "y": 0.0, "z": 0.0},
                                        "angular": {"x": 0.0, "y": 0.0, "z": BAG_YAW_RATE}},
                              "covariance": [0.0] * 36}}, log_time=log_time)
            writer.write_message("/scan", scan_schema, {
                "header": {"stamp": ros_stamp(stamp), "frame_id": "laser"}, "angle_min": start,
                "angle_max": start + increment * (BAG_BEAMS - 1), "angle_increment": increment,
                "time_increment": 0.0, "scan_time": 1.0 / BAG_RATE_HZ, "range_min": 0.06, "range_max": 30.0,
                "ranges": ranges, "intensities": []}, log_time=log_time + 1)
        writer.finish()
    return path


def write_core_recording(path: Path, duration: float, perception: PerceptionParams | None = None,
                         safety: SafetyParams | None = None, course: str = "loop") -> Path:
    """The pure cores in lockstep, recorded as the nodes would have published it: per scan the
    sim's scan then its odometry (the sim's order at zero LiDAR latency), perception's and
    safety's answers computed with the odometry and navigation request that came before the
    scan, and the follower's request after; the clock every clock period. The safety parameters
    used are written as metadata, as `racecar record` does."""
    car, lidar, sim_params = load(CarParams), load(LidarParams), load(SimParams)
    perception = perception or load(PerceptionParams)
    safety = safety or load(SafetyParams)
    track = get_course(course)
    sim = Simulator(track.world(), car, lidar, track.starts["right"], seed=0)
    follower = make_follower(load(WallFollowerParams), car)
    perceiver = Perception(perception, car, lidar.beam_angles)
    policy = make_policy(safety, car, 1.0 / lidar.rate_hz)
    dt = sim_params.physics_dt
    per_scan = whole_steps(1.0 / lidar.rate_hz, dt, "LiDAR period")
    per_clock = whole_steps(sim_params.clock_period, dt, "clock period")
    odom: Odometry | None = None
    requested = (0.0, None)
    log_ns, step = 0, 0
    with open(path, "wb") as f:
        recording = Recording(f)
        recording.metadata("params/safety", safety.model_dump())

        def put(key: str, message) -> None:
            nonlocal log_ns
            log_ns += 1000  # a microsecond apart: order is what matters
            recording.add(key, encode(message), log_ns)

        while sim.time < duration:
            sim.step(dt)
            step += 1
            log_ns = max(log_ns, int(sim.time * 1e9))
            if step % per_clock == 0:
                put(keys.CLOCK, Clock(stamp=sim.time))
            if step % per_scan:
                continue
            scan = LaserScan(stamp=sim.time, angle_min=lidar.angle_min,
                             angle_max=lidar.angle_min + lidar.angle_increment * (lidar.beams - 1),
                             angle_increment=lidar.angle_increment, scan_time=1.0 / lidar.rate_hz,
                             range_min=lidar.range_min, range_max=lidar.range_max, ranges=sim.scan().tolist())
            put(keys.SCAN, scan)
            scan = decode(LaserScan, encode(scan))  # as the nodes get it: float32 ranges, infinities kept
            angles, ranges = scan.angles(), scan.ranges_array()
            verdict = policy.assess(scan.stamp, angles, ranges, motion(odom, *requested))
            wall = perceiver.update(scan.stamp, ranges, odom)
            odom = Odometry(stamp=sim.time, speed=sim.truth.speed, steering_angle=sim.truth.steering)
            put(keys.ODOM, odom)
            put(keys.SAFETY_STATUS, verdict.status(scan.stamp, safety.controller))
            put(keys.WALL, wall)
            plan = follower.update(wall)
            requested = (plan.speed, plan.steering_angle)
            put(keys.DRIVE_NAV, DriveCommand(stamp=scan.stamp, speed=plan.speed, steering_angle=plan.steering_angle,
                                             source="nav_0"))
            sim.set_command(0.0 if verdict.engaged else plan.speed, plan.steering_angle)
        recording.finish()
    return path
