"""The seed's baseline stop rule (section 2.3): stop while the nearest return
within +-30 degrees of the front is closer than the threshold T."""
from __future__ import annotations

import numpy as np

from runtime.params import CarParams, SafetyParams, ThresholdParams
from services.safety.assessment import Assessment, Motion
from services.safety.beams import PerBeams


class FrontCone:
    """The beams with -half_angle <= angle <= half_angle: a slice when they are consecutive (the
    angles of a scan rise), else their indices."""

    def __init__(self, angles: np.ndarray, half_angle: float) -> None:
        inside = np.flatnonzero((angles >= -half_angle) & (angles <= half_angle))
        self.empty = len(inside) == 0
        consecutive = not self.empty and inside[-1] - inside[0] + 1 == len(inside)
        self.beams: slice | np.ndarray = slice(inside[0], inside[-1] + 1) if consecutive else inside

    def nearest(self, ranges: np.ndarray) -> float | None:
        """Smallest valid (non-NaN) range in the cone, or None."""
        if self.empty:
            return None
        nearest = np.fmin.reduce(ranges[self.beams])  # fmin skips NaN; NaN only if every beam is
        return None if np.isnan(nearest) else float(nearest)


def threshold_stop(angles: np.ndarray, ranges: np.ndarray, params: ThresholdParams) -> Assessment:
    """`ranges` has NaN for invalid beams (no return is not an obstacle)."""
    return _verdict(FrontCone(angles, params.front_half_angle).nearest(ranges), params)


def _verdict(nearest: float | None, params: ThresholdParams) -> Assessment:
    if nearest is not None and nearest < params.threshold:
        return Assessment(True, f"obstacle at {nearest:.2f} m < threshold {params.threshold:.2f} m", nearest,
                          params.threshold)
    return Assessment(False, "clear", nearest, params.threshold)


class ThresholdSafety:
    """The seed's rule as a safety policy: memoryless, blind to the car's motion."""

    def __init__(self, params: SafetyParams, _car: CarParams | None = None, _scan_period: float = 0.0) -> None:
        self.params = tuning = params.section("seed", ThresholdParams)  # safety.yaml's section `seed`
        self._cone = PerBeams(lambda angles: FrontCone(angles, tuning.front_half_angle))

    def assess(self, _stamp: float, angles: np.ndarray, ranges: np.ndarray, _moving: Motion,
               _time_increment: float = 0.0) -> Assessment:
        """The seed's rule on this scan: the nearest valid return in the front cone against the threshold."""
        return _verdict(self._cone.of(angles).nearest(ranges), self.params)

    def stale(self, stamp: float) -> None:
        """Nothing to remember: the node's stale-scan stop is enough."""
