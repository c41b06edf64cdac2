"""A robust wall fit fast enough for every scan: deterministic, exhaustive RANSAC over local point pairs,
then least squares on the inliers, for the side walls and the wall ahead. Why and how: docs/services/perception.md."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.lines import line_angle
from runtime.params import PerceptionParams
from services.perception import kernels
from services.perception.beams import Beams


@dataclass(frozen=True)
class Line:
    """A line in normal form n.p = c in the laser frame, |n| = 1, c >= 0 (n points from the LiDAR to the line)."""

    nx: float
    ny: float
    c: float  # perpendicular distance from the LiDAR
    inliers: int
    along_min: float  # extent of the inliers along the line's direction (-ny, nx), from the foot of the normal
    along_max: float
    rms: float

    @property
    def angle(self) -> float:
        """Direction of the line relative to the car's heading, in (-pi/2, pi/2]."""
        return line_angle(self.nx, self.ny)


def points(angles: np.ndarray, ranges: np.ndarray, lo: float, hi: float, max_range: float) -> np.ndarray:
    """The window's points (lo <= angle <= hi, a valid range, range <= max_range) as rows (x, y), in beam order."""
    beams = Beams.of(angles, ranges)
    return np.column_stack(kernels.window_points(beams.angles, beams.ranges, beams.x, beams.y, lo, hi, max_range))


def largest_run(inliers: np.ndarray, normal: np.ndarray, gap: float) -> np.ndarray:
    """The biggest stretch of inliers (rows x, y) with no gap over `gap` along the line:
    one wall segment, not every wall that happens to cross its line."""
    px, py = np.ascontiguousarray(inliers[:, 0]), np.ascontiguousarray(inliers[:, 1])
    return inliers[kernels.largest_run(px, py, float(normal[0]), float(normal[1]), gap)]


def side_window(side: int, params: PerceptionParams) -> tuple[float, float]:
    """The robust side wall's window of beam angles on `side` (+1 left), rad; the right's mirrors the left's."""
    lo, hi = params.robust_side_window
    return (lo, hi) if side > 0 else (-hi, -lo)
