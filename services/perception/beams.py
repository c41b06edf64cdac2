"""One scan's beams as perception's fits read them: angle, range (NaN: no
return) and the laser-frame point, computed once per scan from the scanner's
cosines and sines (runtime.scan_geometry.BeamFan, once per scanner)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.scan_geometry import BeamFan


@dataclass(frozen=True)
class Beams:
    angles: np.ndarray
    ranges: np.ndarray  # NaN: no return
    x: np.ndarray  # laser frame: x forward, y left; NaN where the range is
    y: np.ndarray

    @classmethod
    def on(cls, fan: BeamFan, ranges: np.ndarray) -> Beams:
        ranges = np.ascontiguousarray(ranges, dtype=np.float64)
        return cls(fan.angles, ranges, *fan.points(ranges))

    @classmethod
    def of(cls, angles: np.ndarray, ranges: np.ndarray) -> Beams:
        return cls.on(BeamFan(angles), ranges)
