"""A sweeping LiDAR (lidar.yaml `sweep`): each beam taken at its own time within the scan, as a
spinning head takes them, so a moving, turning car sees the motion distortion a Hokuyo shows."""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.params import CarParams, LidarParams, SimParams, load
from services.sim.geometry import Pose
from services.sim.simulator import Simulator
from services.sim.world import World

CAR = load(CarParams, overrides={"model": "kinematic"}).model_copy(update={"command_timeout": 1e9})
DT = load(SimParams).physics_dt
CLEAN = load(LidarParams).model_copy(update={"noise_std": 0.0, "range_resolution": 0.0})
SWEEPING = CLEAN.model_copy(update={"sweep": True})
WALL_AHEAD = World([[8.0, -20.0, 8.0, 20.0]])  # a wall across the way, 8 m ahead of the start


def test_the_hokuyo_s_timing():
    """One head turn a scan (25 ms at 40 Hz), 0.25 deg a beam: 1/1440 of a turn, 17.4 us."""
    assert SWEEPING.time_increment == pytest.approx(0.025 / 1440, rel=1e-9)
    assert SWEEPING.sweep_duration == pytest.approx(0.025 * 270 / 360, rel=1e-9)  # 18.75 ms over 270 deg
    assert CLEAN.time_increment == 0.0 and CLEAN.sweep_duration == 0.0


def driven(lidar: LidarParams, speed: float, steering: float, seconds: float) -> Simulator:
    sim = Simulator(WALL_AHEAD, CAR, lidar, Pose(0.0, 0.0, 0.0))
    sim.set_command(speed, steering)
    for _ in range(round(seconds / DT)):
        sim.step(DT)
    return sim


def test_driving_at_the_wall_each_beam_sees_it_from_where_the_car_was_then():
    sim = driven(SWEEPING, 4.0, 0.0, 1.5)  # at 4 m/s, steady
    start = sim.time - SWEEPING.sweep_duration  # the sweep just over
    swept = sim.swept_ranges(start)
    middle = SWEEPING.beams // 2  # straight ahead
    taken_at = start + middle * SWEEPING.time_increment
    expected = sim.lidar.true_ranges(sim.world, sim.pose_at(taken_at))[middle]
    assert swept[middle] == pytest.approx(expected, abs=2e-3)  # the group's pose: within 2 mm at 4 m/s
    at_start = sim.lidar.true_ranges(sim.world, sim.pose_at(start))[middle]
    assert at_start - swept[middle] == pytest.approx(4.0 * middle * SWEEPING.time_increment, abs=2e-3)  # 3.8 cm


def test_turning_the_sweep_bends_a_straight_wall():
    """At a yaw rate the beams late in the sweep are turned by rate x time: the distortion de-skewing removes."""
    sim = driven(SWEEPING, 2.0, CAR.max_steering_angle, 1.0)
    start = sim.time - SWEEPING.sweep_duration
    swept, instant = sim.swept_ranges(start), sim.lidar.true_ranges(sim.world, sim.pose_at(start))
    seen = np.isfinite(swept) & np.isfinite(instant)
    first, last = np.flatnonzero(seen)[[0, -1]]
    assert abs(swept[first] - instant[first]) < abs(swept[last] - instant[last])  # the later, the more
    yaw_rate = 2.0 * math.tan(CAR.max_steering_angle) / CAR.wheelbase
    assert abs(sim.pose_at(sim.time).yaw - sim.pose_at(start).yaw) == pytest.approx(
        yaw_rate * SWEEPING.sweep_duration, rel=0.02)


def test_without_a_sweep_nothing_changes():
    a, b = driven(CLEAN, 3.0, 0.1, 1.0), driven(CLEAN, 3.0, 0.1, 1.0)
    assert np.array_equal(a.scan(), b.scan())
    assert np.array_equal(a.lidar.true_ranges(a.world, a.truth.pose), a.swept_ranges(a.time))  # one instant
