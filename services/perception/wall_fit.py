"""The seed's wall fit: least-squares line through the beams of a
window on the wall's side, in the laser frame (x forward, y left)."""
from __future__ import annotations

import math

import numpy as np

from runtime.params import PerceptionParams
from runtime.scan_geometry import scan_points
from schemas import WallLine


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
    x, y = scan_points(angles[use], ranges[use])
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
