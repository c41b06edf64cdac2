"""Kinematic bicycle model referenced to the rear axle, integrated exactly
for a constant speed and steering angle over each step."""
from __future__ import annotations

import math

from services.sim.geometry import Pose

STRAIGHT_EPS = 1e-9  # |tan(steering)| below this: drive straight (avoids R = inf)


def advance(pose: Pose, speed: float, steering: float, wheelbase: float, dt: float) -> Pose:
    distance = speed * dt
    curvature = math.tan(steering) / wheelbase
    if abs(curvature) < STRAIGHT_EPS:
        return Pose(pose.x + distance * math.cos(pose.yaw), pose.y + distance * math.sin(pose.yaw), pose.yaw)
    yaw = pose.yaw + distance * curvature
    radius = 1.0 / curvature
    return Pose(
        pose.x + radius * (math.sin(yaw) - math.sin(pose.yaw)),
        pose.y - radius * (math.cos(yaw) - math.cos(pose.yaw)),
        math.atan2(math.sin(yaw), math.cos(yaw)),
    )
