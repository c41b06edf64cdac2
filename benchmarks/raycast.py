"""LiDAR ray-casting throughput on a real building's map, against the exact
cell traversal in the same run.

    python -m benchmarks.raycast [--scans N] [--map SPEC] [--resolution M]

Casts full scans of lidar.yaml's LiDAR (the Hokuyo UST-10LX: 1081 beams, 10 m
range) on `maps/levine.yaml` (UPenn Levine Hall, a SLAM map at 5 cm) from
random poses inside the building: cells the map surveyed free (its white, not
the background grey its free_thresh also counts free), at least 0.3 m from a
wall, any heading. On one core, single-threaded, two casters:
  - the sim's (services/sim/grid_raycast.py: leaps on a distance field),
  - the exact traversal (benchmarks/exact_traversal.py: every cell, no leaps),
then counts the beams where the sim's caster goes through a wall: a range
more than a cell past the exact one, or no hit where there is one. Prints
scans/s of each, their ratio, the leaks and the ratio to f1tenth_gym.

`--map builtin:building` casts on the built-in 35 m x 32 m floor plan,
rasterized at --resolution.
"""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Callable

import numpy as np
from scipy.ndimage import distance_transform_edt

from benchmarks import cli
from benchmarks.exact_traversal import LEAK_TOLERANCE_CELLS, compare, exact_ranges
from runtime.params import LidarParams, load
from runtime.scan_geometry import BeamFan
from services.sim.geometry import Pose
from services.sim.grid import GridMap, rasterize
from services.sim.maps import builtin_name, load_map, load_map_file

# Issue 14's measurement: f1tenth_gym's ScanSimulator2D beside our caster of then in one process, on a real
# building map, 1081 beams, 10 m range, 2000 random free poses, one core (ours: 7,723 scans/s, no beam
# through a wall). f1tenth_gym cannot be installed here, so its figures are the reference.
F1TENTH_GYM_SCANS_PER_S = 7_981
F1TENTH_GYM_LEAKS_PER_SCAN = 17.3  # its beams through walls, against the same exact traversal
DEFAULT_MAP = Path(__file__).resolve().parents[1] / "maps" / "levine.yaml"
MIN_CLEARANCE_M = 0.3  # sample poses at least this far from any wall: the car's half width and more
# Occupancy probability below which a pixel was surveyed free: levine.png's corridors are 255 (p = 0),
# its background 216 (p = 0.15, under the file's free_thresh 0.196, so free to the sim, but never seen).
SURVEYED_FREE_THRESH = 0.05
REPEATS = 5  # best of five: the machine is shared
SEED = 0


def building_grid(spec: str, resolution: float) -> tuple[GridMap, np.ndarray]:
    """The grid to cast on, and the cells poses are drawn from (surveyed free, clear of walls)."""
    if builtin_name(spec) is not None:
        grid = rasterize(load_map(spec).static.walls, resolution, margin=0.0)  # no margin: no outside
        surveyed = ~grid.occupied
    else:
        grid = load_map_file(spec)
        surveyed = ~load_map_file(spec, free_thresh=SURVEYED_FREE_THRESH).occupied
    clear = distance_transform_edt(~grid.occupied) * grid.resolution >= MIN_CLEARANCE_M
    return grid, surveyed & clear


def random_poses(grid: GridMap, cells: np.ndarray, count: int, rng: np.random.Generator) -> list[Pose]:
    rows, cols = np.nonzero(cells)
    if not len(rows):
        raise SystemExit("no free cell clear of walls to cast from")
    pick = rng.integers(0, len(rows), count)
    gx, gy = (cols[pick] + rng.random(count)) * grid.resolution, (rows[pick] + rng.random(count)) * grid.resolution
    headings = rng.uniform(-np.pi, np.pi, count)
    return [Pose(*(float(v) for v in grid.to_world(x, y)), yaw) for x, y, yaw in zip(gx, gy, headings)]


def scans_per_s(cast_one: Callable[[Pose], np.ndarray], poses: list[Pose]) -> float:
    cast_one(poses[0])  # compile (or load numba's cache)
    best = 0.0
    for _ in range(REPEATS):
        start = time.perf_counter()
        for pose in poses:
            cast_one(pose)
        best = max(best, len(poses) / (time.perf_counter() - start))
    return best


def pin_to_one_core() -> str:
    """Run on one CPU, so no second core can help (the casters are single-threaded anyway)."""
    if not hasattr(os, "sched_setaffinity"):
        return "one thread"
    cpu = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})
    return f"one thread pinned to CPU {cpu}"


def main(argv: list[str] | None = None) -> int:
    parser = cli.parser("raycast", __doc__, 2000, "scans per caster and repeat")
    parser.add_argument("--map", default=str(DEFAULT_MAP), help="map YAML or builtin:NAME (default %(default)s)")
    parser.add_argument("--resolution", type=float, default=0.05,
                        help="cell size of a built-in course's grid, m (default %(default)s)")
    args = parser.parse_args(argv)
    core = pin_to_one_core()
    lidar = load(LidarParams)
    fan = BeamFan(lidar.beam_angles)
    grid, cells = building_grid(args.map, args.resolution)
    poses = random_poses(grid, cells, args.scans, np.random.default_rng(SEED))
    rows, cols = grid.occupied.shape
    print(f"map {args.map}: {grid.size_m[0]:.1f} m x {grid.size_m[1]:.1f} m, {cols} x {rows} cells of "
          f"{grid.resolution:g} m; {args.scans} random poses surveyed free, >= {MIN_CLEARANCE_M} m from walls; "
          f"{lidar.beams} beams, range {lidar.range_max:g} m; {core}, best of {REPEATS}")

    def sim_caster(pose: Pose) -> np.ndarray:
        return grid.cast_fan((pose.x, pose.y), pose.yaw, fan, lidar.range_max)

    def exact(pose: Pose) -> np.ndarray:
        return exact_ranges(grid, (pose.x, pose.y), fan.at(pose.yaw), lidar.range_max)

    fast, slow = scans_per_s(sim_caster, poses), scans_per_s(exact, poses)
    for label, rate in [("sim caster (leaps on a distance field)", fast), ("exact traversal (every cell)", slow)]:
        print(f"  {label:<40} {rate:9,.0f} scans/s  {rate * lidar.beams / 1e6:6.2f} M rays/s")
    print(f"sim caster / exact traversal = {fast / slow:.2f}x")
    print(f"sim caster / f1tenth_gym ScanSimulator2D ({F1TENTH_GYM_SCANS_PER_S:,} scans/s, issue 14) = "
          f"{fast / F1TENTH_GYM_SCANS_PER_S:.2f}x")
    found = None
    for pose in poses:
        scan = compare(sim_caster(pose), exact(pose), grid.resolution)
        found = scan if found is None else found + scan
    print(f"beams through walls (range > exact + {LEAK_TOLERANCE_CELLS:g} cell, or a missed hit): {found.leaks} of "
          f"{found.beams:,} ({found.leaks / len(poses):.3f} per scan; f1tenth_gym {F1TENTH_GYM_LEAKS_PER_SCAN:g} in "
          f"issue 14); hits short of the exact one: {found.early}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
