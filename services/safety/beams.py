"""What the safety policies derive from a scan's beam angles alone (the beams' cosines and
sines, runtime.scan_geometry.BeamFan; the front cone's beams), built once per scan geometry
instead of with every scan: the safety controller runs on every scan, on the path from the scan
to the stop, and its beams do not change from one scan to the next."""
from __future__ import annotations

from typing import Callable, Generic, TypeVar

import numpy as np

from runtime.scan_geometry import read_only

T = TypeVar("T")


class PerBeams(Generic[T]):
    """`build(angles)` for the beam angles last asked for, built again only when they change. The
    read-only array it was built for (what `ScanAngles` hands out) is known unchanged at once; any
    other array is compared with it."""

    def __init__(self, build: Callable[[np.ndarray], T]) -> None:
        self._build = build
        self._angles: np.ndarray | None = None
        self._value: T | None = None

    def of(self, angles: np.ndarray) -> T:
        """What `build` gives for `angles`: the last value, unless the angles have changed."""
        known = self._angles
        if self._value is None or known is None or not (angles is known or np.array_equal(angles, known)):
            self._angles = read_only(angles)
            self._value = self._build(self._angles)
        return self._value
