"""The free travel per steering command, as the predictive safety controller will judge it: the
car's footprint swept from its steering at the scan, turning toward each commanded steering at the
servo's rate, to the first LiDAR return (runtime/swept.py, the safety controller's own sweep), the
sweep's points each in the car's frame at the scan's stamp. The wall follower plans its speed on it
(services/wall_follower/speed_plan.py)."""
from __future__ import annotations

import math

import numpy as np

from runtime.params import CarParams, PathClearanceParams
from runtime.scan_geometry import deskew
from runtime.swept import swept_contact
from schemas import Odometry, PathClearance

DISTANCE_DECIMALS = 3  # mm: finer is below the sweep's step and only lengthens the JSON


class PathClearances:
    """Per scan, the free travel for each of `steerings` commands from full right to full left lock."""

    def __init__(self, params: PathClearanceParams, car: CarParams) -> None:
        self.params, self.car = params, car
        self.steerings = np.linspace(-car.max_steering_angle, car.max_steering_angle, params.steerings)

    def of(self, x: np.ndarray, y: np.ndarray, odometry: Odometry | None,
           time_increment: float = 0.0) -> list[PathClearance]:
        """`x`, `y`: the scan's points in the laser frame (NaN: no return), beam i taken
        `i * time_increment` after the stamp; `odometry`: the car's motion then (none: at rest, wheels
        straight)."""
        p, car = self.params, self.car
        speed, steering = (odometry.speed, odometry.steering_angle) if odometry is not None else (0.0, 0.0)
        valid = ~np.isnan(x)
        px, py = x[valid] + car.lidar_x, y[valid]  # rear-axle frame
        curvature = math.tan(steering) / car.wheelbase
        if time_increment > 0.0 and speed != 0.0:
            px, py = deskew(px, py, np.flatnonzero(valid) * time_increment, speed, curvature)
        points = np.column_stack([px, py])
        v = max(speed, 0.0)  # forward travel, as the safety controller sweeps it
        out = []
        for target in self.steerings:
            distance = swept_contact(points, curvature, car, p.horizon, p.step,
                                     math.tan(float(target)) / car.wheelbase, v)
            out.append(PathClearance(steering=round(float(target), 4),
                                     distance=round(min(distance if distance is not None else p.horizon, p.horizon),
                                                    DISTANCE_DECIMALS)))
        return out
