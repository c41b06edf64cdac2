"""A robust wall fit that is fast enough for every scan: deterministic,
exhaustive RANSAC over local point pairs, then least squares on the inliers.

The seed rejected RANSAC because its iterations made the car slow to react.
Here the hypotheses are not random draws but lines through pairs of points a
fixed number of beams apart along the scan (walls are continuous in beam
order, so local pairs sample every wall segment the window sees), and every
one of them is scored. On a 1081-beam scan this costs tens of microseconds,
compiled (services/perception/kernels.py;
benchmarks/control.py measures it).

Two fits per side: the *side* wall (direction within `max_side_angle` of the
heading) and, in the front window, the *front* wall (more across the path
than along it) that a concave corner brings into view.
"""
from __future__ import annotations

import math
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
    return np.column_stack(window(Beams.of(angles, ranges), lo, hi, max_range))


def window(beams: Beams, lo: float, hi: float, max_range: float) -> tuple[np.ndarray, np.ndarray]:
    return kernels.window_points(beams.angles, beams.ranges, beams.x, beams.y, lo, hi, max_range)


def ransac_line(px: np.ndarray, py: np.ndarray, params: PerceptionParams, along: bool) -> Line | None:
    """Best line through the points (ordered by beam): `along` the heading (a side
    wall) or across it (a front wall). The hypotheses are the lines through every
    `ransac_stride`-th pair of points `ransac_pair_gap` beams apart, all scored on
    every stride-th point; the best one's inliers are cut to their largest run
    (`segment_gap`) and refined by total least squares (no preferred axis, so a
    front wall fits as well as a side wall)."""
    ok, nx, ny, c, inliers, along_min, along_max, rms = kernels.ransac_line(
        px, py, params.ransac_pair_gap, params.ransac_stride, math.sin(params.max_side_angle), along,
        params.inlier_distance, params.segment_gap, params.min_points)
    return Line(nx, ny, c, inliers, along_min, along_max, rms) if ok else None


def largest_run(inliers: np.ndarray, normal: np.ndarray, gap: float) -> np.ndarray:
    """The biggest stretch of inliers (rows x, y) with no gap over `gap` along the line:
    one wall segment, not every wall that happens to cross its line."""
    px, py = np.ascontiguousarray(inliers[:, 0]), np.ascontiguousarray(inliers[:, 1])
    return inliers[kernels.largest_run(px, py, float(normal[0]), float(normal[1]), gap)]


def side_window(side: int, params: PerceptionParams) -> tuple[float, float]:
    lo, hi = params.robust_side_window
    return (lo, hi) if side > 0 else (-hi, -lo)


def side_line(beams: Beams, side: int, params: PerceptionParams) -> Line | None:
    lo, hi = side_window(side, params)
    return ransac_line(*window(beams, lo, hi, params.robust_max_range), params, along=True)


def front_line(beams: Beams, params: PerceptionParams) -> Line | None:
    half = params.robust_front_half_angle
    return ransac_line(*window(beams, -half, half, params.robust_front_range), params, along=False)


def fit_side(angles: np.ndarray, ranges: np.ndarray, side: int, params: PerceptionParams) -> Line | None:
    """`side_line` of one scan (`ranges` has NaN for invalid beams)."""
    return side_line(Beams.of(angles, ranges), side, params)


def fit_front(angles: np.ndarray, ranges: np.ndarray, params: PerceptionParams) -> Line | None:
    """`front_line` of one scan."""
    return front_line(Beams.of(angles, ranges), params)
