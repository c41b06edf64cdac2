"""Reference helpers the sim's tests compare against (not used by the sim itself)."""
from __future__ import annotations

import math

import numpy as np

from services.sim.geometry import Pose
from services.sim.grid import GridMap
from services.sim.vehicle import advance_arc


def advance(pose: Pose, speed: float, steering: float, wheelbase: float, dt: float) -> Pose:
    """Constant speed and steering for dt, on the bicycle model."""
    return advance_arc(pose, speed * dt, math.tan(steering) / wheelbase)


def grid_to_image(grid: GridMap) -> np.ndarray:
    """The grid as a map_server image (occupied black, free white, row 0 at the top)."""
    return np.where(grid.occupied[::-1], 0, 254).astype(np.uint8)
