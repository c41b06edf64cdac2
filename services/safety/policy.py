"""The seed's baseline stop rule (section 2.3): stop while the nearest return
within +-30 degrees of the front is closer than the threshold T."""
from __future__ import annotations

import numpy as np

from runtime.params import SafetyParams
from runtime.scan_geometry import sector_min
from services.safety.assessment import Assessment, Motion


def threshold_stop(angles: np.ndarray, ranges: np.ndarray, params: SafetyParams) -> Assessment:
    """`ranges` has NaN for invalid beams (no return is not an obstacle)."""
    nearest = sector_min(angles, ranges, -params.front_half_angle, params.front_half_angle)
    if nearest is not None and nearest < params.threshold:
        return Assessment(True, f"obstacle at {nearest:.2f} m < threshold {params.threshold:.2f} m", nearest,
                          params.threshold)
    return Assessment(False, "clear", nearest, params.threshold)


class ThresholdSafety:
    """The seed's rule as a safety policy: memoryless, blind to the car's motion."""

    def __init__(self, params: SafetyParams) -> None:
        self.params = params

    def assess(self, _stamp: float, angles: np.ndarray, ranges: np.ndarray, _moving: Motion) -> Assessment:
        return threshold_stop(angles, ranges, self.params)

    def stale(self, stamp: float) -> None:
        """Nothing to remember: the node's stale-scan stop is enough."""
