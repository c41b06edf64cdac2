"""What the car has seen around it lately, to say where it may drive slowly:
forward and, out of the LiDAR's 90-degree blind cone, in reverse.

Scans are kept as keyframes at their dead-reckoned poses (odometry: the
car's measured speed and steering, integrated on the bicycle model). A point
is free if some keyframe's beam passed it and no keyframe returned from it;
so is any point the car's own footprint covered at a keyframe; any other
point is not free, so the car reverses only into space it has seen. The
clearance of a motion is how far the car's footprint (grown by a margin) can
go along a constant-curvature arc, forward or backward, with every point of
its outline free."""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from runtime.frames import arc_pose, arc_poses, from_frame, point_from_frame, to_frame
from runtime.params import CarParams, LocalMapParams
from schemas import ArcClearance, Odometry


@dataclass(frozen=True)
class Keyframe:
    x: float  # the LiDAR's pose in the odometry frame
    y: float
    yaw: float
    ranges: np.ndarray  # NaN: no return


def outline(car: CarParams, margin: float, spacing: float) -> np.ndarray:
    """Points every `spacing` m round the car's footprint grown by `margin` (rear-axle frame)."""
    back, front = -car.rear_axle_to_back - margin, car.rear_axle_to_front + margin
    half = car.width / 2 + margin
    corners = [(back, -half), (front, -half), (front, half), (back, half), (back, -half)]
    points = []
    for (x0, y0), (x1, y1) in zip(corners, corners[1:]):
        count = max(1, math.ceil(math.hypot(x1 - x0, y1 - y0) / spacing))
        f = np.arange(count) / count
        points.append(np.column_stack([x0 + (x1 - x0) * f, y0 + (y1 - y0) * f]))
    return np.vstack(points)


class LocalMap:
    def __init__(self, params: LocalMapParams, car: CarParams, angles: np.ndarray) -> None:
        self.params = params
        self.car = car
        self.angles = angles
        self.pose = (0.0, 0.0, 0.0)  # rear axle, odometry frame
        self.stamp: float | None = None
        self.motion = (0.0, 0.0)  # measured (speed, steering) since the last update
        self.keyframes: deque[Keyframe] = deque(maxlen=params.keyframes)
        self.outline = outline(car, params.margin, params.outline_spacing)
        self.footprint = outline(car, 0.0, params.outline_spacing)  # when already within the margin
        max_curvature = math.tan(car.max_steering_angle) / car.wheelbase
        self.curvatures = np.linspace(-max_curvature, max_curvature, params.arcs)

    def reset(self) -> None:
        self.pose, self.stamp, self.motion = (0.0, 0.0, 0.0), None, (0.0, 0.0)
        self.keyframes.clear()

    def update(self, stamp: float, ranges: np.ndarray, odometry: Odometry | None) -> None:
        """Dead-reckon to `stamp` on the motion measured so far, then take the scan in."""
        if self.stamp is not None and stamp < self.stamp:
            self.reset()  # time went back: a new run
        if self.stamp is not None:
            speed, steering = self.motion
            dt = stamp - self.stamp
            x, y, yaw = self.pose
            dx, dy, dyaw = arc_pose(math.tan(steering) / self.car.wheelbase, speed * dt)
            wx, wy = point_from_frame(dx, dy, x, y, yaw)
            self.pose = (wx, wy, yaw + dyaw)
        self.stamp = stamp
        if odometry is not None:
            self.motion = (odometry.speed, odometry.steering_angle)
        x, y, yaw = self.pose
        lx, ly = point_from_frame(self.car.lidar_x, 0.0, x, y, yaw)
        last = self.keyframes[-1] if self.keyframes else None
        if (last is None or math.hypot(lx - last.x, ly - last.y) >= self.params.keyframe_spacing
                or abs(yaw - last.yaw) >= self.params.keyframe_turn):
            self.keyframes.append(Keyframe(lx, ly, yaw, ranges.copy()))
        self.current = Keyframe(lx, ly, yaw, ranges)

    def clearances(self) -> list[ArcClearance]:
        """Free travel along each arc, forward and in reverse: every arc's poses checked at once.
        When the car already stands within the margin of something (it stopped close, or was
        pushed), the margin is dropped so it may still back or turn away with its own footprint."""
        p = self.params
        forward = np.arange(1, int(p.forward_horizon / p.step) + 1) * p.step
        reverse = -np.arange(1, int(p.reverse_horizon / p.step) + 1) * p.step
        lengths = np.concatenate([[0.0], forward, reverse])
        poses = [arc_poses(k, lengths) for k in self.curvatures]
        px, py, pyaw = (np.concatenate([pose[i] for pose in poses]) for i in range(3))
        ok = self._free(px, py, pyaw, self.outline, p.tolerance).reshape(len(self.curvatures), len(lengths))
        if not ok[:, 0].all():
            ok = self._free(px, py, pyaw, self.footprint, p.contact_tolerance).reshape(len(self.curvatures),
                                                                                      len(lengths))
        ahead = slice(1, 1 + len(forward))
        behind = slice(1 + len(forward), None)
        return [ArcClearance(curvature=round(float(k), 4), forward=_reach(row[ahead], p.step),
                             reverse=_reach(row[behind], p.step)) for k, row in zip(self.curvatures, ok)]

    def _free(self, px: np.ndarray, py: np.ndarray, pyaw: np.ndarray, points: np.ndarray,
              tolerance: float) -> np.ndarray:
        """Per rear-axle pose (relative to the car now): is every one of the outline `points` free
        (a beam passed it by more than `tolerance`, none returned within it)?"""
        ox, oy = from_frame(points[:, 0][None, :], points[:, 1][None, :], px[:, None], py[:, None], pyaw[:, None])
        x, y, yaw = self.pose
        wx, wy = from_frame(ox, oy, x, y, yaw)
        free = np.zeros(wx.shape, bool)
        hit = np.zeros(wx.shape, bool)
        a0, da, count = self.angles[0], self.angles[1] - self.angles[0], len(self.angles)
        car = self.car
        for frame in (*self.keyframes, self.current):
            fx, fy = to_frame(wx, wy, frame.x, frame.y, frame.yaw)
            # Where the car itself stood is free (its own body hides it from its LiDAR).
            free |= ((fx + car.lidar_x >= -car.rear_axle_to_back) & (fx + car.lidar_x <= car.rear_axle_to_front)
                     & (np.abs(fy) <= car.width / 2))
            rho = np.hypot(fx, fy)
            index = np.rint((np.arctan2(fy, fx) - a0) / da).astype(int)
            seen = (index >= 0) & (index < count)
            r = frame.ranges[np.clip(index, 0, count - 1)]
            with np.errstate(invalid="ignore"):
                free |= seen & (r > rho + tolerance)
                hit |= seen & (np.abs(r - rho) <= tolerance)
        return (free & ~hit).all(axis=1)


def _reach(ok: np.ndarray, step: float) -> float:
    """Length travelled before the first blocked pose."""
    blocked = np.flatnonzero(~ok)
    return round(float(blocked[0] if len(blocked) else len(ok)) * step, 3)
