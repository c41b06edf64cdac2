"""The seed's baseline stop rule (section 2.3): stop while the nearest return
within +-30 degrees of the front is closer than the threshold T."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.params import SafetyParams
from runtime.scan_geometry import sector_min


@dataclass(frozen=True)
class Verdict:
    engaged: bool
    min_range: float | None
    reason: str


def threshold_stop(angles: np.ndarray, ranges: np.ndarray, params: SafetyParams) -> Verdict:
    """`ranges` has NaN for invalid beams (no return is not an obstacle)."""
    nearest = sector_min(angles, ranges, -params.front_half_angle, params.front_half_angle)
    if nearest is not None and nearest < params.threshold:
        return Verdict(True, nearest, f"obstacle at {nearest:.2f} m < threshold {params.threshold:.2f} m")
    return Verdict(False, nearest, "clear")
