"""The local map's free-travel search, compiled with numba. Per steering arc
and direction, poses are checked in order and the search stops at the first
blocked one (the clearance is the travel before it, so later poses cannot
change it); per pose, at the first outline point some keyframe's beam
returned from. `local_map.LocalMap` documents the rule."""
from __future__ import annotations

import math

import numba
import numpy as np

from runtime.frames import STRAIGHT_CURVATURE


@numba.njit(cache=True, nogil=True)
def point_free(wx, wy, frames, ranges, a0, da, tolerance, lidar_x, back, front, half_width):  # pragma: no cover
    """Whether the odometry-frame point is free: some keyframe's beam passed it by more than
    `tolerance` (or the car stood on it then), and no keyframe's beam returned within it.
    `frames` rows are the keyframes' LiDAR poses (x, y, yaw), `ranges` their scans."""
    free = False
    count = ranges.shape[1]
    for f in range(frames.shape[0]):
        c, s = math.cos(-frames[f, 2]), math.sin(-frames[f, 2])
        rx, ry = wx - frames[f, 0], wy - frames[f, 1]
        fx, fy = c * rx - s * ry, s * rx + c * ry
        if fx + lidar_x >= -back and fx + lidar_x <= front and abs(fy) <= half_width:
            free = True  # where the car stood: its own body hides it from its LiDAR
        index = int(np.rint((math.atan2(fy, fx) - a0) / da))
        if index < 0 or index >= count:
            continue
        rho, r = math.hypot(fx, fy), ranges[f, index]
        if abs(r - rho) <= tolerance:
            return False
        if r > rho + tolerance:
            free = True
    return free


@numba.njit(cache=True, nogil=True)
def pose_free(curvature, length, pose, outline, frames, ranges, a0, da, tolerance, lidar_x, back, front,
              half_width):  # pragma: no cover - compiled
    """Whether every outline point (rear-axle frame) is free with the car `length` m along the
    arc of `curvature` from its pose now (`pose`: x, y, yaw in the odometry frame)."""
    yaw = curvature * length
    if abs(curvature) < STRAIGHT_CURVATURE:
        px, py = length, 0.0
    else:
        px, py = math.sin(yaw) / curvature, (1.0 - math.cos(yaw)) / curvature
    c, s = math.cos(yaw), math.sin(yaw)
    cw, sw = math.cos(pose[2]), math.sin(pose[2])
    for k in range(outline.shape[0]):
        ox, oy = px + c * outline[k, 0] - s * outline[k, 1], py + s * outline[k, 0] + c * outline[k, 1]
        wx, wy = pose[0] + cw * ox - sw * oy, pose[1] + sw * ox + cw * oy
        if not point_free(wx, wy, frames, ranges, a0, da, tolerance, lidar_x, back, front, half_width):
            return False
    return True


@numba.njit(cache=True, nogil=True)
def free_steps(curvatures, step, forward_steps, reverse_steps, pose, outline, frames, ranges, a0, da, tolerance,
               lidar_x, back, front, half_width):  # pragma: no cover - compiled
    """Per arc, how many steps of `step` m the car can go forward and in reverse before the first
    blocked pose: rows (forward, reverse)."""
    out = np.zeros((curvatures.shape[0], 2), np.int64)
    for a in range(curvatures.shape[0]):
        for column, steps, sign in ((0, forward_steps, 1.0), (1, reverse_steps, -1.0)):
            n = 0
            while n < steps and pose_free(curvatures[a], sign * (n + 1) * step, pose, outline, frames, ranges, a0,
                                          da, tolerance, lidar_x, back, front, half_width):
                n += 1
            out[a, column] = n
    return out
