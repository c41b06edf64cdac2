"""Small pure helpers on LiDAR scans shared by perception, safety and the
sim (the safety node reads the scan itself, so it cannot share perception's
output). Ranges carry NaN for beams with no valid return."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from runtime.frames import arc_poses, from_frame
from schemas import ScanHeader


def scan_points(angles: np.ndarray, ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Beams as (x, y) points in the laser frame (x forward, y left); NaN for a beam with no
    return (inf) along an axis, where inf * 0 is no point."""
    with np.errstate(invalid="ignore"):
        return ranges * np.cos(angles), ranges * np.sin(angles)


@dataclass(frozen=True)
class BeamFan:
    """A fixed fan of beam angles (relative to the sensor's heading) with their cosines and sines
    worked out once, for a scanner whose beams do not change from scan to scan: a scan's points
    are then two multiplications, and a fan at heading yaw is turned by one cos/sin of yaw."""

    angles: np.ndarray
    cos: np.ndarray = field(init=False, repr=False)
    sin: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # Its own contiguous float64 copy, writeable: numba compiles one signature per array kind, and a
        # read-only array (what ScanAngles hands out) would be another kind than the warm-up's.
        angles = np.array(self.angles, dtype=np.float64)
        object.__setattr__(self, "angles", angles)
        object.__setattr__(self, "cos", np.cos(angles))
        object.__setattr__(self, "sin", np.sin(angles))

    def __len__(self) -> int:
        return len(self.angles)

    def at(self, yaw: float) -> np.ndarray:
        """The beams' angles in the world when the sensor heads along `yaw`."""
        return yaw + self.angles

    def points(self, ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`scan_points` of these beams."""
        with np.errstate(invalid="ignore"):  # an infinite range on an axis: inf * 0 is NaN, no point
            return ranges * self.cos, ranges * self.sin


def deskew(x: np.ndarray, y: np.ndarray, beam_times: np.ndarray | float, speed: float,
           curvature: float) -> tuple[np.ndarray, np.ndarray]:
    """Points each taken `beam_times` after the scan's stamp, in the car's frame of that moment, turned
    into its frame at the stamp: the car drove an arc of `curvature` at `speed` meanwhile (odometry's,
    as laser_geometry's motion-compensated projection uses tf). A sweeping LiDAR's last beams are
    taken a sweep later, a few centimetres on at speed, and a turning car's head has turned too."""
    # Where the car was at each beam's time, from the stamp's pose: an arc of the driven length.
    dx, dy, turn = arc_poses(curvature, speed * np.asarray(beam_times, dtype=float))
    return from_frame(x, y, dx, dy, turn)


def sector_min(angles: np.ndarray, ranges: np.ndarray, lo: float, hi: float) -> float | None:
    """Smallest valid (non-NaN) range with lo <= angle <= hi, or None."""
    inside = (angles >= lo) & (angles <= hi) & ~np.isnan(ranges)
    return float(ranges[inside].min()) if inside.any() else None


def free_ahead(angles: np.ndarray, ranges: np.ndarray, half_width: float) -> float | None:
    """Length of the free lane of width 2*half_width straight ahead of the LiDAR (None: nothing in it)."""
    x, y = scan_points(angles, ranges)
    in_lane = ~np.isnan(ranges) & (x > 0) & (np.abs(y) <= half_width)
    return float(x[in_lane].min()) if in_lane.any() else None


class ScanAngles:
    """Each scan's `angles()` (a LaserScan's, or a ScanFrame's): one read-only array while the scan
    geometry (first angle, spacing, beam count) stays, so whatever is built on the beams is built
    again only when that array changes."""

    def __init__(self) -> None:
        self._geometry: tuple[float, float, int] | None = None
        self._angles = np.empty(0)

    def of(self, scan: ScanHeader) -> np.ndarray:
        """The angles of `scan`'s beams: the same read-only array as last time while its geometry stays."""
        geometry = (scan.angle_min, scan.angle_increment, scan.beams())
        if geometry != self._geometry:
            self._geometry, self._angles = geometry, read_only(scan.angles())
        return self._angles


def read_only(values: np.ndarray) -> np.ndarray:
    """`values` itself if it is read-only already, else a read-only copy: nobody can change it under a cache."""
    if not values.flags.writeable:
        return values
    frozen = values.copy()
    frozen.flags.writeable = False
    return frozen
