"""Small pure helpers on LiDAR scans shared by perception, safety and the
sim (the safety node reads the scan itself, so it cannot share perception's
output). Ranges carry NaN for beams with no valid return."""
from __future__ import annotations

import numpy as np


def scan_points(angles: np.ndarray, ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Beams as (x, y) points in the laser frame (x forward, y left); NaN for a beam with no
    return (inf) along an axis, where inf * 0 is no point."""
    with np.errstate(invalid="ignore"):
        return ranges * np.cos(angles), ranges * np.sin(angles)


def sector_min(angles: np.ndarray, ranges: np.ndarray, lo: float, hi: float) -> float | None:
    """Smallest valid (non-NaN) range with lo <= angle <= hi, or None."""
    inside = (angles >= lo) & (angles <= hi) & ~np.isnan(ranges)
    return float(ranges[inside].min()) if inside.any() else None


def free_ahead(angles: np.ndarray, ranges: np.ndarray, half_width: float) -> float | None:
    """Length of the free lane of width 2*half_width straight ahead of the LiDAR (None: nothing in it)."""
    x, y = scan_points(angles, ranges)
    in_lane = ~np.isnan(ranges) & (x > 0) & (np.abs(y) <= half_width)
    return float(x[in_lane].min()) if in_lane.any() else None
