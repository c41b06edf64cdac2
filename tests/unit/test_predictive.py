"""Unit tests of the predictive safety controller (services/safety/predictive.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.params import CarParams, LidarParams, SafetyParams, load
from runtime.stopping import StoppingModel
from runtime.swept import swept_contact
from schemas import LaserScan
from services.safety.assessment import Motion
from services.safety.policy import threshold_stop
from services.safety.predictive import PredictiveSafety, ittc
from services.sim.geometry import cast_circles, cast_segments

CAR = load(CarParams)
LIDAR = load(LidarParams)
SAFETY = load(SafetyParams)
PARAMS = SAFETY.predictive  # the predictive policy's tuning
ANGLES = LIDAR.beam_angles
PERIOD = 1.0 / LIDAR.rate_hz


def scan(walls=(), cones=()) -> np.ndarray:
    """Noise-free ranges from the LiDAR at the origin (laser frame), NaN for no return."""
    r = np.full(ANGLES.shape, np.inf)
    if len(walls):
        r = np.minimum(r, cast_segments((0.0, 0.0), ANGLES, np.asarray(walls, dtype=float)))
    if len(cones):
        r = np.minimum(r, cast_circles((0.0, 0.0), ANGLES, np.asarray(cones, dtype=float)))
    r[r > LIDAR.range_max] = np.inf
    return np.where(np.isfinite(r), r, np.nan)


def cone_ahead_of_bumper(gap: float, lateral: float = 0.0, radius: float = 0.15) -> list[list[float]]:
    """A cone whose surface is `gap` ahead of the front bumper (laser frame)."""
    bumper = CAR.rear_axle_to_front - CAR.lidar_x
    return [[bumper + gap + radius, lateral, radius]]


@pytest.mark.parametrize("v", [0.0, 1.0, 2.0, 4.0])
def test_stopping_distance_is_delay_plus_braking_plus_margin(v):
    expected = v * (CAR.command_delay + PARAMS.latency) + CAR.braking_distance(v, 0.0) + PARAMS.margin
    assert StoppingModel.of(PARAMS, CAR, PERIOD).distance(v) == pytest.approx(expected)
    assert StoppingModel.of(PARAMS, CAR, PERIOD).distance(-v) == pytest.approx(expected)


def test_a_changed_car_changes_the_stopping_distance():
    soft_brakes = CAR.model_copy(update={"max_deceleration": 1.75, "command_delay": 0.1})
    soft, ours = StoppingModel.of(PARAMS, soft_brakes, PERIOD), StoppingModel.of(PARAMS, CAR, PERIOD)
    assert soft.distance(2.0) > ours.distance(2.0) + 0.5


def test_swept_contact_straight_ahead_is_the_gap_to_the_bumper():
    points = np.array([[CAR.rear_axle_to_front + 1.0, 0.0], [CAR.rear_axle_to_front + 2.0, 0.1]])
    assert swept_contact(points, 0.0, CAR, 3.0, 0.01) == pytest.approx(1.0, abs=0.011)
    assert swept_contact(points, 0.0, CAR, 0.5, 0.01) is None  # beyond the horizon


def test_swept_contact_ignores_points_beside_the_path():
    beside = np.array([[x, CAR.width / 2 + 0.05] for x in np.linspace(0.0, 3.0, 30)])
    assert swept_contact(beside, 0.0, CAR, 3.0, 0.02) is None


def test_in_a_turn_a_wall_beside_the_arc_is_clear_but_a_cone_on_it_is_not():
    steering = 0.3
    curvature = math.tan(steering) / CAR.wheelbase
    radius = 1.0 / curvature  # turning left round (0, radius)
    # A wall straight ahead of the car but outside the turning circle's swept band.
    ahead = np.array([[2.0, y] for y in np.linspace(-1.0, 0.3, 40)])
    assert swept_contact(ahead, 0.0, CAR, 3.0, 0.02) is not None  # straight: it would hit
    assert swept_contact(ahead, curvature, CAR, 3.0, 0.02) is None  # turning: it passes by
    # A cone on the arc, 90 degrees round, far outside the seed's +-30 degree cone from the car.
    on_arc = np.array([[radius, radius]])
    contact = swept_contact(on_arc, curvature, CAR, 4.0, 0.02)
    assert contact is not None and contact == pytest.approx(math.pi / 2 * radius - CAR.rear_axle_to_front, abs=0.1)
    assert math.degrees(math.atan2(radius, radius - CAR.lidar_x)) > 30


def test_ittc_is_range_over_closing_speed():
    r = scan(cones=[[2.15, 0.0, 0.15]])
    assert ittc(ANGLES, r, 2.0) == pytest.approx(1.0, abs=0.01)
    assert ittc(ANGLES, r, 0.0) is None


def make() -> PredictiveSafety:
    return PredictiveSafety(SAFETY, CAR, PERIOD)


@pytest.mark.parametrize("v", [1.0, 2.0, 4.0])
def test_stops_in_time_for_a_cone_ahead_and_not_earlier_than_needed(v):
    need = StoppingModel.of(PARAMS, CAR, PERIOD).distance(v) + v * PERIOD
    just_inside = make().assess(0.0, ANGLES, scan(cones=cone_ahead_of_bumper(need - 0.05)), Motion(v, 0.0, v))
    assert just_inside.engaged and just_inside.path_distance <= need
    just_outside = make().assess(0.0, ANGLES, scan(cones=cone_ahead_of_bumper(need + 0.1)), Motion(v, 0.0, v))
    assert not just_outside.engaged


def test_a_wall_beside_the_path_never_stops_it():
    corridor = [[-2.0, -0.5, 20.0, -0.5], [-2.0, 0.5, 20.0, 0.5]]  # 1 m corridor, 0.35 m each side of the car
    assert not make().assess(0.0, ANGLES, scan(walls=corridor), Motion(4.0, 0.0, 4.0)).engaged
    # while the seed's +-30 degree rule at its 0.5 m threshold sees the walls and would not
    # (and at 1.0 m it would stop needlessly)
    assert threshold_stop(ANGLES, scan(walls=corridor), SAFETY.seed.model_copy(update={"threshold": 1.1})).engaged


def test_cone_just_inside_the_path_off_axis_is_caught():
    cone = cone_ahead_of_bumper(0.4, lateral=CAR.width / 2 + 0.15 - 0.05)  # 5 cm overlap with the footprint
    assert make().assess(0.0, ANGLES, scan(cones=cone), Motion(1.0, 0.0, 1.0)).engaged


def test_hold_until_clear_then_release_without_chatter():
    safety = make()
    cone = scan(cones=cone_ahead_of_bumper(0.3))
    assert safety.assess(0.0, ANGLES, cone, Motion(1.0, 0.0, 1.0)).engaged
    # stopped in front of the cone: held, however long
    for k in range(1, 100):
        assert safety.assess(k * PERIOD, ANGLES, cone, Motion(0.0, 0.0, 1.0)).engaged
    # the cone is taken away: released only after min_hold, and only once
    empty = scan()
    t0 = 100 * PERIOD
    states = [safety.assess(t0 + k * PERIOD, ANGLES, empty, Motion(0.0, 0.0, 1.0)).engaged for k in range(40)]
    assert states[0] is False  # held long enough already
    assert not any(states)


def test_release_needs_room_for_the_requested_speed_plus_hysteresis():
    safety = make()
    assert safety.assess(0.0, ANGLES, scan(cones=cone_ahead_of_bumper(0.2)), Motion(1.0, 0.0, 1.0)).engaged
    # At rest, a cone further than the margin but closer than what 2 m/s would need: still held.
    edge = StoppingModel.of(PARAMS, CAR, PERIOD).distance(2.0) + PARAMS.release_margin - 0.1
    held = safety.assess(1.0, ANGLES, scan(cones=cone_ahead_of_bumper(edge)), Motion(0.0, 0.0, 2.0))
    assert held.engaged
    released = safety.assess(1.1, ANGLES, scan(cones=cone_ahead_of_bumper(edge + 0.3)), Motion(0.0, 0.0, 2.0))
    assert not released.engaged


def test_min_hold_is_respected():
    safety = make()
    safety.assess(0.0, ANGLES, scan(cones=cone_ahead_of_bumper(0.2)), Motion(1.0, 0.0, 1.0))
    assert safety.assess(PARAMS.min_hold / 2, ANGLES, scan(), Motion(0.0, 0.0, 1.0)).engaged
    assert not safety.assess(PARAMS.min_hold + 0.01, ANGLES, scan(), Motion(0.0, 0.0, 1.0)).engaged


def test_stale_engages_until_a_clear_scan():
    safety = make()
    safety.stale(3.0)
    assert safety.engaged
    assert not safety.assess(3.0 + PARAMS.min_hold, ANGLES, scan(), Motion(0.0, 0.0, 1.0)).engaged


def laser_scan(ranges: list) -> LaserScan:
    return LaserScan(stamp=1.0, angle_min=LIDAR.angle_min, angle_max=float(ANGLES[-1]),
                     angle_increment=LIDAR.angle_increment, scan_time=PERIOD, range_min=LIDAR.range_min,
                     range_max=LIDAR.range_max, ranges=ranges)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 0.0, -1.0, 0.01, 50.0, None])
def test_bad_beams_mean_no_return_and_do_not_stop_the_car(bad):
    ranges = [bad] * LIDAR.beams
    r = laser_scan(ranges).ranges_array()
    assert np.isnan(r).all()
    assert not make().assess(0.0, ANGLES, r, Motion(2.0, 0.0, 2.0)).engaged


def test_bad_beams_mixed_with_a_real_cone_still_stop_it():
    real = scan(cones=cone_ahead_of_bumper(0.3))
    ranges = [None if np.isnan(v) else float(v) for v in real]
    for i in range(0, LIDAR.beams, 3):
        ranges[i] = -1.0 if i % 2 else 0.0
    r = laser_scan(ranges).ranges_array()
    assert make().assess(0.0, ANGLES, r, Motion(1.0, 0.0, 1.0)).engaged


def test_the_sweep_follows_the_steering_already_commanded():
    """Driving straight at a wall 0.8 m ahead of the bumper that reaches 0.2 m
    right of the centreline: with a full right turn already commanded the
    servo turns at 3.2 rad/s and the swept path clears the wall's end; with a
    left turn it still hits; at 8 m/s the servo has too little time."""
    wall = np.array([[1.2, y] for y in np.linspace(-0.2, 3.0, 80)])
    full = math.tan(CAR.max_steering_angle) / CAR.wheelbase
    assert swept_contact(wall, 0.0, CAR, 3.0, 0.02) == pytest.approx(0.76, abs=0.03)
    assert swept_contact(wall, 0.0, CAR, 3.0, 0.02, target_curvature=-full, speed=1.0) is None
    assert swept_contact(wall, 0.0, CAR, 3.0, 0.02, target_curvature=-full, speed=4.0) is None
    assert swept_contact(wall, 0.0, CAR, 3.0, 0.02, target_curvature=full, speed=1.0) is not None
    assert swept_contact(wall, 0.0, CAR, 3.0, 0.02, target_curvature=-full, speed=8.0) is not None
