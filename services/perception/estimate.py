"""Perception's whole per-scan output, the `WallEstimate`: the seed's
least-squares wall fits (`wall_fit`), the robust side and front walls
(`robust_fit`), the nearest return in the front cone and the free length of
the car-wide lane straight ahead; with the car's odometry and, at low speed,
the free travel along steering arcs from the local map (`local_map`)."""
from __future__ import annotations

import math

import numpy as np

from runtime.params import CarParams, PerceptionParams
from schemas import ArcClearance, LaserScan, LineFeature, Odometry, Opening, WallEstimate
from services.perception import kernels
from services.perception.beams import Beams, BeamTable
from services.perception.local_map import LocalMap
from services.perception.openings import opening_past_end
from services.perception.robust_fit import Line, front_line, side_line
from services.perception.wall_fit import seed_line


def feature(line: Line | None, opening: Opening | None = None) -> LineFeature | None:
    if line is None:
        return None
    return LineFeature(normal=(line.nx, line.ny), distance=line.c, angle=line.angle, inliers=line.inliers,
                       along_min=line.along_min, along_max=line.along_max, rms_residual=line.rms, opening=opening)


def side_feature(beams: Beams, side: int, params: PerceptionParams) -> LineFeature | None:
    line = side_line(beams, side, params)
    return feature(line, opening_past_end(line, beams, params) if line is not None else None)


def estimate(stamp: float, angles: np.ndarray, ranges: np.ndarray, params: PerceptionParams,
             odometry: Odometry | None = None, clearance: list[ArcClearance] | None = None) -> WallEstimate:
    """`estimate_beams` of one scan (`ranges` has NaN for invalid beams)."""
    return estimate_beams(stamp, Beams.of(angles, ranges), params, odometry, clearance)


def estimate_beams(stamp: float, beams: Beams, params: PerceptionParams, odometry: Odometry | None = None,
                   clearance: list[ArcClearance] | None = None) -> WallEstimate:
    half = params.front_half_angle
    front_min, lane = kernels.nearest_ahead(beams.angles, beams.ranges, beams.x, beams.y, -half, half,
                                            params.free_ahead_half_width)
    return WallEstimate(
        stamp=stamp,
        left=seed_line(beams, +1, params),
        right=seed_line(beams, -1, params),
        left_robust=side_feature(beams, +1, params),
        right_robust=side_feature(beams, -1, params),
        front=feature(front_line(beams, params)),
        front_min_range=None if math.isnan(front_min) else front_min,
        free_ahead=None if math.isnan(lane) else lane,
        odometry=odometry,
        clearance=clearance,
    )


class Perception:
    """Per scan, the wall estimate with the car's motion and, when it is slow,
    the arcs' clearance from the local map of recent scans."""

    def __init__(self, params: PerceptionParams, car: CarParams, angles: np.ndarray) -> None:
        self.params = params
        self.table = BeamTable.of(angles)
        self.local_map = LocalMap(params.local_map, car, angles)

    def update(self, stamp: float, ranges: np.ndarray, odometry: Odometry | None) -> WallEstimate:
        """`ranges` (NaN: no return) of a scan whose beams are at this perception's angles."""
        self.local_map.update(stamp, ranges, odometry)
        slow = odometry is not None and abs(odometry.speed) <= self.params.local_map.max_speed
        clearance = self.local_map.clearances() if slow else None
        return estimate_beams(stamp, self.table.beams(ranges), self.params, odometry, clearance)


class ScanPerception:
    """Perception per scan message, without the bus: what the node runs and `racecar replay
    --compare` runs offline. Its state (the local map) is built on the first scan, whose beams
    it needs, and again whenever the scanner's beams change (their count, first angle or spacing)."""

    def __init__(self, params: PerceptionParams, car: CarParams) -> None:
        self.params, self.car = params, car
        self.perception: Perception | None = None
        self.geometry: tuple[float, float, int] | None = None  # the beams the perception was built for

    def on_scan(self, scan: LaserScan, odometry: Odometry | None) -> WallEstimate:
        ranges = scan.ranges_array()
        geometry = (scan.angle_min, scan.angle_increment, len(ranges))
        if self.perception is None or geometry != self.geometry:
            self.perception, self.geometry = Perception(self.params, self.car, scan.angles()), geometry
        return self.perception.update(scan.stamp, ranges, odometry)


# A made-up scan for `warm_up`: a corridor 1 m either side, closed 3 m ahead, seen over 270 degrees.
WARM_UP_BEAMS = 1081
WARM_UP_HALF_WIDTH_M, WARM_UP_AHEAD_M = 1.0, 3.0


def warm_up(params: PerceptionParams, car: CarParams) -> None:
    """Run every compiled kernel once, on the made-up scan with the car at rest (so the local
    map's arcs too): numba loads them from its cache (0.2 s) or, on a fresh install, compiles
    them (seconds) now, before the node listens, not on the first slow scan of a run, which
    may come at a dead end with the car braking."""
    angles = np.linspace(-0.75 * math.pi, 0.75 * math.pi, WARM_UP_BEAMS)
    with np.errstate(divide="ignore"):
        side = WARM_UP_HALF_WIDTH_M / np.abs(np.sin(angles))
        ahead = np.where(np.cos(angles) > 0, WARM_UP_AHEAD_M / np.cos(angles), np.inf)
    perception = Perception(params, car, angles)
    perception.update(0.0, np.minimum(side, ahead), Odometry(stamp=0.0, speed=0.0, steering_angle=0.0))
