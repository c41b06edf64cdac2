"""The seed's wall estimate: least-squares line through the beams of a
window on the wall's side, in the laser frame (x forward, y left)."""
from __future__ import annotations

import math

import numpy as np

from runtime.params import PerceptionParams
from runtime.scan_geometry import sector_min
from schemas import LineFeature, WallEstimate, WallLine
from services.perception.robust_fit import Line, fit_front, fit_side


def window(side: int, params: PerceptionParams) -> tuple[float, float]:
    """Beam angles used for a wall: the seed's -pi/8..3pi/8 on the left, mirrored on the right."""
    if side > 0:
        return params.window_near, params.window_far
    return -params.window_far, -params.window_near


def fit_wall(angles: np.ndarray, ranges: np.ndarray, side: int, params: PerceptionParams) -> WallLine | None:
    """`ranges` has NaN for invalid beams. None when too few beams are usable."""
    lo, hi = window(side, params)
    use = (angles >= lo) & (angles <= hi) & ~np.isnan(ranges) & (ranges <= params.max_fit_range)
    if np.count_nonzero(use) < params.min_points:
        return None
    x = ranges[use] * np.cos(angles[use])
    y = ranges[use] * np.sin(angles[use])
    slope, intercept = np.polyfit(x, y, 1)
    residual = y - (slope * x + intercept)
    return WallLine(
        distance=abs(intercept) / math.sqrt(1.0 + slope * slope),
        slope=float(slope),
        intercept=float(intercept),
        angle=math.atan(slope),
        points=int(np.count_nonzero(use)),
        rms_residual=float(np.sqrt(np.mean(residual**2))),
    )


def free_ahead(angles: np.ndarray, ranges: np.ndarray, half_width: float) -> float | None:
    """Length of the free lane of width 2*half_width straight ahead of the LiDAR (None: nothing in it)."""
    x, y = ranges * np.cos(angles), ranges * np.sin(angles)
    in_lane = ~np.isnan(ranges) & (x > 0) & (np.abs(y) <= half_width)
    return float(x[in_lane].min()) if in_lane.any() else None


def feature(line: Line | None) -> LineFeature | None:
    if line is None:
        return None
    return LineFeature(normal=(line.nx, line.ny), distance=line.c, angle=line.angle, inliers=line.inliers,
                       along_min=line.along_min, along_max=line.along_max, rms_residual=line.rms)


def estimate(stamp: float, angles: np.ndarray, ranges: np.ndarray, params: PerceptionParams) -> WallEstimate:
    half = params.front_half_angle
    return WallEstimate(
        stamp=stamp,
        left=fit_wall(angles, ranges, +1, params),
        right=fit_wall(angles, ranges, -1, params),
        left_robust=feature(fit_side(angles, ranges, +1, params)),
        right_robust=feature(fit_side(angles, ranges, -1, params)),
        front=feature(fit_front(angles, ranges, params)),
        front_min_range=sector_min(angles, ranges, -half, half),
        free_ahead=free_ahead(angles, ranges, params.free_ahead_half_width),
    )
