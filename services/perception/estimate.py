"""Perception's whole per-scan output, the `WallEstimate`: the seed's
least-squares wall fits (`wall_fit`), the robust side and front walls
(`robust_fit`), the nearest return in the front cone and the free length of
the car-wide lane straight ahead; with the car's odometry and, at low speed,
the free travel along steering arcs from the local map (`local_map`)."""
from __future__ import annotations

import math

import numpy as np

from runtime.params import CarParams, PerceptionParams
from runtime.scan_geometry import BeamFan, ScanAngles
from schemas import ArcClearance, Odometry, PathClearance, ScanHeader, WallEstimate
from services.perception.beams import Beams, masked_points
from services.perception.features import Features, line_feature, settings
from services.perception.local_map import LocalMap
from services.perception.path_clearance import PathClearances


def estimate(stamp: float, angles: np.ndarray, ranges: np.ndarray, params: PerceptionParams,
             odometry: Odometry | None = None, clearance: list[ArcClearance] | None = None) -> WallEstimate:
    """`estimate_beams` of one scan (`ranges` has NaN for invalid beams)."""
    return estimate_beams(stamp, Beams.of(angles, ranges), settings(params), odometry, clearance)


def estimate_beams(stamp: float, beams: Beams, kernel_settings: np.ndarray, odometry: Odometry | None = None,
                   clearance: list[ArcClearance] | None = None,
                   path_clearance: list[PathClearance] | None = None) -> WallEstimate:
    """The scan's features from one compiled call (`features`), `kernel_settings` being
    `features.settings` of the perception parameters."""
    found = Features(beams, kernel_settings)
    front_min, lane = found.nearest()
    return WallEstimate(
        stamp=stamp,
        left=found.seed(+1),
        right=found.seed(-1),
        left_robust=line_feature(*found.side(+1)),
        right_robust=line_feature(*found.side(-1)),
        front=line_feature(found.front()),
        front_min_range=front_min,
        free_ahead=lane,
        odometry=odometry,
        clearance=clearance,
        path_clearance=path_clearance,
    )


class Perception:
    """Per scan, the wall estimate with the car's motion and, when it is slow,
    the arcs' clearance from the local map of recent scans."""

    def __init__(self, params: PerceptionParams, car: CarParams, angles: np.ndarray) -> None:
        self.params = params
        self.kernel_settings = settings(params)
        self.fan = BeamFan(angles)
        self.local_map = LocalMap(params.local_map, car, angles)
        self.path_clearances = PathClearances(params.path_clearance, car)

    def update(self, stamp: float, ranges: np.ndarray, odometry: Odometry | None,
               time_increment: float = 0.0) -> WallEstimate:
        """`ranges` (NaN: no return) of a scan whose beams are at this perception's angles, beam i
        taken `i * time_increment` after `stamp`."""
        return self.update_beams(stamp, Beams.on(self.fan, ranges), odometry, time_increment)

    def update_beams(self, stamp: float, beams: Beams, odometry: Odometry | None,
                     time_increment: float = 0.0) -> WallEstimate:
        """`update` of a scan's beams (on this perception's fan)."""
        self.local_map.update(stamp, beams.ranges, odometry)
        slow = odometry is not None and abs(odometry.speed) <= self.params.local_map.max_speed
        clearance = self.local_map.clearances() if slow else None
        path_clearance = self.path_clearances.of(beams.x, beams.y, odometry, time_increment)
        return estimate_beams(stamp, beams, self.kernel_settings, odometry, clearance, path_clearance)


class ScanPerception:
    """Perception per scan message, without the bus: what the node runs and `racecar replay
    --compare` runs offline. Its state (the local map) is built on the first scan, whose beams
    it needs, and again whenever the scanner's beams change (their count, first angle or spacing)."""

    def __init__(self, params: PerceptionParams, car: CarParams) -> None:
        self.params, self.car = params, car
        self.scan_angles = ScanAngles()
        self.perception: Perception | None = None
        self.angles: np.ndarray | None = None  # the beams the perception was built for

    def on_scan(self, scan: ScanHeader, odometry: Odometry | None) -> WallEstimate:
        """`scan`: a LaserScan, or the ScanFrame the node reads."""
        angles = self.scan_angles.of(scan)
        if self.perception is None or angles is not self.angles:
            self.perception, self.angles = Perception(self.params, self.car, angles), angles
        return self.perception.update_beams(scan.stamp, Beams.of_scan(self.perception.fan, scan), odometry,
                                            scan.time_increment)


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
    masked_points(np.minimum(side, ahead), 0.0, WARM_UP_AHEAD_M, perception.fan.cos, perception.fan.sin)
