"""2-D frame changes (REP 103: x forward, y left, angles counter-clockwise),
on scalars or numpy arrays alike, and (`arc_pose`, `point_from_frame`) on one
point in plain floats, which a per-scan prediction needs without the cost of arrays.
The one module the rotation is written in."""
from __future__ import annotations

import math

import numpy as np

STRAIGHT_CURVATURE = 1e-9  # 1/m, below this an arc is a straight line (its sin(k s)/k is s to rounding)


def rotate(x, y, angle):
    """(x, y) rotated by `angle`."""
    c, s = np.cos(angle), np.sin(angle)
    return c * x - s * y, s * x + c * y


def to_frame(x, y, origin_x, origin_y, yaw):
    """World (x, y) in the frame at (origin_x, origin_y) turned by `yaw`."""
    return rotate(x - origin_x, y - origin_y, -yaw)


def arc_poses(curvature: float, lengths):
    """Poses (x, y, yaw) reached after signed arc lengths along a constant-curvature path
    that starts at the origin heading along x (the bicycle model's rear axle)."""
    yaw = curvature * lengths
    if abs(curvature) < STRAIGHT_CURVATURE:
        return lengths, np.zeros_like(lengths), yaw
    return np.sin(yaw) / curvature, (1.0 - np.cos(yaw)) / curvature, yaw


def from_frame(x, y, origin_x, origin_y, yaw):
    """(x, y) given in the frame at (origin_x, origin_y) turned by `yaw`, in the world."""
    c, s = np.cos(yaw), np.sin(yaw)
    return origin_x + c * x - s * y, origin_y + s * x + c * y


def arc_pose(curvature: float, length: float) -> tuple[float, float, float]:
    """`arc_poses` of one length, in plain floats (a control loop's per-scan prediction: no arrays)."""
    yaw = curvature * length
    if abs(curvature) < STRAIGHT_CURVATURE:
        return length, 0.0, yaw
    return math.sin(yaw) / curvature, (1.0 - math.cos(yaw)) / curvature, yaw


def point_from_frame(x: float, y: float, origin_x: float, origin_y: float, yaw: float) -> tuple[float, float]:
    """`from_frame` of one point, in plain floats."""
    c, s = math.cos(yaw), math.sin(yaw)
    return origin_x + c * x - s * y, origin_y + s * x + c * y
