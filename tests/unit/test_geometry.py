"""Unit tests of services/sim/geometry.py: exact ray casting and footprint contact."""
from __future__ import annotations

import math

import numpy as np
import pytest

from services.sim.geometry import (
    Footprint,
    Pose,
    cast_circles,
    cast_segments,
)
from services.sim.world import World

W, H = 4.0, 3.0  # box room [0, 4] x [0, 3]
BOX = np.array([[0, 0, W, 0], [W, 0, W, H], [W, H, 0, H], [0, H, 0, 0]], dtype=float)
ORIGIN = (1.0, 1.0)
FP = Footprint(back=-0.1125, front=0.4375, half_width=0.15)  # the packaged car


def box_distance(origin, angles):
    """Analytic distance from a point inside the box to its walls along each ray."""
    ox, oy = origin
    dx, dy = np.cos(angles), np.sin(angles)
    with np.errstate(divide="ignore", invalid="ignore"):
        cands = np.stack([(W - ox) / dx, (0 - ox) / dx, (H - oy) / dy, (0 - oy) / dy])
    cands = np.where(np.isfinite(cands) & (cands > 0), cands, np.inf)
    return cands.min(axis=0)


# ------------------------------------------------------------- World


def test_world_reshapes_and_defaults():
    w = World([0, 0, 1, 0])
    assert w.walls.shape == (1, 4) and w.walls.dtype == float
    assert w.obstacles.shape == (0, 3)


def test_add_obstacle():
    w = World(BOX)
    w.add_obstacle(2.0, 1.5, 0.3)
    assert w.obstacles.tolist() == [[2.0, 1.5, 0.3]]
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError):
            w.add_obstacle(1.0, 1.0, bad)
    assert len(w.obstacles) == 1


# ------------------------------------------------------------- segments


@pytest.mark.parametrize(
    "angle,expected",
    [
        (0.0, 3.0),
        (math.pi / 2, 2.0),
        (math.pi, 1.0),
        (-math.pi / 2, 1.0),
        (math.pi / 4, 2 * math.sqrt(2)),  # top wall at x = 3
        (3 * math.pi / 4, math.sqrt(2)),  # left wall at y = 2
        (-3 * math.pi / 4, math.sqrt(2)),  # the corner (0, 0)
        (-math.pi / 4, math.sqrt(2)),  # bottom wall at x = 2
        (math.atan2(2.0, 3.0), math.hypot(3.0, 2.0)),  # the corner (4, 3)
    ],
)
def test_box_axis_and_diagonal_distances(angle, expected):
    r = cast_segments(ORIGIN, np.array([angle]), BOX)
    assert r.shape == (1,)
    assert r[0] == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("origin", [(1.0, 1.0), (2.0, 1.5), (3.7, 0.2), (0.05, 2.9)])
def test_box_all_directions_match_analytic(origin):
    angles = np.linspace(-math.pi, math.pi, 1441)
    r = cast_segments(origin, angles, BOX)
    assert np.all(np.isfinite(r))
    np.testing.assert_allclose(r, box_distance(origin, angles), rtol=0, atol=1e-9)


def test_nearest_wall_wins_with_inner_wall():
    walls = np.vstack([BOX, [[2.0, 0.0, 2.0, 3.0]]])  # a divider at x = 2
    r = cast_segments(ORIGIN, np.array([0.0, math.pi]), walls)
    np.testing.assert_allclose(r, [1.0, 1.0], atol=1e-12)


def test_rays_that_miss_are_inf():
    wall = np.array([[2.0, -1.0, 2.0, 1.0]])  # x = 2, y in [-1, 1]
    angles = np.array([0.0, math.pi, math.pi / 2, math.atan2(1.5, 2.0), math.atan2(0.9, 2.0)])
    r = cast_segments((0.0, 0.0), angles, wall)
    assert r[0] == pytest.approx(2.0, abs=1e-12)
    assert r[1] == np.inf  # behind
    assert r[2] == np.inf  # parallel to the wall
    assert r[3] == np.inf  # passes above the end
    assert r[4] == pytest.approx(math.hypot(2.0, 0.9), abs=1e-12)


def test_outside_the_room_looking_away_is_inf():
    r = cast_segments((10.0, 10.0), np.array([0.0, math.pi / 2, math.pi / 4]), BOX)
    assert np.all(np.isinf(r))
    back = cast_segments((10.0, 1.0), np.array([math.pi]), BOX)
    assert back[0] == pytest.approx(6.0, abs=1e-12)


def test_no_walls_is_inf():
    r = cast_segments(ORIGIN, np.linspace(0, 1, 5), np.zeros((0, 4)))
    assert r.shape == (5,) and np.all(np.isinf(r))


def test_segment_endpoint_is_a_hit():
    wall = np.array([[2.0, 0.0, 2.0, 1.0]])
    r = cast_segments((0.0, 0.0), np.array([math.atan2(1.0, 2.0)]), wall)
    assert r[0] == pytest.approx(math.sqrt(5.0), abs=1e-12)


# -------------------------------------------------------------- circles


def circle_distance(d: float, r: float, theta: np.ndarray) -> np.ndarray:
    """Distance from the origin to a circle of radius r centred at (d, 0)."""
    disc = r**2 - (d * np.sin(theta)) ** 2
    with np.errstate(invalid="ignore"):
        t = d * np.cos(theta) - np.sqrt(disc)
    return np.where((disc >= 0) & (t >= 0), t, np.inf)


def test_circle_straight_ahead():
    r = cast_circles((0.0, 0.0), np.array([0.0]), np.array([[3.0, 0.0, 1.0]]))
    assert r[0] == pytest.approx(2.0, abs=1e-12)


def test_circle_matches_analytic_over_a_fan():
    d, radius = 3.0, 1.0
    tangent = math.asin(radius / d)
    angles = np.linspace(-0.6, 0.6, 241)
    r = cast_circles((0.0, 0.0), angles, np.array([[d, 0.0, radius]]))
    expected = circle_distance(d, radius, angles)
    np.testing.assert_allclose(r, expected, rtol=0, atol=1e-9)
    assert np.all(np.isfinite(r[np.abs(angles) < tangent - 1e-9]))
    assert np.all(np.isinf(r[np.abs(angles) > tangent + 1e-9]))


def test_circle_translated_origin_and_offset_angle():
    # circle at (1 + 2cos a, 1 + 2sin a) radius 0.5, seen along a: distance 1.5
    a = 0.7
    circle = np.array([[1.0 + 2 * math.cos(a), 1.0 + 2 * math.sin(a), 0.5]])
    r = cast_circles((1.0, 1.0), np.array([a, a + math.pi]), circle)
    assert r[0] == pytest.approx(1.5, abs=1e-12)
    assert r[1] == np.inf  # behind


def test_nearest_circle_wins():
    circles = np.array([[5.0, 0.0, 1.0], [2.0, 0.0, 0.5], [-1.0, 0.0, 0.5]])
    r = cast_circles((0.0, 0.0), np.array([0.0, math.pi]), circles)
    np.testing.assert_allclose(r, [1.5, 0.5], atol=1e-12)


def test_no_circles_is_inf():
    r = cast_circles((0.0, 0.0), np.array([0.0, 1.0]), np.zeros((0, 3)))
    assert np.all(np.isinf(r))


def test_cast_combines_walls_and_obstacles():
    world = World(BOX, [[2.5, 1.0, 0.5]])
    angles = np.array([0.0, math.pi / 2])
    np.testing.assert_allclose(world.cast(ORIGIN, angles), [1.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(world.cast(ORIGIN, angles, include_obstacles=False), [3.0, 2.0], atol=1e-12)


# ------------------------------------------------------ footprint contact


def test_footprint_clear_of_walls():
    world = World(BOX)
    assert world.contact(Pose(2.0, 1.5, 0.0), FP) is None
    assert world.contact(Pose(1.0, 1.0, 2.0), FP) is None


def test_footprint_overlapping_front_wall():
    world = World(BOX)
    point = world.contact(Pose(3.7, 1.5, 0.0), FP)  # front bumper at 4.1375
    assert point is not None
    x, y = point
    assert x == pytest.approx(W, abs=1e-9)
    assert y == pytest.approx(1.5, abs=1e-9)  # middle of the wall piece inside the car


def test_footprint_overlapping_side_wall():
    world = World(BOX)
    point = world.contact(Pose(2.0, 0.1, 0.0), FP)  # right side at y = -0.05
    assert point is not None
    x, y = point
    assert y == pytest.approx(0.0, abs=1e-9)
    assert 2.0 + FP.back <= x <= 2.0 + FP.front
    assert x == pytest.approx(2.0 + (FP.back + FP.front) / 2, abs=1e-9)


def test_footprint_just_clear_and_just_touching():
    world = World(BOX)
    gap = 1e-6
    assert world.contact(Pose(W - FP.front - gap, 1.5, 0.0), FP) is None
    assert world.contact(Pose(W - FP.front + gap, 1.5, 0.0), FP) is not None


def test_footprint_rotated_pose_hits_top_wall():
    world = World(BOX)
    # facing +y: the front bumper is at y + front
    assert world.contact(Pose(2.0, 2.6, math.pi / 2), FP) is not None
    # the same position facing +x only spans y +- half_width: clear
    assert world.contact(Pose(2.0, 2.6, 0.0), FP) is None
    x, y = world.contact(Pose(2.0, 2.6, math.pi / 2), FP)
    assert y == pytest.approx(H, abs=1e-9)
    assert x == pytest.approx(2.0, abs=1e-9)


def _in_footprint(pose: Pose, point, fp: Footprint, tol: float = 1e-9) -> bool:
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    dx, dy = point[0] - pose.x, point[1] - pose.y
    bx, by = c * dx + s * dy, -s * dx + c * dy
    return fp.back - tol <= bx <= fp.front + tol and -fp.half_width - tol <= by <= fp.half_width + tol


def test_footprint_diagonal_pose_corner_crossing():
    world = World(BOX)
    yaw = math.pi / 4
    reach = math.sin(yaw) * FP.front + math.cos(yaw) * FP.half_width  # front-left corner's y offset
    clear = Pose(2.0, H - reach - 0.01, yaw)
    touching = Pose(2.0, H - reach + 0.01, yaw)
    assert world.contact(clear, FP) is None
    point = world.contact(touching, FP)
    assert point is not None
    assert point[1] == pytest.approx(H, abs=1e-9)
    assert _in_footprint(touching, point, FP)


def test_footprint_contact_point_lies_on_wall_and_in_footprint():
    rng = np.random.default_rng(5)
    world = World(BOX)
    hits = 0
    for _ in range(300):
        pose = Pose(float(rng.uniform(-0.2, W + 0.2)), float(rng.uniform(-0.2, H + 0.2)),
                    float(rng.uniform(-math.pi, math.pi)))
        point = world.contact(pose, FP)
        if point is None:
            continue
        hits += 1
        x, y = point
        on_wall = min(abs(x), abs(x - W), abs(y), abs(y - H)) < 1e-9
        assert on_wall
        assert _in_footprint(pose, point, FP)
    assert hits > 50


def test_footprint_entirely_inside_large_room_is_clear_everywhere():
    world = World(BOX)
    rng = np.random.default_rng(9)
    for _ in range(100):
        pose = Pose(float(rng.uniform(0.5, 3.5)), float(rng.uniform(0.5, 2.5)), float(rng.uniform(-math.pi, math.pi)))
        assert world.contact(pose, FP) is None


def test_footprint_touching_circle_obstacle():
    fp = Footprint(back=-0.25, front=0.5, half_width=0.25)  # exact binary numbers
    world = World(np.zeros((0, 4)), [[2.75, 1.0, 0.25]])
    assert world.contact(Pose(2.0, 1.0, 0.0), fp) == pytest.approx((2.5, 1.0), abs=1e-12)
    world_far = World(np.zeros((0, 4)), [[2.75 + 1e-6, 1.0, 0.25]])
    assert world_far.contact(Pose(2.0, 1.0, 0.0), fp) is None


def test_footprint_overlapping_circle_returns_nearest_footprint_point():
    world = World(BOX, [[2.6, 1.7, 0.2]])
    pose = Pose(2.0, 1.5, 0.0)
    point = world.contact(pose, FP)
    assert point == pytest.approx((2.0 + FP.front, 1.5 + FP.half_width), abs=1e-12)  # the front-left corner


def test_footprint_inside_big_circle():
    world = World(np.zeros((0, 4)), [[0.1, 0.0, 5.0]])
    assert world.contact(Pose(0.0, 0.0, 0.3), FP) == pytest.approx((0.1, 0.0), abs=1e-12)


def test_footprint_rotated_pose_against_circle():
    world = World(np.zeros((0, 4)), [[0.0, 0.6, 0.2]])
    assert world.contact(Pose(0.0, 0.0, 0.0), FP) is None  # circle beside the car
    point = world.contact(Pose(0.0, 0.0, math.pi / 2), FP)  # now straight ahead
    assert point == pytest.approx((0.0, FP.front), abs=1e-12)


def test_circle_obstacle_clear():
    world = World(BOX, [[1.0, 2.5, 0.3]])
    assert world.contact(Pose(2.0, 1.5, 0.0), FP) is None
