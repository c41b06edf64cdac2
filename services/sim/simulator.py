"""The simulated car in its world: vehicle state, commanded actuation,
collisions and sensing. Pure: time advances only when `step()` is called."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from racecar.params import CarParams, LidarParams
from services.sim.geometry import Footprint, Pose, World, footprint_contact
from services.sim.lidar import Lidar
from services.sim.vehicle import advance

TIME_DECIMALS = 9  # sim time is kept to the nanosecond, so 4000 steps of 5 ms are exactly 20 s


@dataclass
class Truth:
    pose: Pose
    speed: float = 0.0
    steering: float = 0.0
    collided: bool = False
    collision_point: tuple[float, float] | None = None
    distance: float = 0.0


class Simulator:
    def __init__(self, world: World, car: CarParams, lidar: LidarParams, start: Pose, seed: int = 0) -> None:
        self.world = world
        self.car = car
        self.lidar = Lidar(lidar, car.lidar_x, np.random.default_rng(seed))
        self.footprint = Footprint(-car.rear_axle_to_back, car.rear_axle_to_front, car.width / 2)
        self.time = 0.0
        self.truth = Truth(start)
        self.command = (0.0, 0.0)
        contact = footprint_contact(world, start, self.footprint)
        if contact is not None:
            raise ValueError(f"start pose ({start.x}, {start.y}, {start.yaw}) overlaps the map at {contact}")

    def set_command(self, speed: float, steering: float) -> None:
        """Clamp to the car's limits: the servo and the VESC cannot do more."""
        if not (math.isfinite(speed) and math.isfinite(steering)):
            raise ValueError("drive command must be finite")
        self.command = (
            float(np.clip(speed, -self.car.max_speed, self.car.max_speed)),
            float(np.clip(steering, -self.car.max_steering_angle, self.car.max_steering_angle)),
        )

    def step(self, dt: float) -> None:
        self.time = round(self.time + dt, TIME_DECIMALS)
        t = self.truth
        if t.collided:  # a crashed car stays where it hit, stopped
            t.speed = 0.0
            return
        t.speed, t.steering = self.command
        pose = advance(t.pose, t.speed, t.steering, self.car.wheelbase, dt)
        contact = footprint_contact(self.world, pose, self.footprint)
        if contact is not None:
            t.collided, t.collision_point, t.speed = True, contact, 0.0
            return
        t.distance += math.hypot(pose.x - t.pose.x, pose.y - t.pose.y)
        t.pose = pose

    def scan(self) -> np.ndarray:
        return self.lidar.scan(self.world, self.truth.pose)

    def wall_distances(self, fan_beams: int) -> tuple[float | None, float | None]:
        return self.lidar.wall_distances(self.world, self.truth.pose, fan_beams)
