"""A fixed fan of beam angles (relative to the sensor's heading) with their
cosines and sines worked out once: a scan at heading yaw turns the fan by
one cos/sin of yaw instead of computing two per beam."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class BeamFan:
    angles: np.ndarray
    cos: np.ndarray = field(init=False, repr=False)
    sin: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        angles = np.ascontiguousarray(self.angles, dtype=np.float64)
        object.__setattr__(self, "angles", angles)
        object.__setattr__(self, "cos", np.cos(angles))
        object.__setattr__(self, "sin", np.sin(angles))

    def __len__(self) -> int:
        return len(self.angles)

    def at(self, yaw: float) -> np.ndarray:
        """The beams' angles in the world when the sensor heads along `yaw`."""
        return yaw + self.angles
