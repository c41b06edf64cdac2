"""One scan's beams as perception's fits read them: angle, range (NaN: no
return) and the laser-frame point, computed once per scan from the scanner's
cosines and sines (runtime.scan_geometry.BeamFan, once per scanner)."""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from runtime.scan_geometry import BeamFan
from schemas import ScanHeader


@numba.njit(cache=True, nogil=True)
def masked_points(raw, range_min, range_max, cos, sin):  # pragma: no cover - compiled
    """`raw` ranges with those outside [range_min, range_max] (and NaN) set to NaN, as
    LaserScan.ranges_array does, and their points: one pass instead of a numpy call per step."""
    n = raw.shape[0]
    ranges, x, y = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        r = raw[i]
        if r >= range_min and r <= range_max:
            ranges[i], x[i], y[i] = r, r * cos[i], r * sin[i]
        else:
            ranges[i], x[i], y[i] = np.nan, np.nan, np.nan
    return ranges, x, y


@dataclass(frozen=True)
class Beams:
    """One scan's beams: angles (rad), ranges (m, NaN: no return) and their points in the laser frame."""

    angles: np.ndarray
    ranges: np.ndarray  # NaN: no return
    x: np.ndarray  # laser frame: x forward, y left; NaN where the range is
    y: np.ndarray

    @classmethod
    def on(cls, fan: BeamFan, ranges: np.ndarray) -> Beams:
        """The beams of `ranges` (NaN: no return) on `fan`'s angles, the ranges as contiguous float64."""
        ranges = np.ascontiguousarray(ranges, dtype=np.float64)
        return cls(fan.angles, ranges, *fan.points(ranges))

    @classmethod
    def of(cls, angles: np.ndarray, ranges: np.ndarray) -> Beams:
        """The beams of `ranges` at `angles`, on a fan worked out for them alone."""
        return cls.on(BeamFan(angles), ranges)

    @classmethod
    def of_scan(cls, fan: BeamFan, scan: ScanHeader) -> Beams:
        """The beams of `scan` (a LaserScan or a ScanFrame), whose beams are the fan's, its ranges masked
        as ranges_array() does."""
        return cls(fan.angles, *masked_points(scan.ranges_raw(), scan.range_min, scan.range_max, fan.cos, fan.sin))
