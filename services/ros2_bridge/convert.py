"""ROS 2 messages (rosbags objects, see `cdr`) to and from our schemas, pure.

Frames and signs follow REP 103 (x forward, y left, z up; angles counter-clockwise, so a positive
steering angle turns left, as in our DriveCommand) and REP 105 (odometry in `odom`, the car's
twist in its `base_link`); a stamp is seconds of the car's clock (`header.stamp` as sec + nanosec).
Scans follow REP 117: NaN and +-inf ranges are "no return", which our JSON carries as null."""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from schemas import Clock, DriveCommand, LaserScan, Odometry
from services.ros2_bridge.cdr import ACKERMANN_DRIVE, ACKERMANN_DRIVE_STAMPED, CLOCK, LASER_SCAN, ODOMETRY, Codec

NANOSECONDS = 1_000_000_000
COVARIANCE_SIZE = 36  # geometry_msgs' 6x6 row-major covariances
CAR_FRAME = "base_link"  # REP 105
ODOM_FRAME = "odom"  # REP 105


# ------------------------------------------------------------------- time
def seconds(stamp: Any) -> float:
    """builtin_interfaces/msg/Time as seconds."""
    return stamp.sec + stamp.nanosec / NANOSECONDS


def ros_time(codec: Codec, t: float) -> Any:
    """Seconds as builtin_interfaces/msg/Time (nanosec in [0, 1e9), rounded to the nanosecond)."""
    total = round(t * NANOSECONDS)
    return codec.new("builtin_interfaces/msg/Time", sec=total // NANOSECONDS, nanosec=total % NANOSECONDS)


def header(codec: Codec, t: float, frame_id: str) -> Any:
    """A std_msgs/Header stamped `t` (s) in `frame_id`."""
    return codec.new("std_msgs/msg/Header", stamp=ros_time(codec, t), frame_id=frame_id)


# ------------------------------------------------------------------- scan
def ros_beams(msg: Any) -> tuple[float, float, list[float | None]]:
    """A sensor_msgs/LaserScan's (angle_min, angle_increment, ranges) as ours orders them: a scan
    swept clockwise (negative angle_increment: a LiDAR mounted upside down) is reversed into the
    counter-clockwise order ours needs, each beam keeping its angle; non-finite ranges are null.
    Its angle_max is then the last beam's angle, angle_min + (n - 1) * increment, as sensor_msgs
    defines beam i's angle (drivers round angle_max either way)."""
    ranges = np.asarray(msg.ranges, dtype=np.float64)
    angle_min, increment = float(msg.angle_min), float(msg.angle_increment)
    if increment < 0.0:
        angle_min, increment, ranges = angle_min + (len(ranges) - 1) * increment, -increment, ranges[::-1]
    return angle_min, increment, [float(r) if math.isfinite(r) else None for r in ranges]


def scan_from_ros(msg: Any) -> LaserScan:
    """sensor_msgs/LaserScan -> ours, its beams as `ros_beams` orders them. ValueError (pydantic's)
    if it is not a valid scan."""
    count = len(msg.ranges)
    if count < 2:
        raise ValueError(f"a scan needs at least 2 beams, got {count}")
    angle_min, increment, values = ros_beams(msg)
    return LaserScan(stamp=seconds(msg.header.stamp), frame_id=msg.header.frame_id or "laser",
                     angle_min=angle_min, angle_max=angle_min + (count - 1) * increment, angle_increment=increment,
                     time_increment=float(msg.time_increment), scan_time=float(msg.scan_time),
                     range_min=float(msg.range_min), range_max=float(msg.range_max), ranges=values)


def scan_to_ros(codec: Codec, scan: LaserScan) -> Any:
    """Ours -> sensor_msgs/LaserScan (float32); a null range is +inf, REP 117's "nothing within range_max"."""
    ranges = np.array([math.inf if r is None else r for r in scan.ranges], dtype=np.float32)
    return codec.new(LASER_SCAN, header=header(codec, scan.stamp, scan.frame_id), angle_min=scan.angle_min,
                     angle_max=scan.angle_max, angle_increment=scan.angle_increment,
                     time_increment=scan.time_increment, scan_time=scan.scan_time, range_min=scan.range_min,
                     range_max=scan.range_max, ranges=ranges, intensities=np.zeros(0, dtype=np.float32))


# --------------------------------------------------------------- odometry
@dataclass
class SteeringEstimate:
    """The steering angle behind a VESC odometry's yaw rate: vesc_to_odom publishes
    `yaw rate = speed * tan(steering) / wheelbase` (with its own `wheelbase` parameter). Below
    `min_speed` the yaw rate says nothing of the steering, so the last estimate holds."""

    wheelbase: float
    min_speed: float
    max_angle: float
    angle: float = 0.0

    def update(self, speed: float, yaw_rate: float) -> float:
        """The steering angle (rad) behind `yaw_rate` (rad/s) at `speed` (m/s), clamped to the car's; below `min_speed`,
        the last one."""
        if abs(speed) >= self.min_speed:
            angle = math.atan(self.wheelbase * yaw_rate / speed)
            self.angle = max(-self.max_angle, min(self.max_angle, angle))
        return self.angle


@dataclass(frozen=True)
class RosMotion:
    """A nav_msgs/Odometry read and validated, all but the steering angle, which takes the bridge's
    running estimate (`with_steering`): the part that is pure, so done on Zenoh's thread."""

    odometry: Odometry  # steering_angle 0: not yet estimated
    yaw_rate: float


def motion_from_ros(msg: Any) -> RosMotion:
    """nav_msgs/Odometry -> ours but its steering angle: the forward speed is the twist's x in the
    child (body) frame (REP 105). ValueError (a ValidationError included) if it is no odometry of ours."""
    twist = msg.twist.twist
    speed, yaw_rate = float(twist.linear.x), float(twist.angular.z)
    if not (math.isfinite(speed) and math.isfinite(yaw_rate)):
        raise ValueError(f"odometry twist not finite: speed {speed}, yaw rate {yaw_rate}")
    return RosMotion(Odometry(stamp=seconds(msg.header.stamp), speed=speed, steering_angle=0.0), yaw_rate)


def with_steering(motion: RosMotion, steering: SteeringEstimate) -> Odometry:
    """The odometry with the steering angle behind its yaw rate (`steering`, which it updates). The
    angle is finite and within the car's limits by construction, so the message stays valid."""
    angle = steering.update(motion.odometry.speed, motion.yaw_rate)
    return motion.odometry.model_copy(update={"steering_angle": angle})


def odometry_from_ros(msg: Any, steering: SteeringEstimate) -> Odometry:
    """nav_msgs/Odometry -> ours, the steering angle from the yaw rate (`SteeringEstimate`, which it updates)."""
    return with_steering(motion_from_ros(msg), steering)


def odometry_to_ros(codec: Codec, odom: Odometry, wheelbase: float) -> Any:
    """Ours -> nav_msgs/Odometry as vesc_to_odom publishes it (twist only; the pose is the car's own
    dead reckoning, which ours does not carry, left at the origin)."""
    t = codec.types
    vector = t["geometry_msgs/msg/Vector3"]
    twist = t["geometry_msgs/msg/Twist"](
        linear=vector(x=odom.speed, y=0.0, z=0.0),
        angular=vector(x=0.0, y=0.0, z=odom.speed * math.tan(odom.steering_angle) / wheelbase))
    pose = t["geometry_msgs/msg/Pose"](position=t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                                       orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
    covariance = np.zeros(COVARIANCE_SIZE, dtype=np.float64)
    return codec.new(ODOMETRY, header=header(codec, odom.stamp, ODOM_FRAME), child_frame_id=CAR_FRAME,
                     pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=covariance),
                     twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=covariance.copy()))


# ------------------------------------------------------------------ drive
def drive_to_ros(codec: Codec, command: DriveCommand, frame_id: str = CAR_FRAME) -> Any:
    """Ours -> ackermann_msgs/AckermannDriveStamped, stamped with the command's stamp (the car's clock).
    Steering velocity, acceleration and jerk 0: ackermann_msgs' "as fast as the car allows", whose own
    limits (the VESC smoother) stay in charge."""
    drive = codec.new(ACKERMANN_DRIVE, steering_angle=command.steering_angle, steering_angle_velocity=0.0,
                      speed=command.speed, acceleration=0.0, jerk=0.0)
    return codec.new(ACKERMANN_DRIVE_STAMPED, header=header(codec, command.stamp, frame_id), drive=drive)


def drive_from_ros(msg: Any, source: str = "mux") -> DriveCommand:
    """ackermann_msgs/AckermannDriveStamped -> ours (what the car would execute)."""
    return DriveCommand(stamp=seconds(msg.header.stamp), speed=float(msg.drive.speed),
                        steering_angle=float(msg.drive.steering_angle), source=source)


# ------------------------------------------------------------------ clock
def clock_from_ros(msg: Any) -> Clock:
    """rosgraph_msgs/Clock -> ours."""
    return Clock(stamp=seconds(msg.clock))


def clock_to_ros(codec: Codec, clock: Clock) -> Any:
    """Ours -> rosgraph_msgs/Clock."""
    return codec.new(CLOCK, clock=ros_time(codec, clock.stamp))


RESTART_S = 1.0  # s the car's time may seem to go back before it is taken for a restarted car, not jitter


class CarClock:
    """The car's time without a /clock: a message stamped `t` that arrives at local time `m` (any
    monotonic clock) says the car's clock read at least `t` then, so `now(m') = m' + max(t - m)`,
    the max over the arrivals of the last `window` seconds: the least-delayed message bounds it best,
    and a car whose clock jumps back (it restarted) is followed once the window has passed."""

    def __init__(self, window: float) -> None:
        self.window = window
        self._offsets: deque[tuple[float, float]] = deque()  # (arrival, stamp - arrival), offsets decreasing
        self._published: float | None = None

    def observe(self, stamp: float, arrival: float) -> None:
        """A message stamped `stamp` (the car's clock, s) arrived at local time `arrival` (s)."""
        offset = stamp - arrival
        while self._offsets and self._offsets[-1][1] <= offset:
            self._offsets.pop()  # never the max again: this one is newer and at least as large
        self._offsets.append((arrival, offset))

    def now(self, local: float) -> float | None:
        """The car's time at local time `local`: `local` plus the largest offset seen in the last `window` s (the newest
        offset if all are older); None before any message."""
        while len(self._offsets) > 1 and self._offsets[0][0] < local - self.window:
            self._offsets.popleft()
        return local + self._offsets[0][1] if self._offsets else None

    def tick(self, local: float) -> float | None:
        """The time to publish now: `now`, never earlier than the last one published (services take
        time going back for a new car) unless it went back by more than RESTART_S: the car restarted."""
        now = self.now(local)
        if now is None:
            return None
        if self._published is not None and self._published - RESTART_S <= now < self._published:
            now = self._published
        self._published = now
        return now
