"""Walls as lines in normal form n.p = c in the laser frame (n the unit normal
from the LiDAR toward the wall), as perception fits them and the followers
read them. The fit's extent is measured along (-n_y, n_x) from the normal's
foot; these helpers say which way of it is ahead."""
from __future__ import annotations

import math

import numpy as np


def forward_direction(nx: float, ny: float) -> tuple[np.ndarray, float]:
    """The line's unit direction pointing ahead (x >= 0), and the sign that maps
    the along coordinate onto it."""
    t = np.array([-ny, nx])
    return (t, 1.0) if t[0] >= 0 else (-t, -1.0)


def forward_end(nx: float, ny: float, along_min: float, along_max: float) -> float:
    """How far ahead of the normal's foot, along the line, an extent [along_min, along_max] reaches, m."""
    _, sign = forward_direction(nx, ny)
    return along_max if sign > 0 else -along_min


def line_angle(nx: float, ny: float) -> float:
    """Direction of the line relative to the heading, in (-pi/2, pi/2]."""
    a = math.atan2(nx, -ny)  # the direction vector is n rotated by +90 degrees
    if a > math.pi / 2:
        a -= math.pi
    elif a <= -math.pi / 2:
        a += math.pi
    return a
