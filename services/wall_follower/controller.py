"""The seed's wall-following law (section 2.2, eq. 2), with a signed error:

    e = d_desired - d_estimated
    steering = -side * (Kp * e + Ki * integral(e)) + Kd * slope

`side` is +1 for the left wall, -1 for the right (MIT convention); steering is
positive to the left. Too far from a left wall (e < 0) steers left, toward
it; the slope term turns the car parallel to the wall on either side.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.params import WallFollowerParams
from schemas import WallLine


@dataclass(frozen=True)
class Steer:
    speed: float
    steering_angle: float
    error: float | None  # None when no wall was seen


class SeedPD:
    def __init__(self, params: WallFollowerParams, max_steering_angle: float) -> None:
        self.params = params
        self.max_steering_angle = max_steering_angle
        self.integral = 0.0
        self.last_stamp: float | None = None

    def update(self, stamp: float, wall: WallLine | None) -> Steer:
        p = self.params
        if wall is None:  # nothing to follow: hold the wheel straight, keep going
            self.last_stamp = stamp
            return Steer(p.velocity, 0.0, None)
        error = p.desired_distance - wall.distance
        if self.last_stamp is not None and stamp > self.last_stamp:
            self.integral += error * (stamp - self.last_stamp)
        self.last_stamp = stamp
        steering = -p.side * (p.kp * error + p.ki * self.integral) + p.kd * wall.slope
        return Steer(p.velocity, float(np.clip(steering, -self.max_steering_angle, self.max_steering_angle)), error)
