"""A sweeping LiDAR's beams put in the car's frame of the scan's stamp (runtime.scan_geometry.deskew),
and the predictive safety judging a sweep as it would the same scene taken at one instant."""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.frames import from_frame
from runtime.params import CarParams, LidarParams, SafetyParams, SimParams, load
from runtime.scan_geometry import deskew
from services.safety.assessment import Motion
from services.safety.predictive import PredictiveSafety
from services.sim.geometry import Pose
from services.sim.simulator import Simulator
from services.sim.vehicle import advance_arc
from services.sim.world import World

CAR = load(CarParams, overrides={"model": "kinematic"}).model_copy(update={"command_timeout": 1e9})
CLEAN = load(LidarParams).model_copy(update={"noise_std": 0.0, "range_resolution": 0.0})
SWEEPING = CLEAN.model_copy(update={"sweep": True})
DT = load(SimParams).physics_dt


def test_on_a_straight_a_later_beam_lies_as_far_ahead_as_the_car_drove_meanwhile():
    x, y = deskew(np.array([2.0, 0.0]), np.array([0.0, 1.0]), np.array([0.0, 0.01]), 4.0, 0.0)
    assert x == pytest.approx([2.0, 0.04]) and y == pytest.approx([0.0, 1.0])


@pytest.mark.parametrize("curvature", [-2.0, -0.3, 1e-12, 0.5, 3.0])
def test_in_a_turn_it_is_the_exact_arc_of_the_kinematic_car(curvature):
    rng = np.random.default_rng(0)
    x, y, times = rng.uniform(-5, 5, 50), rng.uniform(-5, 5, 50), rng.uniform(0.0, 0.03, 50)
    speed = 3.0
    got_x, got_y = deskew(x, y, times, speed, curvature)
    for i in range(50):
        pose = advance_arc(Pose(0.0, 0.0, 0.0), speed * times[i], curvature)  # where the car was at the beam
        want = from_frame(x[i], y[i], pose.x, pose.y, pose.yaw)
        assert (got_x[i], got_y[i]) == pytest.approx(want, abs=1e-12)


def test_at_rest_or_at_one_instant_nothing_moves():
    x, y = np.array([1.0, -2.0]), np.array([0.5, 3.0])
    for times, speed in ((np.array([0.0, 0.0]), 4.0), (np.array([0.01, 0.02]), 0.0)):
        got = deskew(x, y, times, speed, 1.0)
        assert np.array_equal(got[0], x) and np.array_equal(got[1], y)


def scene(lidar: LidarParams, turning: float) -> tuple[np.ndarray, Motion, float]:
    """A car at 4 m/s (turning `turning` rad) toward a wall about 2 m ahead of its bumper, within the
    stopping distance the safety checks, and its scan once the sweep is over: ranges (NaN for none),
    the motion at the scan's stamp, the stamp."""
    world = World([[1.6, -20.0, 1.6, 20.0]])
    sim = Simulator(world, CAR, lidar, Pose(-3.0, 0.0, 0.0))
    sim.set_command(4.0, turning)
    for _ in range(round(1.2 / DT)):
        sim.step(DT)
    stamp = sim.time
    motion = Motion(sim.truth.speed, sim.truth.steering, 4.0, turning)
    sweep = round(lidar.sweep_duration / DT) + 1
    instant = sim.lidar.true_ranges(world, sim.truth.pose)
    for _ in range(sweep):
        sim.step(DT)
    ranges = sim.swept_ranges(stamp) if lidar.sweep else instant
    return np.where(np.isfinite(ranges), ranges, np.nan), motion, stamp


@pytest.mark.parametrize("turning", [0.0, 0.05])
def test_safety_judges_a_sweep_as_it_judges_the_scene_at_the_stamp(turning):
    safety = load(SafetyParams)
    instant, motion, stamp = scene(CLEAN, turning)
    swept, swept_motion, swept_stamp = scene(SWEEPING, turning)
    assert (swept_motion, swept_stamp) == (motion, stamp)
    at_stamp = PredictiveSafety(safety, CAR, 0.025).assess(stamp, CLEAN.beam_angles, instant, motion).path_distance
    judged = PredictiveSafety(safety, CAR, 0.025).assess(stamp, SWEEPING.beam_angles, swept, motion,
                                                         SWEEPING.time_increment).path_distance
    raw = PredictiveSafety(safety, CAR, 0.025).assess(stamp, SWEEPING.beam_angles, swept, motion).path_distance
    assert at_stamp is not None and math.isfinite(at_stamp)
    assert judged == pytest.approx(at_stamp, abs=safety.predictive.sweep_step / 2)  # on the same step of the sweep
    # Without it the wall looks up to a sweep's travel nearer (4 m/s x 18.75 ms = 7.5 cm at the last beam).
    assert raw <= at_stamp - safety.predictive.sweep_step + 1e-9
