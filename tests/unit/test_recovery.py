"""Never stuck, never into an opening it cannot turn in (services/wall_follower/
recovery.py, pursuit.py's wrap, bridge and dead end), in the in-process closed
loop with the realistic LiDAR, judged on the sim's ground truth."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from racecar.evaluation.closed_loop import run_loop
from runtime.params import CarParams, LidarParams, WallFollowerParams, load
from schemas import FollowerMode, WallEstimate
from services.sim.courses import get_course
from services.sim.geometry import Pose
from services.sim.maps import load_map
from services.wall_follower.followers import make_follower

REALISTIC = load(LidarParams, "realistic")
CAR = load(CarParams)
LEVINE = Path(__file__).resolve().parents[2] / "maps" / "levine.yaml"


@pytest.mark.parametrize("side, velocity", [(-1, 1.0), (1, 1.0), (1, 2.0), (-1, 2.0)])
def test_dead_end_turns_round_and_comes_back_out_past_the_alcove(side, velocity):
    course = get_course("dead_end")
    follower = load(WallFollowerParams, overrides={"side": side, "velocity": velocity})
    result = run_loop(course.world(), course.starts["right"], follower, 60.0, lidar=REALISTIC)
    states = result.states
    far = max(s.x for s in states)
    back = next((i for i, s in enumerate(states) if s.x < 0.6 and states[i - 1].x >= 0.6 and i > 0), None)
    assert not any(s.collided for s in states)
    assert far > 10.0  # went to the end (12 m)
    assert back is not None  # and came back out of the corridor's mouth
    assert FollowerMode.TURN_ROUND in result.modes
    assert min(s.y for s in states[:back]) > 0.25  # never into the 0.75 m alcove (the wall is at y = 0)


# Laps of Levine Hall's inner block: counterclockwise on its wall from the south corridor (left
# wall), and clockwise (right wall), which meets the west T-junction whose far wall once drew the
# car past the turn and out of the building down the open south corridor.
LAPS = {1: Pose(-1.875, -0.175, 0.0), -1: Pose(7.0, -0.175, np.pi)}
BLOCK_LOOP = (-14.6, 10.6, -1.1, 9.6)  # x_min, x_max, y_min, y_max of the corridors round the block


@pytest.mark.parametrize("side, velocity, duration, distance",
                         [(1, 1.0, 100.0, 95.0), (1, 2.0, 55.0, 100.0), (-1, 2.0, 55.0, 100.0)])
def test_levine_inner_block_laps_never_stuck_never_lost(side, velocity, duration, distance):
    """Its convex corners wrapped, the 0.9 m recess and the doors passed by, no
    5 s without progress, and never out of the corridors round the block."""
    world = load_map(str(LEVINE)).world()
    follower = load(WallFollowerParams, overrides={"side": side, "velocity": velocity})
    result = run_loop(world, LAPS[side], follower, duration, lidar=REALISTIC)
    states = result.states
    assert not any(s.collided for s in states)
    assert states[-1].distance_driven > distance
    assert FollowerMode.WRAP in result.modes
    assert FollowerMode.TRAPPED not in result.modes and FollowerMode.TURN_ROUND not in result.modes
    x_min, x_max, y_min, y_max = BLOCK_LOOP
    assert all(x_min < s.x < x_max and y_min < s.y < y_max for s in states)
    stamps = np.array([s.stamp for s in states])
    driven = np.array([s.distance_driven for s in states])
    window = 5.0
    progress = np.interp(stamps[stamps >= window] - window, stamps, driven)
    assert (driven[stamps >= window] - progress).min() > 0.5  # never 5 s without progress


def test_teleop_holding_the_car_is_not_being_stuck():
    follower = make_follower(load(WallFollowerParams), CAR)
    stopped = {"speed": 0.0, "steering_angle": 0.0}
    for i in range(200):  # 5 s at rest while teleop holds
        stamp = i * 0.025
        follower.hold(stamp)
        plan = follower.update(WallEstimate(stamp=stamp, free_ahead=0.3, odometry={"stamp": stamp, **stopped}))
        assert plan.mode not in (FollowerMode.TURN_ROUND, FollowerMode.TRAPPED)
    follower.hold(-1.0)  # teleop let go: 5 s more at rest against the wall is being stuck
    modes = [follower.update(WallEstimate(stamp=5.0 + i * 0.025, free_ahead=0.3,
                                          odometry={"stamp": 5.0 + i * 0.025, **stopped})).mode for i in range(200)]
    assert FollowerMode.TURN_ROUND in modes or FollowerMode.TRAPPED in modes


def test_a_car_asked_to_stand_still_is_not_stuck():
    """velocity 0 (an operator parked it, or drives it by teleop with navigation off): no manoeuvre."""
    follower = make_follower(load(WallFollowerParams, overrides={"velocity": 0.0}), CAR)
    stopped = {"speed": 0.0, "steering_angle": 0.0}
    for i in range(400):  # 10 s at rest against a wall
        stamp = i * 0.025
        plan = follower.update(WallEstimate(stamp=stamp, free_ahead=0.3, odometry={"stamp": stamp, **stopped}))
        assert plan.mode not in (FollowerMode.TURN_ROUND, FollowerMode.TRAPPED) and plan.speed == 0.0


def test_standing_through_a_perception_outage_is_not_being_stuck():
    """Estimates 1.5 s apart (perception frozen, the car stopped for want of commands; its backlog came
    in after the thaw), at rest on both sides, 2 s and more in all: the watch starts over at the gap,
    so the estimates after it drive on, no manoeuvre; 2 s more at rest after it is being stuck."""
    follower = make_follower(load(WallFollowerParams), CAR)
    stopped = {"speed": 0.0, "steering_angle": 0.0}
    modes = []
    for stamp in (*(i * 0.025 for i in range(41)), *(2.5 + i * 0.025 for i in range(40))):
        modes.append(follower.update(WallEstimate(stamp=stamp, free_ahead=0.3,
                                                  odometry={"stamp": stamp, **stopped})).mode)
    assert FollowerMode.TURN_ROUND not in modes and FollowerMode.TRAPPED not in modes
    later = [follower.update(WallEstimate(stamp=3.5 + i * 0.025, free_ahead=0.3,
                                          odometry={"stamp": 3.5 + i * 0.025, **stopped})).mode for i in range(80)]
    assert FollowerMode.TURN_ROUND in later or FollowerMode.TRAPPED in later
