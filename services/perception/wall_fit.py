"""The seed's wall fit: least-squares line through the beams of a
window on the wall's side, in the laser frame (x forward, y left)."""
from __future__ import annotations

import math

from runtime.params import PerceptionParams
from schemas import WallLine


def window(side: int, params: PerceptionParams) -> tuple[float, float]:
    """Beam angles used for a wall: the seed's -pi/8..3pi/8 on the left, mirrored on the right."""
    if side > 0:
        return params.window_near, params.window_far
    return -params.window_far, -params.window_near


def wall_line(slope: float, intercept: float, rms: float, points: int) -> WallLine:
    """The fit y = slope x + intercept as perception reports it."""
    return WallLine(distance=abs(intercept) / math.sqrt(1.0 + slope * slope), slope=slope, intercept=intercept,
                    angle=math.atan(slope), points=points, rms_residual=rms)
