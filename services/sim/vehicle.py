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
        return Pose(pose.x + distance * math.cos(pose.yaw), pose.y + distance * math.sin(pose.yaw),
                    wrap_angle(pose.yaw))
    yaw = pose.yaw + distance * curvature
    radius = 1.0 / curvature
    return Pose(
        pose.x + radius * (math.sin(yaw) - math.sin(pose.yaw)),
        pose.y - radius * (math.cos(yaw) - math.cos(pose.yaw)),
        wrap_angle(yaw),
    )


def wrap_angle(angle: float) -> float:
    """The same angle in (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))
