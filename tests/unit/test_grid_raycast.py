"""The sim's grid ray caster (services/sim/grid_raycast.py) against the exact
cell-by-cell traversal (benchmarks/exact_traversal.py): on random poses of a
small map with diagonal walls, a negative origin and a turned grid, every
beam must stop where the exact traversal stops (no beam through a wall, no
hit that is not there). And the traversal itself against analytic ranges."""
from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks.exact_traversal import compare, exact_ranges
from runtime.scan_geometry import BeamFan
from services.sim.geometry import Pose
from services.sim.grid import GridMap, rasterize
from services.sim.grid_raycast import OCCUPIED, leap_field

RES = 0.05
BEAMS = 1081
FAN = BeamFan(np.linspace(-3 * math.pi / 4, 3 * math.pi / 4, BEAMS))  # the sim's LiDAR: 270 degrees
POSES = 150
RANGE_M = 4.0  # shorter than the map, so some beams end at the range limit
ROUNDING_M = 1e-9  # the two casters differ by float rounding only
# A room at negative coordinates with walls at 45, 30 and 70 degrees, and a gap of about two cells
# between two wall ends, which a beam may get through only where the exact traversal does.
WALLS = np.array([
    [-6.0, -4.0, -1.0, -4.0], [-1.0, -4.0, -1.0, -0.5], [-1.0, -0.5, -6.0, -0.5], [-6.0, -0.5, -6.0, -4.0],
    [-5.5, -3.5, -3.5, -1.5],  # 45 degrees
    [-4.0, -3.8, -2.0, -2.65],  # 30 degrees
    [-1.9, -2.6, -1.5, -1.5],  # 70 degrees, its end 0.11 m from the 30-degree wall's
])


def random_free_poses(grid: GridMap, count: int, rng: np.random.Generator) -> list[Pose]:
    rows, cols = np.nonzero(~grid.occupied)
    pick = rng.integers(0, len(rows), count)
    gx, gy = (cols[pick] + rng.random(count)) * RES, (rows[pick] + rng.random(count)) * RES
    return [Pose(*grid.to_world(x, y), yaw) for x, y, yaw in zip(gx, gy, rng.uniform(-math.pi, math.pi, count))]


@pytest.mark.parametrize("turned", [0.0, 0.6], ids=["axis-aligned", "turned-grid"])
def test_caster_agrees_with_exact_traversal_on_random_poses(turned):
    drawn = rasterize(WALLS, RES)
    grid = GridMap(drawn.occupied, RES, Pose(drawn.origin.x, drawn.origin.y, turned))
    assert grid.origin.x < 0 and grid.origin.y < 0
    total, hits, ends = None, 0, 0
    for pose in random_free_poses(grid, POSES, np.random.default_rng(14)):
        ranges = grid.cast_fan((pose.x, pose.y), pose.yaw, FAN, RANGE_M)
        exact = exact_ranges(grid, (pose.x, pose.y), FAN.at(pose.yaw), RANGE_M)
        found = compare(ranges, exact, RES)
        total = found if total is None else total + found
        both = np.isfinite(exact)
        np.testing.assert_array_equal(np.isfinite(ranges), both)
        np.testing.assert_allclose(ranges[both], exact[both], rtol=0, atol=ROUNDING_M)
        hits, ends = hits + both.sum(), ends + (~both).sum()
    assert total.leaks == 0 and total.early == 0, total
    assert hits > POSES * BEAMS / 2 and ends > POSES  # both outcomes are exercised


def test_cell_boundaries_and_axis_aligned_beams_terminate_and_agree():
    occupied = np.zeros((40, 60), dtype=bool)
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    grid = GridMap(occupied, RES, Pose(-1.5, -1.0, 0.0))
    fan = BeamFan(np.array([0.0, math.pi / 2, math.pi, -math.pi / 2, 1e-17, 1e-13, math.pi / 4, 1e-6]))
    for gx, gy in [(1.0, 0.5), (1.0, 1.0), (1.525, 0.5), (0.6, 1.25)]:  # on cell edges and corners
        origin = grid.to_world(gx, gy)
        for yaw in (0.0, math.pi / 2, -math.pi, 1e-15):
            ranges = grid.cast_fan(origin, yaw, fan, 10.0)
            exact = exact_ranges(grid, origin, fan.at(yaw), 10.0)
            assert compare(ranges, exact, RES).leaks == 0
            np.testing.assert_allclose(ranges, exact, rtol=0, atol=RES)


def test_leap_field_is_the_distance_between_cells():
    occupied = np.zeros((9, 9), dtype=bool)
    occupied[4, 4] = True
    field = leap_field(occupied)
    assert field.shape == (11, 11) and field.dtype == np.float32
    inner = field[1:-1, 1:-1]
    assert inner[4, 4] == OCCUPIED
    assert inner[3, 3] == inner[4, 5] == 0.0  # touching, by a side or a corner
    assert inner[4, 6] == 1.0 and inner[4, 8] == 3.0  # one and three free cells between
    assert inner[7, 8] == pytest.approx(math.hypot(2, 3), rel=1e-6) and inner[7, 8] <= math.hypot(2, 3)
    assert (field[[0, -1], :] == 0).all() and (field[:, [0, -1]] == 0).all()  # the free border


def test_exact_traversal_matches_analytic_ranges():
    grid = rasterize(np.array([[0.0, 0.0, 2.0, 0.0]]), RES)  # one wall along y = 0, drawn in y in [-0.05, 0.05)
    origin = (1.0, 0.5)
    ranges = exact_ranges(grid, origin, np.array([-math.pi / 2, math.pi / 2, -3 * math.pi / 4]), 100.0)
    assert ranges[0] == pytest.approx(0.45, abs=1e-9)  # the wall's top face
    assert ranges[1] == math.inf  # leaves the grid: no return
    assert ranges[2] == pytest.approx(0.45 * math.sqrt(2), abs=1e-9)
    assert exact_ranges(grid, origin, np.array([-math.pi / 2]), 0.3)[0] == math.inf  # beyond max_range
    assert exact_ranges(grid, (1.0, 0.0), np.array([0.0]), 1.0)[0] == 0.0  # starts inside the wall
