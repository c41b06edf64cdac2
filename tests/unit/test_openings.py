"""Openings past a side wall's end (services/perception/openings.py), on scans
ray-cast from exact wall segments. Laser frame: x forward, y left; the right
wall at y = -1."""
from __future__ import annotations

import numpy as np
import pytest

from runtime.params import LidarParams, PerceptionParams, load
from services.perception.estimate import estimate
from services.sim.geometry import cast_segments

LIDAR = load(LidarParams)
PARAMS = load(PerceptionParams)
ANGLES = LIDAR.beam_angles


def right_wall(*segments: tuple[float, float, float, float]):
    """The robust right wall of a scan from the origin of the given segments."""
    ranges = cast_segments((0.0, 0.0), ANGLES, np.array(segments, dtype=float))
    ranges = np.where(np.isfinite(ranges) & (ranges <= LIDAR.range_max), ranges, np.nan)
    return estimate(0.0, ANGLES, ranges, PARAMS).right_robust


def test_a_straight_wall_has_no_opening():
    wall = right_wall((-3, -1, 8, -1))
    assert wall is not None and wall.opening is None


def test_a_side_corridor_is_an_opening_as_wide_as_it_and_deep():
    # The wall ends 0.5 m ahead; a corridor 1.8 m wide runs off to the right, the wall resumes after it.
    wall = right_wall((-3, -1, 0.5, -1), (0.5, -1, 0.5, -8), (2.3, -1, 2.3, -8), (2.3, -1, 8, -1), (-3, 1.5, 8, 1.5))
    assert wall.opening is not None
    assert wall.opening.start == pytest.approx(0.5, abs=0.06)
    assert wall.opening.width == pytest.approx(1.8, abs=0.1)
    assert wall.opening.depth > 2.0


def test_a_doorway_is_narrow_and_a_recess_is_shallow():
    door = right_wall((-3, -1, 0.5, -1), (0.5, -1, 0.5, -5), (0.5, -5, 1.4, -5), (1.4, -5, 1.4, -1), (1.4, -1, 8, -1))
    assert door.opening is not None and door.opening.width == pytest.approx(0.9, abs=0.1)
    recess = right_wall((-3, -1, 0.5, -1), (0.5, -1, 0.5, -1.6), (0.5, -1.6, 2.3, -1.6), (2.3, -1.6, 2.3, -1),
                        (2.3, -1, 8, -1))
    assert recess.opening is not None and recess.opening.depth == pytest.approx(0.6, abs=0.1)


def test_a_wall_stepped_back_less_than_the_tolerance_is_the_same_wall():
    wall = right_wall((-3, -1, 0.5, -1), (0.5, -1, 0.5, -1.13), (0.5, -1.13, 8, -1.13))
    assert wall.opening is None


def test_lost_returns_alone_are_not_an_opening():
    ranges = cast_segments((0.0, 0.0), ANGLES, np.array([(-3, -1, 8, -1)], dtype=float))
    ranges = np.where(np.isfinite(ranges), ranges, np.nan)
    ahead = (ANGLES < -0.15) & (ANGLES > -0.4)  # the grazing beams past 2.5 m: as if they returned nothing
    ranges[ahead] = np.nan
    wall = estimate(0.0, ANGLES, ranges, PARAMS).right_robust
    assert wall is not None and wall.opening is None
