"""2-D frame changes (REP 103: x forward, y left, angles counter-clockwise),
on scalars or numpy arrays alike. The one place the rotation is written."""
from __future__ import annotations

import numpy as np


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
    if abs(curvature) < 1e-9:
        return lengths, np.zeros_like(lengths), yaw
    return np.sin(yaw) / curvature, (1.0 - np.cos(yaw)) / curvature, yaw


def from_frame(x, y, origin_x, origin_y, yaw):
    """(x, y) given in the frame at (origin_x, origin_y) turned by `yaw`, in the world."""
    c, s = np.cos(yaw), np.sin(yaw)
    return origin_x + c * x - s * y, origin_y + s * x + c * y
