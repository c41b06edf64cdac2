"""Unit tests of services/sim/grid.py (occupancy grids: rasterizing, ray
casting, footprint contact) and services/sim/world.py (static map plus
round obstacles), against analytic geometry (test_grid_raycast.py checks the
caster against the exact cell traversal).

Grid ray casting is exact only to within a cell, and for a ray grazing a
corner the *range* error can be large (the ray may slip past the corner cell
and hit the next wall), so accuracy is checked on hit *points*: each must lie
within sqrt(2) * resolution of an analytic wall."""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.params import CarParams, load
from runtime.scan_geometry import BeamFan
from services.sim.geometry import Footprint, Pose, cast_circles, cast_segments
from services.sim.grid import RASTER_THICKNESS_CELLS, GridMap, rasterize
from services.sim.world import SegmentMap, World

RES = 0.05
# A hit lies on the face of the first occupied cell; rasterizing puts that face up to
# half the raster thickness plus half a cell diagonal off the analytic line.
TOL = (RASTER_THICKNESS_CELLS / 2 + math.sqrt(2) / 2) * RES
BEAMS = 1081
ANGLES = np.linspace(-math.pi, math.pi, BEAMS)
CAR = load(CarParams)
FP = Footprint(-CAR.rear_axle_to_back, CAR.rear_axle_to_front, CAR.width / 2)


def box(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return np.array([[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]], dtype=float)


ROOM = box(0.0, 0.0, 4.0, 3.0)
ROOM_WITH_DIAGONAL = np.vstack([ROOM, [[1.5, 0.5, 3.0, 2.2]]])
INTERIOR = [(1.0, 1.5), (0.3, 0.3), (3.7, 2.6), (2.0, 1.5), (3.5, 0.4), (0.6, 2.7)]


def point_segment_distance(px: np.ndarray, py: np.ndarray, walls: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest segment."""
    px, py = np.asarray(px)[:, None], np.asarray(py)[:, None]
    x0, y0, x1, y1 = walls.T
    ex, ey = x1 - x0, y1 - y0
    u = np.clip(((px - x0) * ex + (py - y0) * ey) / (ex * ex + ey * ey), 0.0, 1.0)
    return np.hypot(px - (x0 + u * ex), py - (y0 + u * ey)).min(axis=1)


def hit_points(origin, angles, ranges):
    return origin[0] + ranges * np.cos(angles), origin[1] + ranges * np.sin(angles)


@pytest.fixture(scope="module")
def room_grid() -> GridMap:
    return rasterize(ROOM, RES)


@pytest.fixture(scope="module")
def diagonal_grid() -> GridMap:
    return rasterize(ROOM_WITH_DIAGONAL, RES)


# ----------------------------------------------------------------- rasterize


def test_rasterize_extent_and_origin(room_grid):
    g = room_grid
    assert g.origin == Pose(-1.0, -1.0, 0.0)
    assert g.occupied.shape == (round(5.0 / RES), round(6.0 / RES))
    assert g.size_m == pytest.approx((6.0, 5.0))
    # every occupied cell centre is within half a cell of a wall (default thickness: one cell)
    i, j = np.nonzero(g.occupied)
    cx, cy = g.origin.x + (j + 0.5) * RES, g.origin.y + (i + 0.5) * RES
    assert point_segment_distance(cx, cy, ROOM).max() <= RASTER_THICKNESS_CELLS * RES / 2 + 1e-12
    # and every cell centre within a quarter cell of a wall is occupied (no gaps)
    ai, aj = np.indices(g.occupied.shape)
    ax, ay = g.origin.x + (aj + 0.5) * RES, g.origin.y + (ai + 0.5) * RES
    near = point_segment_distance(ax.ravel(), ay.ravel(), ROOM) <= RES / 4
    assert g.occupied.ravel()[near].all()


def test_rasterize_thickness():
    g = rasterize(np.array([[0.0, 0.0, 2.0, 0.0]]), RES, margin=0.5, thickness=0.3)
    column = g.occupied[:, g.occupied.shape[1] // 2]
    assert column.sum() == pytest.approx(0.3 / RES, abs=1)


def test_grid_rejects_bad_input():
    with pytest.raises(ValueError):
        GridMap(np.zeros((0, 3), dtype=bool), RES, Pose(0, 0, 0))
    with pytest.raises(ValueError):
        GridMap(np.zeros(5, dtype=bool), RES, Pose(0, 0, 0))
    with pytest.raises(ValueError):
        GridMap(np.zeros((3, 3), dtype=bool), 0.0, Pose(0, 0, 0))


# ------------------------------------------------------------- ray casting


ROOM_CORNERS = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]])


@pytest.mark.parametrize("walls_name", ["room", "diagonal"])
@pytest.mark.parametrize("origin", INTERIOR)
def test_hit_points_within_one_cell_of_walls(room_grid, diagonal_grid, walls_name, origin):
    grid, walls = (room_grid, ROOM) if walls_name == "room" else (diagonal_grid, ROOM_WITH_DIAGONAL)
    assert grid.contact(Pose(origin[0], origin[1], 0.0), Footprint(-1e-3, 1e-3, 1e-3)) is None
    ranges = grid.cast(origin, ANGLES, 20.0)
    hit = np.isfinite(ranges)
    x, y = hit_points(origin, ANGLES[hit], ranges[hit])
    err = point_segment_distance(x, y, walls)
    assert err.max() <= TOL, f"worst hit {err.max():.4f} m from a wall at beam {np.flatnonzero(hit)[err.argmax()]}"
    # A closed room, so every ray should hit; the only ones that do not are
    # aimed at a room corner (see test_closed_room_does_not_leak_at_corners).
    exact = cast_segments(origin, ANGLES, walls)
    ex, ey = hit_points(origin, ANGLES[~hit], exact[~hit])
    corner_gap = np.hypot(ex[:, None] - ROOM_CORNERS[:, 0], ey[:, None] - ROOM_CORNERS[:, 1]).min(axis=1)
    assert (corner_gap <= TOL).all(), f"rays escaped the room away from its corners: beams {np.flatnonzero(~hit)}"
    assert hit.sum() >= BEAMS - 2
    # and typically the hit lies on the wall's rasterized face, one cell or less from the line
    assert np.median(err) <= RES + 1e-6


@pytest.mark.parametrize("origin, angle", [((0.3, 0.3), -3 * math.pi / 4),
                                           ((1.0, 1.5), math.atan2(-1.5, -1.0))])
def test_closed_room_does_not_leak_at_corners(room_grid, origin, angle):
    r = room_grid.cast(origin, np.array([angle]), 20.0)[0]
    exact = math.hypot(*origin)  # the ray runs into the corner (0, 0)
    assert r == pytest.approx(exact, abs=2 * RES)


def test_one_cell_diagonal_wall_stops_every_ray():
    walls = np.array([[0.0, 0.0, 3.0, 3.0]])
    grid = rasterize(walls, RES)
    origin = (2.0, 0.5)
    angles = np.linspace(math.pi / 4 + 0.3, math.pi / 4 + 1.5, 2001)
    exact = cast_segments(origin, angles, walls)
    x, y = hit_points(origin, angles, exact)
    inner = np.isfinite(exact) & (x > 0.2) & (x < 2.8)  # away from the wall's ends
    assert inner.sum() > 1500
    angles, exact = angles[inner], exact[inner]
    ranges = grid.cast(origin, angles, 20.0)
    leaked = ~(ranges <= exact + TOL)
    assert not leaked.any(), f"{leaked.sum()} of {len(angles)} rays passed through the wall"


def test_ranges_match_analytic_box_perpendicular(room_grid):
    origin = (1.0, 1.5)
    angles = np.array([0.0, math.pi / 2, math.pi, -math.pi / 2])
    exact = np.array([3.0, 1.5, 1.0, 1.5])
    np.testing.assert_allclose(room_grid.cast(origin, angles, 20.0), exact, atol=RES)


def test_rays_that_miss_everything_are_inf():
    grid = rasterize(np.array([[0.0, 0.0, 2.0, 0.0]]), RES)  # one wall along y = 0
    origin = (1.0, 0.5)
    up = np.linspace(0.1, math.pi - 0.1, 50)
    assert np.isinf(grid.cast(origin, up, 100.0)).all()
    down = grid.cast(origin, np.array([-math.pi / 2]), 100.0)
    assert down[0] == pytest.approx(0.5, abs=RES)


def test_empty_grid_has_no_returns():
    grid = GridMap(np.zeros((20, 30), dtype=bool), RES, Pose(0.0, 0.0, 0.0))
    assert np.isinf(grid.cast((0.7, 0.5), ANGLES, 100.0)).all()


def test_ray_from_outside_the_grid_has_no_return(room_grid):
    # the ray would enter the grid and hit the room, but outside the grid there are no returns
    assert np.isinf(room_grid.cast((-2.0, 1.5), np.array([0.0]), 100.0)).all()


def test_ray_from_inside_a_wall_is_zero(room_grid):
    # the wall x = 0 is drawn in the cells covering x in [-0.05, 0)
    assert room_grid.cast((-0.025, 1.5), np.array([0.0, 1.0]), 10.0).tolist() == [0.0, 0.0]


def test_max_range_is_honoured(room_grid):
    origin = (1.0, 1.5)
    assert room_grid.cast(origin, np.array([0.0]), 2.5)[0] == math.inf  # wall at 3 m
    assert room_grid.cast(origin, np.array([0.0]), 3.5)[0] == pytest.approx(3.0, abs=RES)
    limit = 1.5
    ranges = room_grid.cast(origin, ANGLES, limit)
    exact = cast_segments(origin, ANGLES, ROOM)
    finite = np.isfinite(ranges)
    assert (ranges[finite] <= limit).all()
    assert finite[exact < limit - 2 * RES].all()
    assert not finite[exact > limit + 2 * RES].any()
    assert finite.any() and not finite.all()


def test_segment_map_max_range():
    m = SegmentMap(ROOM)
    r = m.cast((1.0, 1.5), np.array([0.0, math.pi]), 2.0)
    assert r[0] == math.inf and r[1] == pytest.approx(1.0)


# ------------------------------------------------------------- rotated grid


def ring_grid(rows: int, cols: int, origin: Pose) -> GridMap:
    occupied = np.zeros((rows, cols), dtype=bool)
    occupied[[0, -1], :] = True
    occupied[:, [0, -1]] = True
    return GridMap(occupied, RES, origin)


def ring_walls(grid: GridMap) -> np.ndarray:
    """The ring's midline (through the border cells' centres), in the world."""
    rows, cols = grid.occupied.shape
    h = RES / 2
    corners = [(h, h), (cols * RES - h, h), (cols * RES - h, rows * RES - h), (h, rows * RES - h)]
    world = [grid.to_world(gx, gy) for gx, gy in corners]
    return np.array([[*world[k], *world[(k + 1) % 4]] for k in range(4)])


@pytest.mark.parametrize("yaw", [0.0, 0.6, math.pi / 2, -2.3, math.pi])
def test_rotated_grid_hits_the_rotated_rectangle(yaw):
    grid = ring_grid(40, 60, Pose(2.0, -1.0, yaw))
    walls = ring_walls(grid)
    for gx, gy in [(1.5, 1.0), (0.2, 0.2), (2.8, 1.8), (0.7, 1.6)]:
        origin = grid.to_world(gx, gy)
        ranges = grid.cast(origin, ANGLES, 20.0)
        assert np.isfinite(ranges).all()
        x, y = hit_points(origin, ANGLES, ranges)
        err = point_segment_distance(x, y, walls)
        assert err.max() <= TOL, f"yaw {yaw}, origin grid ({gx}, {gy}): worst {err.max():.4f} m"


def test_rotated_grid_rays_follow_the_world_frame():
    yaw = math.pi / 2
    grid = ring_grid(40, 60, Pose(2.0, -1.0, yaw))  # 3 m along world +y, 2 m along world -x
    origin = grid.to_world(1.0, 1.0)  # 1 m from the grid's x = 0 and y = 0 edges
    assert origin == pytest.approx((1.0, 0.0))
    # world +y is grid +x: 2 m to the far midline at grid x = 2.975
    r = grid.cast(origin, np.array([math.pi / 2, -math.pi / 2, 0.0, math.pi]), 20.0)
    # world +y: grid +x, far edge at grid x = 2.95; world -y: grid -x, edge at 0.05;
    # world +x: grid -y, edge at 0.05; world -x: grid +y, edge at 1.95
    np.testing.assert_allclose(r, [1.95, 0.95, 0.95, 0.95], atol=RES)


def test_rotated_grid_max_range():
    grid = ring_grid(40, 60, Pose(2.0, -1.0, 0.6))
    origin = grid.to_world(1.5, 1.0)
    exact = cast_segments(origin, ANGLES, ring_walls(grid))
    r = grid.cast(origin, ANGLES, 0.9)
    assert np.isinf(r[exact > 0.9 + 2 * RES]).all()
    assert np.isfinite(r[exact < 0.9 - 2 * RES]).all()


# ------------------------------------------------------------------ contact


def test_contact_clear_pose_is_none(room_grid):
    for pose in [Pose(2.0, 1.5, 0.0), Pose(1.0, 1.0, 0.8), Pose(3.0, 2.0, math.pi)]:
        assert room_grid.contact(pose, FP) is None


@pytest.mark.parametrize("pose, wall", [
    (Pose(3.8, 1.5, 0.0), 1),  # front bumper through x = 4
    (Pose(0.05, 1.5, 0.0), 3),  # rear bumper through x = 0
    (Pose(2.0, 0.1, 0.0), 0),  # right side through y = 0
    (Pose(2.0, 2.85, math.pi / 2), 2),  # front through y = 3, facing up
])
def test_contact_with_a_wall_is_near_that_wall(room_grid, pose, wall):
    point = room_grid.contact(pose, FP)
    assert point is not None
    # near the wall it touched, and on the car
    d = point_segment_distance(np.array([point[0]]), np.array([point[1]]), ROOM[wall:wall + 1])[0]
    assert d <= TOL
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    bx = c * (point[0] - pose.x) + s * (point[1] - pose.y)
    by = -s * (point[0] - pose.x) + c * (point[1] - pose.y)
    assert FP.back - 1e-9 <= bx <= FP.front + 1e-9 and abs(by) <= FP.half_width + 1e-9


def test_contact_detects_a_thin_wall_under_the_middle_of_the_car():
    occupied = np.zeros((40, 40), dtype=bool)
    occupied[:, 20] = True  # one cell thick, at grid x in [1.0, 1.05)
    grid = GridMap(occupied, RES, Pose(0.0, 0.0, 0.0))
    point = grid.contact(Pose(0.9, 1.0, 0.0), FP)  # car spans x in [0.79, 1.34]
    assert point is not None and 1.0 <= point[0] <= 1.05
    assert grid.contact(Pose(0.3, 1.0, 0.0), FP) is None  # spans [0.19, 0.74]


def test_contact_partly_outside_the_grid():
    grid = GridMap(np.zeros((40, 40), dtype=bool), RES, Pose(0.0, 0.0, 0.0))  # 2 m x 2 m, all free
    assert grid.contact(Pose(1.0, 1.0, 0.0), FP) is None
    point = grid.contact(Pose(1.7, 1.0, 0.0), FP)  # front bumper at 2.1375 m
    assert point is not None
    gx, gy = grid.to_grid(*point)
    assert not (0 <= gx < 2.0 and 0 <= gy < 2.0), "the contact point is the part outside the grid"
    assert grid.contact(Pose(1.0, 1.9, 0.0), FP) is not None  # left side out
    assert grid.contact(Pose(-5.0, -5.0, 0.0), FP) is not None  # entirely outside


def test_contact_on_rotated_grid():
    grid = GridMap(np.zeros((40, 40), dtype=bool), RES, Pose(5.0, 5.0, math.pi / 2))  # covers x in [3, 5], y in [5, 7]
    assert grid.contact(Pose(4.0, 6.0, 0.3), FP) is None
    assert grid.contact(Pose(4.0, 6.0, 0.0), Footprint(-0.1, 1.2, 0.1)) is not None  # pokes out past x = 5


# -------------------------------------------------------------------- World


def test_obstacle_ids_increase_and_array_follows():
    world = World(ROOM)
    assert world.obstacles.shape == (0, 3)
    ids = [world.add_obstacle(1.0, 1.0, 0.1), world.add_obstacle(2.0, 1.0, 0.2), world.add_obstacle(3.0, 2.0, 0.3)]
    assert ids == [0, 1, 2]
    np.testing.assert_array_equal(world.obstacles, [[1, 1, 0.1], [2, 1, 0.2], [3, 2, 0.3]])
    world.remove_obstacle(1)
    np.testing.assert_array_equal(world.obstacles, [[1, 1, 0.1], [3, 2, 0.3]])
    assert world.obstacle_items() == [(0, 1.0, 1.0, 0.1), (2, 3.0, 2.0, 0.3)]
    assert world.add_obstacle(0.5, 0.5, 0.05) == 3  # ids are never reused
    assert world.obstacles.shape == (3, 3)
    for i in (0, 2, 3):
        world.remove_obstacle(i)
    assert world.obstacles.shape == (0, 3)


def test_remove_unknown_obstacle_raises_key_error():
    world = World(ROOM, [(1.0, 1.0, 0.1)])
    with pytest.raises(KeyError, match="7"):
        world.remove_obstacle(7)
    world.remove_obstacle(0)
    with pytest.raises(KeyError):
        world.remove_obstacle(0)


def test_constructor_obstacles_get_ids_in_order():
    world = World(ROOM, [(1.0, 1.0, 0.1), (2.0, 2.0, 0.2)])
    assert [i for i, *_ in world.obstacle_items()] == [0, 1]
    assert world.add_obstacle(3.0, 1.0, 0.1) == 2


@pytest.mark.parametrize("x, y, r", [(1.0, 1.0, 0.0), (1.0, 1.0, -0.1), (math.nan, 1.0, 0.1),
                                     (1.0, math.inf, 0.1), (1.0, 1.0, math.inf)])
def test_add_obstacle_rejects_bad_values(x, y, r):
    world = World(ROOM)
    with pytest.raises(ValueError):
        world.add_obstacle(x, y, r)
    assert world.obstacles.shape == (0, 3)


def body_to_world(pose: Pose, bx: float, by: float) -> tuple[float, float]:
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return pose.x + c * bx - s * by, pose.y + s * bx + c * by


@pytest.mark.parametrize("pose", [Pose(0.0, 0.0, 0.0), Pose(1.0, 2.0, 0.7), Pose(-3.0, 1.0, -2.5)])
def test_obstacle_clearance_is_the_analytic_gap(pose):
    r = 0.15
    cases = [
        ((FP.front + 0.8 + r, 0.0), 0.8),  # straight ahead of the front bumper
        ((FP.front + 0.05 + r, 0.1), 0.05),  # ahead, off-centre but within the width
        ((0.1, FP.half_width + 0.4 + r), 0.4),  # beside the left side
        ((FP.back - 0.3 - r, -0.1), 0.3),  # behind
        ((FP.front + 0.3, -FP.half_width - 0.4), math.hypot(0.3, 0.4) - r),  # off the front-right corner
        ((0.1, 0.0), -r),  # centre inside the footprint
    ]
    for (bx, by), gap in cases:
        world = World(np.zeros((0, 4)))
        assert world.obstacle_clearance(pose, FP) is None
        world.add_obstacle(*body_to_world(pose, bx, by), r)
        assert world.obstacle_clearance(pose, FP) == pytest.approx(gap, abs=1e-9)
    # several obstacles: the nearest one counts
    world = World(np.zeros((0, 4)))
    world.add_obstacle(*body_to_world(pose, FP.front + 2.0 + r, 0.0), r)
    world.add_obstacle(*body_to_world(pose, 0.0, -FP.half_width - 0.6 - r), r)
    assert world.obstacle_clearance(pose, FP) == pytest.approx(0.6, abs=1e-9)


def test_world_cast_with_and_without_obstacles():
    world = World(ROOM, [(2.0, 1.5, 0.2)])
    origin = (1.0, 1.5)
    angles = np.array([0.0, math.pi])
    np.testing.assert_allclose(world.cast(origin, angles), [0.8, 1.0])
    np.testing.assert_allclose(world.cast(origin, angles, include_obstacles=False), [3.0, 1.0])
    # max_range applies to obstacle hits too
    assert world.cast(origin, np.array([0.0]), 0.5).tolist() == [math.inf]
    np.testing.assert_allclose(world.cast(origin, ANGLES), np.minimum(
        cast_segments(origin, ANGLES, ROOM), cast_circles(origin, ANGLES, world.obstacles)))


def test_world_over_a_grid_combines_walls_and_obstacles(room_grid):
    world = World(room_grid, [(2.0, 1.5, 0.2), (1.0, 2.5, 0.1)])
    assert world.walls.shape == (0, 4)
    origin = (1.0, 1.5)
    ranges = world.cast(origin, ANGLES, 10.0)
    walls_only = room_grid.cast(origin, ANGLES, 10.0)
    circles = cast_circles(origin, ANGLES, world.obstacles)
    np.testing.assert_array_equal(ranges, np.minimum(walls_only, circles))
    np.testing.assert_array_equal(world.cast(origin, ANGLES, 10.0, include_obstacles=False), walls_only)
    by_circle = circles < walls_only
    assert by_circle.sum() > 10 and (~by_circle).sum() > 10
    ahead = world.cast(origin, np.array([0.0, math.pi / 2, math.pi]), 10.0)
    np.testing.assert_allclose(ahead, [0.8, 0.9, 1.0], atol=RES)
    assert ahead[0] == pytest.approx(0.8, abs=1e-12)  # a circle hit is exact, not gridded
    assert ahead[1] == pytest.approx(0.9, abs=1e-12)


def test_world_contact_grid_and_circles(room_grid):
    world = World(room_grid)
    pose = Pose(2.0, 1.5, 0.0)
    assert world.contact(pose, FP) is None
    world.add_obstacle(2.0 + FP.front + 0.1, 1.5, 0.15)  # overlaps the front bumper by 5 cm
    point = world.contact(pose, FP)
    assert point == pytest.approx((2.0 + FP.front, 1.5))
    assert world.contact(Pose(3.8, 1.5, 0.0), FP) is not None  # grid wall


@pytest.mark.parametrize("static", ["segments", "grid"])
def test_world_cast_fan_is_cast_at_the_fans_angles(room_grid, static):
    world = World(ROOM if static == "segments" else room_grid, [(2.0, 1.5, 0.2)])
    fan = BeamFan(ANGLES[::7])
    for yaw in (0.0, 0.9, -2.4):
        for include_obstacles in (True, False):
            np.testing.assert_allclose(world.cast_fan((1.0, 1.5), yaw, fan, 10.0, include_obstacles),
                                       world.cast((1.0, 1.5), fan.at(yaw), 10.0, include_obstacles),
                                       rtol=0, atol=1e-12)
