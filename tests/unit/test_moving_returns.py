"""Moving returns (services/safety/moving.py) on scans of the simulated LiDAR (the realistic one:
noise, dropouts, mixed pixels) in a world of two cars: another car's velocity is measured, walls and
cones never move, and the predictive stop keeps off where an oncoming car can be until it has stopped,
while it does not stop for a car that drives away."""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.params import CarParams, LidarParams, SafetyParams, load
from runtime.stopping import StoppingModel
from services.safety.assessment import Motion
from services.safety.moving import MovingReturns, along_line, free_ends, observable
from services.safety.predictive import PredictiveSafety
from services.sim.courses import COURSES
from services.sim.fleet import CarSpec, Fleet
from services.sim.geometry import Pose

CAR, PARAMS = load(CarParams), load(SafetyParams)
SAFETY, STALE = PARAMS.predictive, PARAMS.stale_timeout  # the predictive policy's tuning, the fail-safe's gap
LIDAR = load(LidarParams, "realistic").model_copy(update={"sweep": False})  # the sweep has tests of its own
DT, SCAN = 0.005, 0.025
STEPS_PER_SCAN = round(SCAN / DT)


def two_cars(other: Pose, other_speed: float, speed: float = 2.0):
    world = COURSES["loop"]().world()
    fleet = Fleet(world, [CarSpec("ego", CAR, LIDAR, Pose(2.0, 1.0, 0.0)), CarSpec("other", CAR, LIDAR, other)])
    return fleet, {"ego": speed, "other": other_speed}


def scans(fleet: Fleet, speeds: dict[str, float], seconds: float):
    """(stamp, rear-axle-frame points, speed) of the ego car's scans while both cars drive straight."""
    ego = fleet.cars["ego"]
    angles = ego.lidar.beam_angles
    for step in range(1, round(seconds / DT) + 1):
        for name, sim in fleet.cars.items():
            sim.set_command(speeds[name], 0.0)
        fleet.step(DT)
        if step % STEPS_PER_SCAN == 0:
            r = ego.lidar.measure(ego.lidar.true_ranges(ego.world, ego.truth.pose))
            ok = np.isfinite(r)
            yield ego.time, np.column_stack([r[ok] * np.cos(angles[ok]) + CAR.lidar_x, r[ok] * np.sin(angles[ok])]), \
                ego.truth.speed


def test_an_oncoming_car_is_measured_at_its_speed_and_the_walls_never_move():
    fleet, speeds = two_cars(Pose(14.0, 1.0, math.pi), 2.0)
    tracker = MovingReturns(SAFETY, CAR, SCAN, STALE)
    measured = []
    for stamp, points, speed in scans(fleet, speeds, 2.5):
        v = tracker.velocities(stamp, points, speed, 0.0)
        moving = np.hypot(*v.T) > SAFETY.moving_min_speed
        on_car = (np.abs(points[:, 1]) < 0.2) & (points[:, 0] > 0.5)  # the other car's face, dead ahead
        assert not (moving & ~on_car & (np.abs(points[:, 1]) > 0.5)).any(), stamp  # no wall moves
        if stamp > 1.0 and on_car.any():  # both at speed, a baseline of history
            measured.append(np.median(v[on_car, 0]))
    print(f"\nmeasured approach speeds: {[round(float(m), 2) for m in measured]}")
    assert len(measured) > 20
    assert np.median(measured) == pytest.approx(-2.0, abs=0.15)  # its ground speed, ours taken out
    seen = [m for m in measured if m != 0.0]  # 0: not matched this scan (its size changed), still for a scan
    assert len(seen) >= 0.9 * len(measured) and min(seen) > -2.6 and max(seen) < -1.4


def test_a_still_car_ahead_is_still():
    fleet, speeds = two_cars(Pose(14.0, 1.0, math.pi), 0.0)
    tracker = MovingReturns(SAFETY, CAR, SCAN, STALE)
    for stamp, points, speed in scans(fleet, speeds, 2.5):
        v = tracker.velocities(stamp, points, speed, 0.0)
        assert not (np.hypot(*v.T) > SAFETY.moving_min_speed).any(), stamp


def test_the_reach_of_an_oncoming_return_runs_to_where_it_would_rest_and_a_receding_one_only_there():
    tracker = MovingReturns(SAFETY, CAR, SCAN, STALE)
    points = np.array([[5.0, 0.0], [5.0, 3.0]])
    rest = CAR.braking_distance(2.0, CAR.command_delay + SAFETY.latency + SCAN)
    coming = tracker.reach(points, np.array([[-2.0, 0.0], [0.0, 0.0]]))
    assert coming[:, 0].min() == pytest.approx(5.0 - rest, abs=SAFETY.moving_sample_step)
    assert ((coming[:, 0] > 5.0 - rest - 0.05) & (coming[:, 0] < 5.05)).all()  # the segment, nothing beyond
    assert [5.0, 3.0] in coming.tolist()  # the still point stays where it is
    going = tracker.reach(points, np.array([[2.0, 0.0], [0.0, 0.0]]))
    ahead = going[np.abs(going[:, 1]) < 1.0]
    assert ahead[:, 0].min() == pytest.approx(5.0 + rest, abs=SAFETY.moving_sample_step)
    assert np.array_equal(tracker.reach(points, np.zeros((2, 2))), points)
    # It may not have seen ours: for as long as our stop takes (1 s here) it may hold its 2 m/s.
    held = tracker.reach(points, np.array([[-2.0, 0.0], [0.0, 0.0]]), our_stop_time=1.0)
    assert held[:, 0].min() == pytest.approx(5.0 - max(rest, 2.0), abs=SAFETY.moving_sample_step)
    going_held = tracker.reach(points, np.array([[2.0, 0.0], [0.0, 0.0]]), our_stop_time=1.0)
    assert np.array_equal(going_held, going)  # driving away: only where it would come to rest
    brakes = SAFETY.model_copy(update={"moving_may_hold_speed": False})
    braking = MovingReturns(brakes, CAR, SCAN, STALE).reach(points, np.array([[-2.0, 0.0], [0.0, 0.0]]), 1.0)
    assert np.array_equal(braking, coming)


def test_a_line_of_returns_shows_only_its_motion_across_it():
    line = np.column_stack([np.linspace(0.0, 0.5, 20), np.zeros(20)])
    assert observable(line, np.array([0.3, 0.05]), SAFETY.moving_line_thickness) == pytest.approx([0.0, 0.05])
    corner = np.concatenate([line, np.column_stack([np.zeros(10), np.linspace(0.0, 0.3, 10)])])
    assert observable(corner, np.array([0.3, 0.05]), SAFETY.moving_line_thickness) == pytest.approx([0.3, 0.05])


def test_a_line_with_ends_of_its_own_shows_its_motion_along_it_less_a_beams_spacing():
    line = np.column_stack([np.full(10, 3.0), np.linspace(-0.25, 0.25, 10)])  # a car's side, 3 m ahead
    ranges = np.concatenate([[5.0], np.hypot(*line.T), [5.0]])  # the background beside it: farther
    idx = np.arange(1, 11)
    assert free_ends(idx, ranges, SAFETY.moving_cluster_gap)
    assert not free_ends(idx, np.concatenate([[2.0], ranges[1:]]), SAFETY.moving_cluster_gap)  # cut by a nearer thing
    assert not free_ends(np.arange(10), ranges[1:], SAFETY.moving_cluster_gap)  # at the scan's edge
    spacing = 0.5 / 9
    assert along_line(line, np.array([0.0, 0.1])) == pytest.approx([0.0, 0.1 - spacing])
    assert along_line(line, np.array([0.0, spacing / 2])) == pytest.approx([0.0, 0.0])  # where its ends fell


def test_a_car_pulling_out_side_on_is_measured_at_its_speed_as_it_turns():
    """builtin:junction: the other car comes down the side corridor at 1 m/s and turns left into the
    main one, ahead of ours, showing ours its side: its motion is along that side."""
    world = COURSES["junction"]().world()
    fleet = Fleet(world, [CarSpec("ego", CAR, LIDAR, Pose(2.0, 1.0, 0.0)),
                          CarSpec("other", CAR, LIDAR, Pose(13.5, 7.0, -math.pi / 2))])
    ego, other = fleet.cars["ego"], fleet.cars["other"]
    tracker = MovingReturns(SAFETY, CAR, SCAN, STALE)
    measured = []
    for step in range(1, round(5.5 / DT) + 1):
        ego.set_command(2.0, 0.0)
        other.set_command(1.0, 0.35 if other.truth.pose.y < 3.0 else 0.0)  # the left turn, from y = 3 m
        fleet.step(DT)
        if step % STEPS_PER_SCAN or ego.time < 4.5:  # from when it turns, seen whole (from 3.6 s)
            continue
        r = ego.lidar.measure(ego.lidar.true_ranges(ego.world, ego.truth.pose))
        ok = np.isfinite(r)
        angles = ego.lidar.beam_angles[ok]
        points = np.column_stack([r[ok] * np.cos(angles) + CAR.lidar_x, r[ok] * np.sin(angles)])
        v = tracker.velocities(ego.time, points, ego.truth.speed, 0.0)
        e, o = ego.truth.pose, other.truth.pose
        on_car = np.hypot(points[:, 0] - (o.x - e.x), points[:, 1] - (o.y - e.y)) < 0.6  # ego's yaw is 0
        measured.append(float(np.median(np.hypot(*v[on_car].T))))
    print(f"\nmeasured speeds while it turns: {[round(m, 2) for m in measured]}")
    assert sum(0.6 < m < 1.4 for m in measured) >= 0.8 * len(measured)


def test_a_gap_in_the_scans_or_returns_at_infinity_forget_or_skip_safely():
    tracker = MovingReturns(SAFETY, CAR, SCAN, STALE)
    points = np.array([[3.0, 0.0], [3.0, 0.01], [np.inf, 0.0], [3.0, 0.02]])
    for k in range(6):
        assert not tracker.velocities(k * SCAN, points, 0.0, 0.0).any()
    tracker.velocities(10.0, points + [[-1.0, 0.0]], 0.0, 0.0)  # 9.9 s later: a gap, not a 10 m/s car
    assert tracker.last == (10.0, 0.0, 0.0) and len(tracker.history) == 1


def judge(safety: PredictiveSafety, fleet: Fleet, speeds: dict[str, float], seconds: float) -> float | None:
    """The first gap between the bumpers (rear axles less the overhangs) at which `safety` stops."""
    other = fleet.cars["other"]
    for stamp, points, speed in scans(fleet, speeds, seconds):
        ranges = np.hypot(points[:, 0] - CAR.lidar_x, points[:, 1])
        angles = np.arctan2(points[:, 1], points[:, 0] - CAR.lidar_x)
        if safety.assess(stamp, angles, ranges, Motion(speed, 0.0, speeds["ego"], 0.0)).engaged:
            ego = fleet.cars["ego"].truth.pose
            return abs(other.truth.pose.x - ego.x) - CAR.rear_axle_to_front - CAR.rear_axle_to_front
    return None


def test_the_stop_for_an_oncoming_car_leaves_room_for_both_to_stop():
    fleet, speeds = two_cars(Pose(14.0, 1.0, math.pi), 2.0)
    gap = judge(PredictiveSafety(PARAMS, CAR, SCAN), fleet, speeds, 4.0)
    static = StoppingModel.of(SAFETY, CAR, SCAN).distance(2.0) + 2.0 * SCAN
    both = static + CAR.braking_distance(2.0, CAR.command_delay + SAFETY.latency + SCAN)
    print(f"\nstopped at a gap of {gap:.2f} m (static world: {static:.2f}, both stopping: {both:.2f})")
    assert gap is not None and gap >= both - 0.15  # the other's stop too, to within its measured speed
    still = PARAMS.model_copy(update={"predictive": SAFETY.model_copy(update={"track_moving": False})})
    fleet, speeds = two_cars(Pose(14.0, 1.0, math.pi), 2.0)
    assert judge(PredictiveSafety(still, CAR, SCAN), fleet, speeds, 4.0) < gap - 0.4  # the static world: too late


def test_a_car_driving_away_faster_does_not_stop_ours():
    # 1.2 m ahead, bumper to bumper: inside the static stopping distance at 2 m/s (0.95 m + its front).
    fleet, speeds = two_cars(Pose(2.0 + 1.2 + CAR.length, 1.0, 0.0), 3.0, speed=2.0)
    assert judge(PredictiveSafety(PARAMS, CAR, SCAN), fleet, speeds, 2.0) is None
