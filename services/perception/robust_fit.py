"""A robust wall fit that is fast enough for every scan: deterministic,
vectorised RANSAC over local point pairs, then least squares on the inliers.

The seed rejected RANSAC because its iterations made the car slow to react.
Here the hypotheses are not random draws but lines through pairs of points a
fixed number of beams apart along the scan (walls are continuous in beam
order, so local pairs sample every wall segment the window sees); all of them
are scored at once with one numpy broadcast. On a 1081-beam scan this costs
well under a millisecond (benchmarks/control.py measures it).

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
from runtime.scan_geometry import scan_points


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
    use = (angles >= lo) & (angles <= hi) & ~np.isnan(ranges) & (ranges <= max_range)
    return np.column_stack(scan_points(angles[use], ranges[use]))


def ransac_line(pts: np.ndarray, params: PerceptionParams, along: bool) -> Line | None:
    """Best line through `pts` (ordered by beam): `along` the heading (a side
    wall) or across it (a front wall)."""
    n = len(pts)
    if n < params.min_points:
        return None
    gap = max(2, min(params.ransac_pair_gap, n // 2))
    a, b = pts[:-gap:params.ransac_stride], pts[gap::params.ransac_stride]
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    ok = length > 1e-6
    a, d, length = a[ok], d[ok], length[ok]
    if len(a) == 0:
        return None
    normals = np.column_stack([-d[:, 1], d[:, 0]]) / length[:, None]
    heading_sin = np.abs(normals[:, 0])  # |sin| of the line's angle to the heading
    limit = math.sin(params.max_side_angle)
    keep = heading_sin <= limit if along else heading_sin > limit
    if not keep.any():
        return None
    normals, offsets = normals[keep], np.einsum("ij,ij->i", normals[keep], a[keep])
    # Score every hypothesis on every stride-th point at once: (points, hypotheses).
    sample = pts[::params.ransac_stride]
    score = (np.abs(sample @ normals.T - offsets) < params.inlier_distance).sum(axis=0)
    best = int(np.argmax(score))
    inliers = pts[np.abs(pts @ normals[best] - offsets[best]) < params.inlier_distance]
    inliers = largest_run(inliers, normals[best], params.segment_gap)
    if len(inliers) < params.min_points:
        return None
    return _refine(inliers)


def largest_run(inliers: np.ndarray, normal: np.ndarray, gap: float) -> np.ndarray:
    """The biggest stretch of inliers with no gap over `gap` along the line:
    one wall segment, not every wall that happens to cross its line."""
    along = inliers @ np.array([-normal[1], normal[0]])
    order = np.argsort(along)
    breaks = np.flatnonzero(np.diff(along[order]) > gap) + 1
    runs = np.split(order, breaks)
    return inliers[max(runs, key=len)]


def _refine(inliers: np.ndarray) -> Line:
    """Total least squares on the inliers (no preferred axis, so a front wall fits as well as a side wall)."""
    centre = inliers.mean(axis=0)
    _, _, vt = np.linalg.svd(inliers - centre, full_matrices=False)
    nx, ny = vt[1]
    c = nx * centre[0] + ny * centre[1]
    if c < 0:
        nx, ny, c = -nx, -ny, -c
    residual = inliers @ np.array([nx, ny]) - c
    along = inliers @ np.array([-ny, nx])
    return Line(float(nx), float(ny), float(c), len(inliers), float(along.min()), float(along.max()),
                float(np.sqrt(np.mean(residual**2))))


def side_window(side: int, params: PerceptionParams) -> tuple[float, float]:
    lo, hi = params.robust_side_window
    return (lo, hi) if side > 0 else (-hi, -lo)


def fit_side(angles: np.ndarray, ranges: np.ndarray, side: int, params: PerceptionParams) -> Line | None:
    lo, hi = side_window(side, params)
    return ransac_line(points(angles, ranges, lo, hi, params.robust_max_range), params, along=True)


def fit_front(angles: np.ndarray, ranges: np.ndarray, params: PerceptionParams) -> Line | None:
    half = params.robust_front_half_angle
    return ransac_line(points(angles, ranges, -half, half, params.robust_front_range), params, along=False)
