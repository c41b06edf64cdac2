"""The seed's wall fit: least-squares line through the beams of a
window on the wall's side, in the laser frame (x forward, y left)."""
from __future__ import annotations

import math

import numpy as np

from runtime.params import PerceptionParams
from schemas import WallLine
from services.perception import kernels
from services.perception.beams import Beams


def window(side: int, params: PerceptionParams) -> tuple[float, float]:
    """Beam angles used for a wall: the seed's -pi/8..3pi/8 on the left, mirrored on the right."""
    if side > 0:
        return params.window_near, params.window_far
    return -params.window_far, -params.window_near


def seed_line(beams: Beams, side: int, params: PerceptionParams) -> WallLine | None:
    """None when too few beams are usable."""
    lo, hi = window(side, params)
    x, y = kernels.window_points(beams.angles, beams.ranges, beams.x, beams.y, lo, hi, params.max_fit_range)
    if len(x) < params.min_points:
        return None
    ok, slope, intercept, rms = kernels.least_squares_line(x, y)
    return wall_line(slope, intercept, rms, len(x)) if ok else None


def wall_line(slope: float, intercept: float, rms: float, points: int) -> WallLine:
    """The fit y = slope x + intercept as perception reports it."""
    return WallLine(distance=abs(intercept) / math.sqrt(1.0 + slope * slope), slope=slope, intercept=intercept,
                    angle=math.atan(slope), points=points, rms_residual=rms)


def fit_wall(angles: np.ndarray, ranges: np.ndarray, side: int, params: PerceptionParams) -> WallLine | None:
    """`seed_line` of one scan (`ranges` has NaN for invalid beams)."""
    return seed_line(Beams.of(angles, ranges), side, params)
