"""Small pure helpers on LiDAR scans shared by perception and safety (the
safety node reads the scan itself, so it cannot share perception's output)."""
from __future__ import annotations

import numpy as np


def sector_min(angles: np.ndarray, ranges: np.ndarray, lo: float, hi: float) -> float | None:
    """Smallest valid (non-NaN) range with lo <= angle <= hi, or None."""
    inside = (angles >= lo) & (angles <= hi) & ~np.isnan(ranges)
    return float(ranges[inside].min()) if inside.any() else None
