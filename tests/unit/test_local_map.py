"""The local map (services/perception/local_map.py): free travel along steering
arcs, forward from what the LiDAR sees and in reverse only through space the
car has seen (or stood in)."""
from __future__ import annotations

import numpy as np

from runtime.params import CarParams, LidarParams, PerceptionParams, load
from schemas import Odometry
from services.perception.local_map import LocalMap
from services.sim.geometry import Pose
from services.sim.simulator import Simulator
from services.sim.world import World

CAR = load(CarParams)
LIDAR = load(LidarParams)
MAP = load(PerceptionParams).local_map
PERIOD = 1.0 / LIDAR.rate_hz
STEPS_PER_SCAN = 5


def drive(world: World, start: Pose, speed: float, seconds: float, local_map: LocalMap | None = None,
          sim: Simulator | None = None) -> tuple[LocalMap, Simulator]:
    """Drive straight at `speed`, feeding every scan and the odometry to the map."""
    sim = sim or Simulator(world, CAR, LIDAR, start, 0)
    local_map = local_map or LocalMap(MAP, CAR, sim.lidar.beam_angles)
    for _ in range(round(seconds / PERIOD)):
        for _ in range(STEPS_PER_SCAN):
            sim.set_command(speed, 0.0)
            sim.step(PERIOD / STEPS_PER_SCAN)
        ranges = sim.scan()
        local_map.update(sim.time, np.where(np.isfinite(ranges), ranges, np.nan),
                         Odometry(stamp=sim.time, speed=sim.truth.speed, steering_angle=sim.truth.steering))
    return local_map, sim


def room() -> World:
    return World(np.array([[0, 0, 10, 0], [10, 0, 10, 10], [10, 10, 0, 10], [0, 10, 0, 0]], dtype=float))


def straight(local_map: LocalMap):
    return min(local_map.clearances(), key=lambda a: abs(a.curvature))


def test_nothing_seen_behind_at_the_start_so_no_reverse_but_forward():
    # Behind the car is the LiDAR's blind cone until it has moved; ahead, 7 m of open floor.
    local_map, _ = drive(room(), Pose(3.0, 5.0, 0.0), 0.0, 0.1)
    assert all(a.reverse == 0.0 for a in local_map.clearances())
    assert straight(local_map).forward == MAP.forward_horizon


def test_standing_within_the_margin_of_a_wall_the_car_may_still_back_away():
    # 1 m at 0.5 m/s, then a stop: the bumper comes to rest about 5 cm from the wall at x = 10.
    local_map, sim = drive(room(), Pose(8.5, 5.0, 0.0), 0.5, 2.0)
    local_map, sim = drive(room(), Pose(8.5, 5.0, 0.0), 0.0, 0.5, local_map, sim)
    gap = 10.0 - (sim.truth.pose.x + CAR.rear_axle_to_front)
    assert 0.0 < gap < MAP.margin and not sim.truth.collided
    assert straight(local_map).forward == 0.0
    assert straight(local_map).reverse >= 0.5  # the way it came is open, though the grown footprint touches


def test_after_driving_on_the_way_back_is_free():
    local_map, sim = drive(room(), Pose(3.0, 5.0, 0.0), 1.0, 2.0)
    assert sim.truth.distance > 1.5
    assert straight(local_map).reverse >= MAP.reverse_horizon - MAP.step


def test_forward_stops_short_of_a_wall_ahead_by_the_margin():
    local_map, sim = drive(room(), Pose(7.0, 5.0, 0.0), 0.5, 1.0)
    gap = 10.0 - (sim.truth.pose.x + CAR.rear_axle_to_front)  # bumper to wall
    assert gap - MAP.margin - MAP.step - 0.05 <= straight(local_map).forward <= gap - MAP.margin + 0.05


def test_reverse_is_limited_by_a_post_seen_on_the_way_in():
    posts = World(room().walls, [(3.0, 5.6, 0.15)])  # beside the path, 0.6 m left of it: passed on the way
    local_map, _ = drive(posts, Pose(2.0, 5.0, 0.0), 1.0, 2.0)
    arcs = local_map.clearances()
    # Backing with the wheels turned left swings the rear right... and with them right, toward the post.
    assert max(a.reverse for a in arcs) > min(a.reverse for a in arcs)


def test_a_new_run_starts_a_new_map():
    local_map, _ = drive(room(), Pose(3.0, 5.0, 0.0), 1.0, 1.0)
    assert len(local_map.keyframes) > 1
    local_map.update(0.0, np.full(len(local_map.angles), np.nan), None)
    assert len(local_map.keyframes) == 1 and local_map.pose == (0.0, 0.0, 0.0)
