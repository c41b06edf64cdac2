"""Perception's whole per-scan output, the `WallEstimate`: the seed's
least-squares wall fits (`wall_fit`), the robust side and front walls
(`robust_fit`), the nearest return in the front cone and the free length of
the car-wide lane straight ahead."""
from __future__ import annotations

import numpy as np

from runtime.params import PerceptionParams
from runtime.scan_geometry import free_ahead, sector_min
from schemas import LineFeature, WallEstimate
from services.perception.robust_fit import Line, fit_front, fit_side
from services.perception.wall_fit import fit_wall


def feature(line: Line | None) -> LineFeature | None:
    if line is None:
        return None
    return LineFeature(normal=(line.nx, line.ny), distance=line.c, angle=line.angle, inliers=line.inliers,
                       along_min=line.along_min, along_max=line.along_max, rms_residual=line.rms)


def estimate(stamp: float, angles: np.ndarray, ranges: np.ndarray, params: PerceptionParams) -> WallEstimate:
    """`ranges` has NaN for invalid beams."""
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
