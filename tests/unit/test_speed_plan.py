"""The pursuit's speed plan (services/wall_follower/speed_plan.py) and its contract with the
predictive safety controller: one stopping model (runtime/stopping.py) and one sweep
(runtime/swept.py), so that on a static scene the planned speed never makes safety step in."""
from __future__ import annotations

import numpy as np
import pytest

from racecar.evaluation import floors
from racecar.evaluation.closed_loop import run_loop
from runtime.params import (
    CarParams,
    LidarParams,
    PerceptionParams,
    PredictiveParams,
    SafetyParams,
    WallFollowerParams,
    load,
)
from runtime.stopping import StoppingModel, fastest_within
from schemas import Odometry, PathClearance
from services.perception.path_clearance import PathClearances
from services.safety.assessment import Motion
from services.safety.predictive import PredictiveSafety
from services.sim.geometry import Pose
from services.sim.maps import load_map
from services.wall_follower.speed_plan import BrakingLimit, clearance_for

CAR = load(CarParams)
LIDAR = load(LidarParams)
REALISTIC = load(LidarParams, "realistic")  # noise, dropouts, mixed pixels: the experiments' LiDAR
SAFETY = load(SafetyParams)
PREDICTIVE = SAFETY.section("predictive", PredictiveParams)
TUNING = load(WallFollowerParams).pursuit
PERIOD = 1.0 / LIDAR.rate_hz
MODEL = StoppingModel.of(PREDICTIVE, CAR, PERIOD)
BRAKING = BrakingLimit(CAR, MODEL)


def fan(distances: list[float]) -> list[PathClearance]:
    steerings = np.linspace(-CAR.max_steering_angle, CAR.max_steering_angle, len(distances))
    return [PathClearance(steering=float(s), distance=d) for s, d in zip(steerings, distances)]


def test_the_clearance_of_a_steering_is_the_least_of_the_sweeps_round_it():
    clearances = fan([1.0, 2.0, 3.0, 4.0, 5.0])  # steerings -0.34, -0.17, 0, 0.17, 0.34
    assert clearance_for(clearances, 0.0, 0.0) == 3.0
    assert clearance_for(clearances, 0.05, 0.0) == 3.0  # between 0 and 0.17: the lesser
    assert clearance_for(clearances, -0.05, 0.0) == 2.0
    assert clearance_for(clearances, 0.0, 0.2) == 1.0  # the band reaches past -0.17
    assert clearance_for(clearances, 1.0, 0.0) == 5.0  # beyond full lock: the end of the fan


@pytest.mark.parametrize("seed", range(5))
def test_a_speed_the_braking_limit_allows_leaves_the_safety_controllers_envelope_free_at_the_next_scan(seed):
    """For any free travel and the car's speed, the command the limit allows needs no more than that
    travel for the safety controller's stop at the next scan (at the speed the car can have by then,
    or the command) plus the scan's travel: the contract, whatever the tuning's margins."""
    rng = np.random.default_rng(seed)
    for _ in range(200):
        free, measured = rng.uniform(0.0, 6.0), rng.uniform(0.0, CAR.max_speed)
        v = BRAKING.fastest(free, measured, CAR.max_speed, TUNING)
        next_speed = max(v, measured - CAR.max_deceleration * (PERIOD - CAR.command_delay))
        if v > 0.0:
            assert MODEL.envelope(next_speed, v) + next_speed * PERIOD <= free + 1e-9
        assert BRAKING.fastest(free + 0.1, measured, CAR.max_speed, TUNING) >= v  # more room is never slower


def test_fastest_within_is_the_largest_speed_that_fits():
    needed = lambda v: 0.5 + v * v / 7.0  # noqa: E731
    v = fastest_within(2.0, needed, 4.0)
    assert needed(v) <= 2.0 < needed(v + 1e-6)
    assert fastest_within(0.4, needed, 4.0) == 0.0 and fastest_within(10.0, needed, 4.0) == 4.0


def test_perceptions_sweep_is_the_safety_controllers_own():
    """The distance perception reports for a steering is where the safety controller's sweep for that
    steering finds the first contact: a wall 3 m ahead, wheels straight."""
    angles = LIDAR.beam_angles
    with np.errstate(divide="ignore"):
        ranges = np.where(np.cos(angles) > 0, 3.0 / np.cos(angles), np.nan)
    ranges = np.where(ranges <= LIDAR.range_max, ranges, np.nan)
    x, y = ranges * np.cos(angles), ranges * np.sin(angles)
    odometry = Odometry(stamp=0.0, speed=2.0, steering_angle=0.0)
    clearances = PathClearances(load(PerceptionParams).path_clearance, CAR).of(x, y, odometry)
    straight = clearance_for(clearances, 0.0, 0.0)
    assert straight == pytest.approx(3.0 + CAR.lidar_x - CAR.rear_axle_to_front, abs=0.021)  # the sweep's step
    safety = PredictiveSafety(SAFETY, CAR, PERIOD)
    too_fast = fastest_within(straight, lambda v: MODEL.envelope(v, v), CAR.max_speed) + 0.3
    verdict = safety.assess(0.0, angles, ranges, Motion(too_fast, 0.0, too_fast, 0.0))
    assert verdict.engaged and verdict.path_distance == pytest.approx(straight, abs=1e-9)


# Random static scenes: generated floors (rooms, doorways, alcoves, side corridors) that none of the
# buildings experiment's routes use, each on a random wall at a random speed: 1..4 m/s.
SCENES = [(int(s), int(side), round(float(v), 2)) for s, side, v in zip(
    np.random.default_rng(31).integers(10, 1000, 4), np.random.default_rng(32).choice([-1, 1], 4),
    np.random.default_rng(33).uniform(1.0, 4.0, 4))]
SCENE_S = 12.0  # sim seconds of each: corners, junctions and doorways at speed


@pytest.mark.parametrize("seed,side,velocity", SCENES)
def test_on_a_static_scene_the_planned_speed_never_makes_the_safety_controller_stop(seed, side, velocity, tmp_path):
    floor = floors.generate(seed)
    floors.write(floor, tmp_path, "floor")
    start = floor.starts["left" if side > 0 else "right"]
    follower = load(WallFollowerParams, overrides={"side": side, "velocity": velocity})
    result = run_loop(load_map(str(tmp_path / "floor.yaml")).world(), Pose(*start), follower, SCENE_S,
                      lidar=REALISTIC, safety=SAFETY)
    assert not result.states[-1].collided
    assert result.states[-1].distance_driven > 0.5 * velocity * SCENE_S  # it drove, it did not creep
    assert result.safety_stops == [], [(s.stamp, s.mode, s.assessment.reason) for s in result.safety_stops]


def test_the_follower_reads_the_safety_controllers_model_from_its_file():
    assert StoppingModel.packaged(CAR, PERIOD) == MODEL


def test_the_follower_builds_in_a_process_that_has_not_loaded_the_safety_controller():
    """The wall follower service imports no other service: it reads safety.yaml's model without the
    safety policies' registry (which `load(SafetyParams)` would need)."""
    import subprocess
    import sys
    code = ("import sys; from runtime.params import CarParams, WallFollowerParams, load; "
            "from services.wall_follower.followers import make_follower; "
            "make_follower(load(WallFollowerParams), load(CarParams)); "
            "assert 'services.safety' not in sys.modules; print('built')")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "built" in done.stdout, done.stderr


def test_the_steering_is_turned_only_when_the_car_cannot_brake_for_its_sweep_and_not_far():
    measured = 3.0
    slowest = max(0.0, measured - CAR.max_deceleration * PERIOD)
    needed = BRAKING.needed(slowest, measured, TUNING)
    steerings = np.linspace(-CAR.max_steering_angle, CAR.max_steering_angle, 17)
    open_right = fan([needed + 1.0 if s <= -0.1 else needed - 0.5 for s in steerings])
    # The pursuit asks for -0.05: its band's sweeps are blocked; the nearest one the car can brake for
    # is at -0.1275 (the fan's step is 0.0425), within max_steering_aside.
    turned = BRAKING.steerable(open_right, -0.05, measured, TUNING)
    assert turned == pytest.approx(-0.1275) and abs(turned + 0.05) <= TUNING.max_steering_aside
    assert BRAKING.steerable(open_right, -0.2, measured, TUNING) == -0.2  # its own sweep is free: kept
    far = TUNING.model_copy(update={"max_steering_aside": 0.05})
    assert BRAKING.steerable(open_right, -0.05, measured, far) == -0.05  # too far to turn: safety's business
