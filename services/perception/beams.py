"""One scan's beams as perception's fits read them: angle, range (NaN: no
return) and the laser-frame point, computed once per scan. The cosines and
sines of a scanner's fixed beam angles are computed once per scanner
(`BeamTable`), not per scan."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BeamTable:
    angles: np.ndarray
    cos: np.ndarray
    sin: np.ndarray

    @classmethod
    def of(cls, angles: np.ndarray) -> BeamTable:
        angles = np.ascontiguousarray(angles, dtype=float)
        return cls(angles, np.cos(angles), np.sin(angles))

    def beams(self, ranges: np.ndarray) -> Beams:
        ranges = np.ascontiguousarray(ranges, dtype=float)
        with np.errstate(invalid="ignore"):  # an infinite range on an axis: inf * 0 is NaN, no point
            return Beams(self.angles, ranges, ranges * self.cos, ranges * self.sin)


@dataclass(frozen=True)
class Beams:
    angles: np.ndarray
    ranges: np.ndarray  # NaN: no return
    x: np.ndarray  # laser frame: x forward, y left; NaN where the range is
    y: np.ndarray

    @classmethod
    def of(cls, angles: np.ndarray, ranges: np.ndarray) -> Beams:
        return BeamTable.of(angles).beams(ranges)
