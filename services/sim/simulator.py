"""The simulated car in its world: actuated bicycle model, collisions at
every physics step, sensing. Pure: time advances only when `step()` is called."""
from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from runtime.params import CarParams, LidarParams
from schemas.messages import MAX_RECENT_RESTS
from services.sim import dynamics
from services.sim.geometry import Footprint, Pose
from services.sim.lidar import Lidar
from services.sim.vehicle import Actuators, advance_arc
from services.sim.watchdog import CommandWatchdog
from services.sim.world import WorldView

POSE_HISTORY_STEPS = 64  # steps of poses kept for a sweeping LiDAR (0.32 s at 200 Hz, a 25 ms sweep's many times)
TIME_DECIMALS = 9  # sim time is kept to the nanosecond, so 4000 steps of 5 ms are exactly 20 s


@dataclass
class Truth:
    """The car's ground truth: pose (rear axle), speed, steering, collision, distance driven, the body's motion, the
    smallest obstacle clearance since last read, and its last stops."""

    pose: Pose
    speed: float = 0.0
    steering: float = 0.0
    collided: bool = False
    collision_point: tuple[float, float] | None = None
    distance: float = 0.0
    # How the body moves (services/sim/dynamics.py; the kinematic model's wheels never slip):
    slip_angle: float = 0.0  # rad, between the heading and the velocity at the centre of gravity
    yaw_rate: float = 0.0  # rad/s
    lateral_acceleration: float = 0.0  # m/s^2, left positive
    sliding: bool = False  # an axle at its friction limit
    min_clearance: float | None = None  # footprint to nearest obstacle surface since the last read
    # (sim time, distance driven) of the car's last few stops, oldest first: the first after a fault is still
    # there if the car has twitched and stopped again by the time anyone reads it (SimStatus.recent_rests).
    rests: deque[tuple[float, float]] = field(default_factory=lambda: deque(maxlen=MAX_RECENT_RESTS))

    @property
    def came_to_rest(self) -> tuple[float, float] | None:
        """(sim time, distance driven) when the car last stopped moving."""
        return self.rests[-1] if self.rests else None

    def rest(self, time: float, distance: float) -> None:
        """Note a stop at sim time `time`, `distance` m driven."""
        self.rests.append((time, distance))


class Simulator:
    """One car in its world: actuators, kinematic or single-track dynamics, a collision check at every physics step,
    LiDAR and watchdog; time advances only in `step`."""

    def __init__(self, world: WorldView, car: CarParams, lidar: LidarParams, start: Pose, seed: int = 0) -> None:
        self.world = world
        self.car = car
        self.lidar = Lidar(lidar, car.lidar_x, np.random.default_rng(seed))
        self.footprint = Footprint(-car.rear_axle_to_back, car.rear_axle_to_front, car.width / 2)
        self.actuators = Actuators(car)
        self.watchdog = CommandWatchdog(car.command_timeout)
        self.time = 0.0
        self.truth = Truth(start)
        self.body = self._body_at(start)
        self.history: deque[tuple[float, Pose]] = deque([(0.0, start)], maxlen=POSE_HISTORY_STEPS)
        self.check_pose(start)

    def check_pose(self, pose: Pose) -> None:
        """ValueError if `pose` is not finite, or the footprint there touches the map or an obstacle."""
        if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw)):
            raise ValueError(f"pose must be finite, got {pose}")
        contact = self.world.contact(pose, self.footprint)
        if contact is not None:
            raise ValueError(f"pose ({pose.x:g}, {pose.y:g}, {pose.yaw:g}) overlaps the map or an obstacle "
                             f"at ({contact[0]:.2f}, {contact[1]:.2f})")

    def check_start(self, pose: Pose) -> None:
        """A run's start: a valid pose (check_pose) from which the LiDAR sees a wall. A map's background
        (Levine's grey, round the building) is free by its thresholds, as map_server reads them, but a car
        put there sees nothing, and its run would measure nothing."""
        self.check_pose(pose)
        if not (self.lidar.true_ranges(self.world, pose) <= self.lidar.params.range_max).any():
            raise ValueError(f"pose ({pose.x:g}, {pose.y:g}, {pose.yaw:g}) sees no wall within the LiDAR's "
                             f"{self.lidar.params.range_max:g} m: it is outside the map's walls (its unknown, "
                             "grey space?)")

    def set_command(self, speed: float, steering: float, stamp: float | None = None) -> bool:
        """Obey a drive command (stamped `stamp`, default now); False, and ignored,
        when it would move the car but is older than the watchdog's timeout (a
        late stop is still obeyed)."""
        if not (math.isfinite(speed) and math.isfinite(steering)):
            raise ValueError("drive command must be finite")
        if stamp is not None and speed != 0.0 and not self.watchdog.fresh(self.time, stamp):
            return False
        self.watchdog.feed(self.time)
        self.actuators.command(self.time, speed, steering)
        return True

    def reset(self, pose: Pose) -> None:
        """Place the car at rest at `pose` (like ROS /initialpose); clears a collision."""
        self.check_pose(pose)
        self.actuators.stop_now()
        self.truth = Truth(pose)
        self.body = self._body_at(pose)
        self.history = deque([(self.time, pose)], maxlen=POSE_HISTORY_STEPS)  # no sweep across a jump

    def _body_at(self, pose: Pose) -> dynamics.BodyState | None:
        """The single-track model's state, at rest with its rear axle at `pose` (None: kinematic)."""
        if self.car.model != "single_track":
            return None
        params = self.car.single_track
        assert params is not None  # CarParams requires the section of a single-track car
        return dynamics.at_rear_axle(params, pose)

    def _move(self, t: Truth, v0: float, distance: float, steering: float, speed: float, dt: float) -> Pose:
        """Where the step takes the rear axle, the body's motion noted in `t`."""
        if self.body is None:  # the kinematic bicycle: an exact arc, no slip
            curvature = math.tan(steering) / self.car.wheelbase
            t.yaw_rate, t.lateral_acceleration = speed * curvature, speed * speed * curvature
            return advance_arc(t.pose, distance, curvature)
        params = self.car.single_track
        assert params is not None  # a body is kept only for a single-track car (_body_at)
        body, motion = dynamics.step(params, self.body, v0, speed, steering, dt)
        self.body = body
        t.slip_angle, t.yaw_rate = body.slip_angle, body.yaw_rate
        t.lateral_acceleration, t.sliding = motion.lateral_acceleration, motion.sliding
        return dynamics.rear_axle(params, body)

    def step(self, dt: float) -> None:
        """Advance `dt` s: the watchdog, the actuators, the move, then the collision check; a crashed car stays where it
        hit."""
        t = self.truth
        now = self.time
        self.time = round(now + dt, TIME_DECIMALS)
        if t.collided:  # a crashed car stays where it hit, stopped
            return
        if self.watchdog.expired(now):
            self.actuators.brake()
        v0 = self.actuators.speed
        distance, steering, speed = self.actuators.step(now, dt)
        pose = self._move(t, v0, distance, steering, speed, dt)
        t.steering = steering
        contact = self.world.contact(pose, self.footprint)
        if contact is not None:
            self.crash(contact)  # stopped where it was before the step that hit
            return
        if t.speed != 0.0 and speed == 0.0:
            t.rest(self.time, t.distance + abs(distance))
        t.speed = speed
        t.distance += abs(distance)
        t.pose = pose
        self.history.append((self.time, pose))
        clearance = self.world.obstacle_clearance(pose, self.footprint)
        if clearance is not None and (t.min_clearance is None or clearance < t.min_clearance):
            t.min_clearance = clearance

    def crash(self, point: tuple[float, float] | None) -> None:
        """Stop the car where it is, collided at `point`, until a reset."""
        t = self.truth
        if t.collided:
            return
        t.collided, t.collision_point, t.speed = True, point, 0.0
        self.body = self._body_at(t.pose)
        t.rest(self.time, t.distance)
        self.actuators.stop_now()

    def take_min_clearance(self) -> float | None:
        """The smallest obstacle clearance since the last call (then starts over)."""
        value, self.truth.min_clearance = self.truth.min_clearance, None
        return value

    def pose_at(self, time: float) -> Pose:
        """The rear axle's pose at `time` within the last POSE_HISTORY_STEPS steps, linear between two
        steps (the nearest end outside them)."""
        history = self.history
        if time <= history[0][0]:
            return history[0][1]
        if time > history[-1][0]:
            return history[-1][1]
        k = bisect.bisect_left(history, time, key=lambda entry: entry[0])  # the first step at or after `time`
        (t0, a), (t1, b) = history[k - 1], history[k]
        u = (time - t0) / (t1 - t0) if t1 > t0 else 1.0
        turn = math.atan2(math.sin(b.yaw - a.yaw), math.cos(b.yaw - a.yaw))
        return Pose(a.x + u * (b.x - a.x), a.y + u * (b.y - a.y), a.yaw + u * turn)

    def swept_ranges(self, start: float) -> np.ndarray:
        """The true ranges of a scan whose first beam was taken at `start`, each beam at its own time."""
        return self.lidar.swept_ranges(self.world, self.pose_at, start)

    def scan(self) -> np.ndarray:
        """A measured scan from the car's pose now, every beam from that pose (no sweep)."""
        return self.lidar.scan(self.world, self.truth.pose)

    def wall_distances(self, fan_beams: int) -> tuple[float | None, float | None]:
        """The true distance to the nearest wall on the left and on the right (obstacles ignored), over `fan_beams`
        beams a side; None beyond range_max."""
        return self.lidar.wall_distances(self.world, self.truth.pose, fan_beams)
