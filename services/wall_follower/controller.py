"""The seed's wall-following law (section 2.2, eq. 2), with a signed error:

    e = d_desired - d_estimated
    steering = -side * (Kp * e + Ki * integral(e)) + Kd * slope

`side` is +1 for the left wall, -1 for the right (MIT convention); steering is
positive to the left. Too far from a left wall (e < 0) steers left, toward
it; the slope term turns the car parallel to the wall on either side. The
wall is the seed's least-squares fit (`WallEstimate.left` / `right`).
"""
from __future__ import annotations

import numpy as np

from runtime.params import CarParams, WallFollowerParams
from schemas import FollowerMode, WallEstimate
from services.wall_follower.plan import Plan


class SeedPD:
    """The seed's law on perception's least-squares fit of the followed wall, at `velocity`, the
    steering clipped to the car's lock; straight ahead while that wall is not seen."""

    def __init__(self, params: WallFollowerParams, car: CarParams) -> None:
        self.params = params
        self.max_steering_angle = car.max_steering_angle
        self.integral = 0.0
        self.last_stamp: float | None = None

    def update(self, estimate: WallEstimate) -> Plan:
        """The steering for this scan's fit; the integral adds the error over the sim time since the last scan."""
        p, stamp = self.params, estimate.stamp
        wall = estimate.wall(p.side)
        if wall is None:  # nothing to follow: hold the wheel straight, keep going
            self.last_stamp = stamp
            return Plan(p.velocity, 0.0, None, None, FollowerMode.SEED)
        error = p.desired_distance - wall.distance
        if self.last_stamp is not None and stamp > self.last_stamp:
            self.integral += error * (stamp - self.last_stamp)
        self.last_stamp = stamp
        steering = -p.side * (p.kp * error + p.ki * self.integral) + p.kd * wall.slope
        steering = float(np.clip(steering, -self.max_steering_angle, self.max_steering_angle))
        return Plan(p.velocity, steering, error, wall.distance, FollowerMode.SEED)
