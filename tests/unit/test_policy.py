"""Unit tests of services/safety/policy.py (the seed's threshold stop)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.params import LidarParams, SafetyParams, load
from services.safety.assessment import Assessment
from services.safety.policy import threshold_stop

PARAMS = load(SafetyParams).seed  # the seed policy's tuning
LIDAR = load(LidarParams)
ANGLES = LIDAR.beam_angles
CLEAR = 5.0


def scan_with(*points: tuple[float, float], base: float = CLEAR) -> np.ndarray:
    """A scan of `base` everywhere, with (angle_deg, range) returns set on the nearest beams."""
    ranges = np.full(ANGLES.shape, base)
    for deg, r in points:
        ranges[int(np.argmin(np.abs(ANGLES - math.radians(deg))))] = r
    return ranges


def test_packaged_params_are_the_seed_values():
    assert PARAMS.threshold == 0.5
    assert PARAMS.front_half_angle == pytest.approx(math.radians(30))


def test_clear_scan_is_not_engaged():
    v = threshold_stop(ANGLES, scan_with(), PARAMS)
    assert isinstance(v, Assessment)
    assert v.engaged is False
    assert v.min_range == pytest.approx(CLEAR)
    assert v.reason == "clear"


@pytest.mark.parametrize("deg", [0.0, 10.0, -10.0, 29.0, -29.0])
def test_obstacle_in_cone_closer_than_threshold_engages(deg):
    v = threshold_stop(ANGLES, scan_with((deg, 0.3)), PARAMS)
    assert v.engaged is True
    assert v.min_range == pytest.approx(0.3)
    assert "0.30" in v.reason and "0.50" in v.reason


@pytest.mark.parametrize("deg", [31.0, -31.0, 45.0, -90.0, 120.0, -135.0])
def test_obstacle_outside_cone_does_not_engage(deg):
    v = threshold_stop(ANGLES, scan_with((deg, 0.1)), PARAMS)
    assert v.engaged is False
    assert v.min_range == pytest.approx(CLEAR)


def test_obstacle_beyond_threshold_does_not_engage():
    v = threshold_stop(ANGLES, scan_with((0.0, 0.8)), PARAMS)
    assert v.engaged is False
    assert v.min_range == pytest.approx(0.8)


def test_nearest_of_several_is_reported():
    v = threshold_stop(ANGLES, scan_with((5.0, 0.45), (-12.0, 0.2), (40.0, 0.05)), PARAMS)
    assert v.engaged
    assert v.min_range == pytest.approx(0.2)


def test_nan_beams_are_ignored():
    ranges = scan_with()
    cone = np.abs(ANGLES) <= PARAMS.front_half_angle
    ranges[cone] = np.nan
    ranges[int(np.argmin(np.abs(ANGLES)))] = 2.0
    v = threshold_stop(ANGLES, ranges, PARAMS)
    assert v.engaged is False
    assert v.min_range == 2.0


def test_nan_beams_around_a_real_obstacle_do_not_hide_it():
    ranges = np.full(ANGLES.shape, np.nan)
    ranges[int(np.argmin(np.abs(ANGLES - math.radians(3.0))))] = 0.25
    v = threshold_stop(ANGLES, ranges, PARAMS)
    assert v.engaged and v.min_range == pytest.approx(0.25)


def test_all_nan_scan_is_not_engaged():
    v = threshold_stop(ANGLES, np.full(ANGLES.shape, np.nan), PARAMS)
    assert v.engaged is False
    assert v.min_range is None
    assert v.reason == "clear"


def test_all_nan_in_cone_with_close_returns_outside():
    ranges = scan_with((60.0, 0.1), (-60.0, 0.1))
    ranges[np.abs(ANGLES) <= PARAMS.front_half_angle] = np.nan
    v = threshold_stop(ANGLES, ranges, PARAMS)
    assert v.engaged is False and v.min_range is None


def test_exactly_at_threshold_is_not_engaged():
    v = threshold_stop(ANGLES, scan_with((0.0, PARAMS.threshold)), PARAMS)
    assert v.engaged is False
    assert v.min_range == PARAMS.threshold


def test_just_below_threshold_is_engaged():
    v = threshold_stop(ANGLES, scan_with((0.0, np.nextafter(PARAMS.threshold, 0.0))), PARAMS)
    assert v.engaged is True


def test_cone_edges_are_inclusive():
    half = PARAMS.front_half_angle
    angles = np.array([-half - 1e-6, -half, 0.0, half, half + 1e-6])
    assert threshold_stop(angles, np.array([5, 0.2, 5, 5, 5.0]), PARAMS).engaged
    assert threshold_stop(angles, np.array([5, 5, 5, 0.2, 5.0]), PARAMS).engaged
    v = threshold_stop(angles, np.array([0.2, 5, 5, 5, 0.2]), PARAMS)
    assert not v.engaged and v.min_range == 5.0


def test_threshold_variant():
    ranges = scan_with((0.0, 0.8))
    assert not threshold_stop(ANGLES, ranges, PARAMS).engaged
    assert threshold_stop(ANGLES, ranges, PARAMS.model_copy(update={"threshold": 1.0})).engaged


def test_half_angle_variant():
    ranges = scan_with((40.0, 0.2))
    assert not threshold_stop(ANGLES, ranges, PARAMS).engaged
    wide = PARAMS.model_copy(update={"front_half_angle": math.radians(45)})
    assert threshold_stop(ANGLES, ranges, wide).engaged
