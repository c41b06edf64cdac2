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

from runtime.frames import arc_pose, point_from_frame
from runtime.params import CarParams, LocalMapParams
from schemas import ArcClearance, Odometry
from services.perception import local_map_kernels


@dataclass(frozen=True)
class Keyframe:
    """A scan kept where it was taken: the LiDAR's pose in the odometry frame (m, rad) and its ranges."""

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
    """The last scans as keyframes at their dead-reckoned poses, and how far the car's grown footprint can go along each
    steering arc through the space they show free."""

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
        """Forget the keyframes, the pose and the motion (a new run)."""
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
        """Free travel along each arc, forward and in reverse.
        When the car already stands within the margin of something (it stopped close, or was
        pushed), the margin is dropped so it may still back or turn away with its own footprint."""
        p = self.params
        frames = np.array([(f.x, f.y, f.yaw) for f in (*self.keyframes, self.current)])
        ranges = np.stack([f.ranges for f in (*self.keyframes, self.current)])
        outline, tolerance = self.outline, p.tolerance
        if not self._free_at(0.0, frames, ranges, outline, tolerance):
            outline, tolerance = self.footprint, p.contact_tolerance
        steps = local_map_kernels.free_steps(
            self.curvatures, p.step, int(p.forward_horizon / p.step), int(p.reverse_horizon / p.step),
            np.array(self.pose), outline, frames, ranges, *self._geometry(tolerance))
        return [ArcClearance(curvature=round(float(k), 4), forward=round(float(forward) * p.step, 3),
                             reverse=round(float(reverse) * p.step, 3)) for k, (forward, reverse) in
                zip(self.curvatures, steps)]

    def _free_at(self, length: float, frames: np.ndarray, ranges: np.ndarray, outline: np.ndarray,
                 tolerance: float) -> bool:
        """Whether the car's `outline` is free `length` m straight ahead of where it is now."""
        return local_map_kernels.pose_free(0.0, length, np.array(self.pose), outline, frames, ranges,
                                           *self._geometry(tolerance))

    def _geometry(self, tolerance: float) -> tuple:
        """The beams' first angle and spacing, the tolerance and the car's body, as the kernels take them."""
        car = self.car
        return (float(self.angles[0]), float(self.angles[1] - self.angles[0]), tolerance, car.lidar_x,
                car.rear_axle_to_back, car.rear_axle_to_front, car.width / 2)
