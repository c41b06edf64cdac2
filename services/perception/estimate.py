"""Perception's whole per-scan output, the `WallEstimate`: the seed's
least-squares wall fits (`wall_fit`), the robust side and front walls
(`robust_fit`), the nearest return in the front cone and the free length of
the car-wide lane straight ahead; with the car's odometry and, at low speed,
the free travel along steering arcs from the local map (`local_map`)."""
from __future__ import annotations

import numpy as np

from runtime.params import CarParams, PerceptionParams
from runtime.scan_geometry import free_ahead, sector_min
from schemas import ArcClearance, LaserScan, LineFeature, Odometry, Opening, WallEstimate
from services.perception.local_map import LocalMap
from services.perception.openings import opening_ahead
from services.perception.robust_fit import Line, fit_front, fit_side
from services.perception.wall_fit import fit_wall


def feature(line: Line | None, opening: Opening | None = None) -> LineFeature | None:
    if line is None:
        return None
    return LineFeature(normal=(line.nx, line.ny), distance=line.c, angle=line.angle, inliers=line.inliers,
                       along_min=line.along_min, along_max=line.along_max, rms_residual=line.rms, opening=opening)


def side_feature(angles: np.ndarray, ranges: np.ndarray, side: int, params: PerceptionParams) -> LineFeature | None:
    line = fit_side(angles, ranges, side, params)
    return feature(line, opening_ahead(line, angles, ranges, params) if line is not None else None)


def estimate(stamp: float, angles: np.ndarray, ranges: np.ndarray, params: PerceptionParams,
             odometry: Odometry | None = None, clearance: list[ArcClearance] | None = None) -> WallEstimate:
    """`ranges` has NaN for invalid beams."""
    half = params.front_half_angle
    return WallEstimate(
        stamp=stamp,
        left=fit_wall(angles, ranges, +1, params),
        right=fit_wall(angles, ranges, -1, params),
        left_robust=side_feature(angles, ranges, +1, params),
        right_robust=side_feature(angles, ranges, -1, params),
        front=feature(fit_front(angles, ranges, params)),
        front_min_range=sector_min(angles, ranges, -half, half),
        free_ahead=free_ahead(angles, ranges, params.free_ahead_half_width),
        odometry=odometry,
        clearance=clearance,
    )


class Perception:
    """Per scan, the wall estimate with the car's motion and, when it is slow,
    the arcs' clearance from the local map of recent scans."""

    def __init__(self, params: PerceptionParams, car: CarParams, angles: np.ndarray) -> None:
        self.params = params
        self.local_map = LocalMap(params.local_map, car, angles)

    def update(self, stamp: float, angles: np.ndarray, ranges: np.ndarray,
               odometry: Odometry | None) -> WallEstimate:
        self.local_map.update(stamp, ranges, odometry)
        slow = odometry is not None and abs(odometry.speed) <= self.params.local_map.max_speed
        clearance = self.local_map.clearances() if slow else None
        return estimate(stamp, angles, ranges, self.params, odometry, clearance)


class ScanPerception:
    """Perception per scan message, without the bus: what the node runs and `racecar replay
    --compare` runs offline. Its state (the local map) is built on the first scan, whose beams
    it needs, and again whenever the scanner's beam count changes."""

    def __init__(self, params: PerceptionParams, car: CarParams) -> None:
        self.params, self.car = params, car
        self.perception: Perception | None = None

    def on_scan(self, scan: LaserScan, odometry: Odometry | None) -> WallEstimate:
        angles = scan.angles()
        if self.perception is None or len(self.perception.local_map.angles) != len(angles):
            self.perception = Perception(self.params, self.car, angles)
        return self.perception.update(scan.stamp, angles, scan.ranges_array(), odometry)
