"""Unit tests of services/sim/simulator.py and services/sim/lidar.py in box rooms."""
from __future__ import annotations

import math

import numpy as np
import pytest
from sim_reference import advance

from runtime.params import CarParams, LidarParams, SimParams, load
from services.sim.geometry import Pose
from services.sim.lidar import Lidar
from services.sim.simulator import Simulator
from services.sim.world import World

# An ideal car (no delay, instant speed and steering) isolates geometry and
# integration; tests/unit/test_dynamics.py covers the real actuation limits.
# Commands are held for seconds (as if re-sent); the watchdog has tests of its own (test_watchdog.py).
KINEMATIC = load(CarParams, overrides={"model": "kinematic"})  # the bicycle these tests integrate exactly
CAR = KINEMATIC.model_copy(update={"command_timeout": 1e9, "command_delay": 0.0, "max_acceleration": 1e15,
                                   "max_deceleration": 1e15, "max_steering_rate": 1e15})
LIDAR = load(LidarParams)
EXACT = LIDAR.model_copy(update={"noise_std": 0.0})
FAN = load(SimParams).truth_fan_beams
DT = load(SimParams).physics_dt
FRONT = CAR.rear_axle_to_front


def box(w: float, h: float) -> np.ndarray:
    return np.array([[0, 0, w, 0], [w, 0, w, h], [w, h, 0, h], [0, h, 0, 0]], dtype=float)


def box_distance(origin, angles, w, h):
    ox, oy = origin
    dx, dy = np.cos(angles), np.sin(angles)
    with np.errstate(divide="ignore", invalid="ignore"):
        cands = np.stack([(w - ox) / dx, -ox / dx, (h - oy) / dy, -oy / dy])
    return np.where(np.isfinite(cands) & (cands > 0), cands, np.inf).min(axis=0)


def sim_in_box(start=Pose(1.0, 1.5, 0.0), w=4.0, h=3.0, lidar=EXACT, seed=0) -> Simulator:
    return Simulator(World(box(w, h)), CAR, lidar, start, seed=seed)


FORWARD = int(np.argmin(np.abs(LIDAR.beam_angles)))


# ------------------------------------------------------------------- lidar


def test_beam_angles():
    lid = Lidar(LIDAR, CAR.lidar_x, np.random.default_rng(0))
    assert lid.beam_angles.shape == (1081,)
    assert lid.beam_angles[0] == pytest.approx(-math.radians(135), abs=1e-12)
    assert lid.beam_angles[-1] == pytest.approx(math.radians(135), abs=1e-12)
    assert lid.beam_angles[FORWARD] == pytest.approx(0.0, abs=1e-12)
    assert FORWARD == 540


def test_lidar_origin_is_mounted_ahead_of_rear_axle():
    lid = Lidar(LIDAR, CAR.lidar_x, np.random.default_rng(0))
    assert lid.origin(Pose(1.0, 2.0, 0.0)) == pytest.approx((1.0 + CAR.lidar_x, 2.0), abs=1e-12)
    assert lid.origin(Pose(1.0, 2.0, math.pi / 2)) == pytest.approx((1.0, 2.0 + CAR.lidar_x), abs=1e-12)


def test_scan_length():
    assert sim_in_box().scan().shape == (LIDAR.beams,)
    assert len(sim_in_box(lidar=LIDAR).scan()) == 1081


def test_forward_beam_is_distance_from_lidar_to_wall():
    sim = sim_in_box(Pose(1.0, 1.5, 0.0))
    expected = 4.0 - (1.0 + CAR.lidar_x)
    assert abs(sim.scan()[FORWARD] - expected) <= LIDAR.range_resolution


def test_forward_beam_rotated_pose():
    sim = sim_in_box(Pose(2.0, 1.0, math.pi / 2))
    expected = 3.0 - (1.0 + CAR.lidar_x)
    assert abs(sim.scan()[FORWARD] - expected) <= LIDAR.range_resolution


@pytest.mark.parametrize("pose", [Pose(1.0, 1.5, 0.0), Pose(2.5, 0.8, 2.2), Pose(2.0, 2.0, -1.0)])
def test_whole_noise_free_scan_matches_analytic_box(pose):
    sim = sim_in_box(pose)
    lid = sim.lidar
    expected = box_distance(lid.origin(pose), pose.yaw + lid.beam_angles, 4.0, 3.0)
    scan = sim.scan()
    assert np.all(np.isfinite(scan))
    assert np.max(np.abs(scan - expected)) <= LIDAR.range_resolution / 2 + 1e-12


def test_ranges_are_quantised_to_resolution():
    scan = sim_in_box(lidar=LIDAR).scan()
    steps = scan / LIDAR.range_resolution
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)


def test_noise_has_configured_std_and_is_seeded():
    pose = Pose(1.0, 1.5, 0.0)
    exact = sim_in_box(pose).scan()
    noisy = sim_in_box(pose, lidar=LIDAR, seed=1).scan()
    again = sim_in_box(pose, lidar=LIDAR, seed=1).scan()
    other = sim_in_box(pose, lidar=LIDAR, seed=2).scan()
    np.testing.assert_array_equal(noisy, again)
    assert not np.array_equal(noisy, other)
    err = noisy - exact
    assert 0.8 * LIDAR.noise_std < np.std(err) < 1.2 * LIDAR.noise_std
    assert abs(np.mean(err)) < 0.003


def test_beyond_range_max_is_inf():
    sim = sim_in_box(Pose(1.0, 1.5, 0.0), w=30.0)
    scan = sim.scan()
    lid = sim.lidar
    true = box_distance(lid.origin(sim.truth.pose), lid.beam_angles, 30.0, 3.0)
    assert scan[FORWARD] == np.inf
    assert np.all(np.isinf(scan[true > LIDAR.range_max + LIDAR.range_resolution]))
    near = true < LIDAR.range_max - LIDAR.range_resolution
    assert near.any() and np.all(np.isfinite(scan[near]))


def test_range_max_variant():
    short = EXACT.model_copy(update={"range_max": 2.0})
    scan = sim_in_box(Pose(1.0, 1.5, 0.0), lidar=short).scan()
    assert scan[FORWARD] == np.inf  # 2.725 m > 2 m
    left = int(np.argmin(np.abs(sim_in_box().lidar.beam_angles - math.pi / 2)))
    assert scan[left] == pytest.approx(1.5, abs=LIDAR.range_resolution)


def test_scan_sees_obstacles():
    world = World(box(4.0, 3.0))
    world.add_obstacle(2.5, 1.5, 0.25)
    sim = Simulator(world, CAR, EXACT, Pose(1.0, 1.5, 0.0))
    expected = 2.5 - 0.25 - (1.0 + CAR.lidar_x)
    assert abs(sim.scan()[FORWARD] - expected) <= LIDAR.range_resolution


# ------------------------------------------------------------ wall distances


def test_wall_distances_in_a_long_corridor():
    sim = Simulator(World(box(20.0, 3.0)), CAR, EXACT, Pose(10.0, 1.0, 0.0))
    left, right = sim.wall_distances(FAN)
    assert left == pytest.approx(2.0, abs=1e-9)
    assert right == pytest.approx(1.0, abs=1e-9)


def test_wall_distances_follow_the_heading():
    sim = Simulator(World(box(20.0, 3.0)), CAR, EXACT, Pose(10.0, 1.0, math.pi))
    left, right = sim.wall_distances(FAN)
    assert left == pytest.approx(1.0, abs=1e-9)  # facing -x, the car's left is -y
    assert right == pytest.approx(2.0, abs=1e-9)


def test_wall_distances_tilted_car_is_perpendicular_distance():
    # yaw 0.3 in a corridor: the perpendicular distance does not depend on yaw
    pose = Pose(10.0, 1.2, 0.3)
    sim = Simulator(World(box(20.0, 3.0)), CAR, EXACT, pose)
    ox, oy = sim.lidar.origin(pose)
    left, right = sim.wall_distances(FAN)
    # the fan samples every pi/(FAN-1): the nearest ray is at most half a step off the normal
    half_step = math.pi / (FAN - 1) / 2
    for got, true in ((left, 3.0 - oy), (right, oy)):
        assert true - 1e-12 <= got <= true / math.cos(half_step) + 1e-12


def test_wall_distances_ignore_obstacles():
    world = World(box(20.0, 3.0))
    world.add_obstacle(10.275, 1.6, 0.2)
    sim = Simulator(world, CAR, EXACT, Pose(10.0, 1.0, 0.0))
    assert sim.wall_distances(FAN)[0] == pytest.approx(2.0, abs=1e-9)


def test_wall_distances_none_without_a_wall_in_range():
    world = World([[-50.0, 0.0, 50.0, 0.0]])  # a single wall on the right
    sim = Simulator(world, CAR, EXACT, Pose(0.0, 1.0, 0.0))
    left, right = sim.wall_distances(FAN)
    assert left is None
    assert right == pytest.approx(1.0, abs=1e-9)
    far = Simulator(World([[-50.0, -12.0, 50.0, -12.0]]), CAR, EXACT, Pose(0.0, 0.0, 0.0))
    assert far.wall_distances(FAN) == (None, None)


# ------------------------------------------------------------------ driving


def test_initial_truth():
    sim = sim_in_box()
    t = sim.truth
    assert t.pose == Pose(1.0, 1.5, 0.0)
    assert (t.speed, t.steering, t.collided, t.collision_point, t.distance) == (0.0, 0.0, False, None, 0.0)
    assert sim.time == 0.0 and sim.actuators.last_command == (0.0, 0.0)


def test_no_command_stays_put():
    sim = sim_in_box()
    for _ in range(10):
        sim.step(DT)
    assert sim.truth.pose == Pose(1.0, 1.5, 0.0)
    assert sim.time == pytest.approx(10 * DT)


def test_straight_drive_distance_and_time():
    sim = sim_in_box(Pose(0.5, 1.5, 0.0), w=10.0)
    sim.set_command(1.0, 0.0)
    for _ in range(200):
        sim.step(DT)
    assert sim.time == pytest.approx(1.0)
    assert sim.truth.pose.x == pytest.approx(1.5, abs=1e-9)
    assert sim.truth.pose.y == pytest.approx(1.5, abs=1e-12)
    assert sim.truth.distance == pytest.approx(1.0, abs=1e-9)
    assert sim.truth.speed == 1.0 and not sim.truth.collided


def test_steps_integrate_the_bicycle_exactly():
    start = Pose(10.0, 8.0, 0.4)
    sim = Simulator(World(box(20.0, 20.0)), CAR, EXACT, start)
    sim.set_command(2.0, 0.3)
    for _ in range(400):
        sim.step(DT)
    expected = advance(start, 2.0, 0.3, CAR.wheelbase, 400 * DT)
    assert sim.truth.pose.x == pytest.approx(expected.x, abs=1e-9)
    assert sim.truth.pose.y == pytest.approx(expected.y, abs=1e-9)
    assert sim.truth.steering == 0.3
    # distance driven is the arc length travelled, like the car's odometry
    assert sim.truth.distance == pytest.approx(400 * 2.0 * DT, abs=1e-9)


def test_driving_into_a_wall_collides_and_stops():
    sim = sim_in_box(Pose(1.0, 1.5, 0.0))
    sim.set_command(1.0, 0.0)
    steps = 0
    while not sim.truth.collided and steps < 2000:
        sim.step(DT)
        steps += 1
    t = sim.truth
    assert t.collided
    assert t.speed == 0.0
    # the car stays at its last free pose, just short of the wall
    assert 4.0 - DT - 1e-9 <= t.pose.x + FRONT <= 4.0
    assert t.collision_point is not None
    cx, cy = t.collision_point
    assert cx == pytest.approx(4.0, abs=1e-9)
    assert abs(cy - 1.5) <= CAR.width / 2 + 1e-9
    # expected travel: the front bumper starts at 1.4375 and stops at the wall
    assert steps == pytest.approx((4.0 - (1.0 + FRONT)) / DT, abs=1.5)
    assert t.distance == pytest.approx(t.pose.x - 1.0, abs=1e-9)


def test_crashed_car_does_not_move_afterwards():
    sim = sim_in_box(Pose(1.0, 1.5, 0.0))
    sim.set_command(CAR.max_speed, 0.0)
    for _ in range(500):
        sim.step(DT)
    assert sim.truth.collided
    pose, dist, point = sim.truth.pose, sim.truth.distance, sim.truth.collision_point
    sim.set_command(-2.0, 0.3)  # even a reverse command does nothing
    time_before = sim.time
    for _ in range(100):
        sim.step(DT)
    assert sim.truth.pose == pose
    assert sim.truth.distance == dist
    assert sim.truth.collision_point == point
    assert sim.truth.speed == 0.0 and sim.truth.collided
    assert sim.time == pytest.approx(time_before + 100 * DT)


def test_reversing_into_the_back_wall_collides():
    sim = sim_in_box(Pose(1.0, 1.5, 0.0))
    sim.set_command(-1.0, 0.0)
    for _ in range(400):
        sim.step(DT)
    t = sim.truth
    assert t.collided and t.speed == 0.0
    assert t.collision_point[0] == pytest.approx(0.0, abs=1e-9)
    assert 0.0 <= t.pose.x - CAR.rear_axle_to_back <= DT + 1e-9


def test_hitting_an_obstacle_collides():
    world = World(box(6.0, 3.0))
    world.add_obstacle(3.0, 1.5, 0.2)
    sim = Simulator(world, CAR, EXACT, Pose(1.0, 1.5, 0.0))
    sim.set_command(2.0, 0.0)
    for _ in range(500):
        sim.step(DT)
    t = sim.truth
    assert t.collided
    assert math.hypot(t.collision_point[0] - 3.0, t.collision_point[1] - 1.5) <= 0.2 + 1e-9
    assert t.pose.x + FRONT < 2.8 + 1e-9


# --------------------------------------------------------------- commands


def test_set_command_clamps_speed_and_steering():
    sim = sim_in_box()
    sim.set_command(10.0, 1.0)
    assert sim.actuators.last_command == (CAR.max_speed, CAR.max_steering_angle)
    sim.set_command(-10.0, -1.0)
    assert sim.actuators.last_command == (-CAR.max_speed, -CAR.max_steering_angle)
    sim.set_command(1.25, -0.1)
    assert sim.actuators.last_command == (1.25, -0.1)


def test_clamped_command_is_what_the_car_does():
    sim = sim_in_box(Pose(1.0, 1.5, 0.0), w=40.0)
    sim.set_command(100.0, 0.0)
    sim.step(0.1)
    assert sim.truth.speed == CAR.max_speed
    assert sim.truth.pose.x == pytest.approx(1.0 + CAR.max_speed * 0.1, abs=1e-12)


@pytest.mark.parametrize("speed,steer", [(math.nan, 0.0), (0.0, math.nan), (math.inf, 0.0), (0.0, -math.inf)])
def test_set_command_rejects_non_finite(speed, steer):
    sim = sim_in_box()
    sim.set_command(1.0, 0.1)
    with pytest.raises(ValueError):
        sim.set_command(speed, steer)
    assert sim.actuators.last_command == (1.0, 0.1)


# ------------------------------------------------------------ start poses


@pytest.mark.parametrize("start", [Pose(3.8, 1.5, 0.0), Pose(1.0, 0.05, 0.0), Pose(2.0, 2.9, math.pi / 2),
                                   Pose(0.05, 1.5, 0.0)])
def test_start_pose_overlapping_a_wall_raises(start):
    with pytest.raises(ValueError, match="overlaps"):
        sim_in_box(start)


def test_start_pose_overlapping_an_obstacle_raises():
    world = World(box(4.0, 3.0))
    world.add_obstacle(1.2, 1.5, 0.1)
    with pytest.raises(ValueError):
        Simulator(world, CAR, EXACT, Pose(1.0, 1.5, 0.0))


def test_footprint_from_car_params():
    fp = sim_in_box().footprint
    assert fp.back == -CAR.rear_axle_to_back
    assert fp.front == pytest.approx(CAR.length - CAR.rear_axle_to_back)
    assert fp.half_width == CAR.width / 2


def test_a_start_that_sees_no_wall_is_refused_a_reset_there_is_not():
    """A run started where the LiDAR sees nothing would measure nothing (a map's grey background)."""
    far = Simulator(World([[-50.0, -12.0, 50.0, -12.0]]), CAR, EXACT, Pose(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"pose \(0, 0, 0\) sees no wall within the LiDAR's 10 m"):
        far.check_start(Pose(0.0, 0.0, 0.0))
    far.check_start(Pose(0.0, -9.0, 0.0))  # 3 m from the wall
    far.reset(Pose(0.0, 0.0, 0.0))  # an operator's reset may put it anywhere free
