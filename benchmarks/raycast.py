"""LiDAR ray-casting throughput on a building-sized occupancy grid.

    python -m benchmarks.raycast [--scans N] [--resolution 0.05]

Casts full 1081-beam scans (the Hokuyo UST-10LX, 10 m range) from random free
poses in the built-in `building` floor plan (35 m x 32 m) rasterized at 5 cm,
on one core, with three casters in the same process:
  - ray marching on a distance field (what the sim uses for map files),
  - the simple per-beam baseline: fixed half-cell steps,
  - exact segment intersection (what the sim uses for built-in courses).
Prints scans/s and rays/s of each and the ratio to the baseline.
"""
from __future__ import annotations

import math
import time

import numba
import numpy as np

from benchmarks import cli
from runtime.params import LidarParams, load
from services.sim.courses import building
from services.sim.geometry import cast_segments
from services.sim.grid import march, rasterize

MIN_CLEARANCE_M = 0.3  # sample poses at least this far from any wall
MIN_STEP_CELLS = 0.5  # step of the fixed-step baseline, in cells


@numba.njit(cache=True, nogil=True)
def march_fixed_step(occupied, resolution, ox, oy, angles, max_range, out):  # pragma: no cover - compiled
    """The simple per-beam baseline: fixed half-cell steps, no distance field."""
    rows, cols = occupied.shape
    step = resolution * MIN_STEP_CELLS
    for k in range(angles.shape[0]):
        dx, dy = math.cos(angles[k]), math.sin(angles[k])
        t = 0.0
        out[k] = math.inf
        while t <= max_range:
            j, i = int(math.floor((ox + t * dx) / resolution)), int(math.floor((oy + t * dy) / resolution))
            if i < 0 or i >= rows or j < 0 or j >= cols:
                break
            if occupied[i, j]:
                out[k] = t
                break
            t += step


def poses(grid, count: int, rng: np.random.Generator) -> np.ndarray:
    free = np.argwhere(grid.field > MIN_CLEARANCE_M)
    cells = free[rng.integers(0, len(free), count)]
    x = (cells[:, 1] + 0.5) * grid.resolution
    y = (cells[:, 0] + 0.5) * grid.resolution
    return np.column_stack([x, y, rng.uniform(-np.pi, np.pi, count)])


def rate(label: str, cast_one, samples: np.ndarray, beams: int) -> float:
    cast_one(samples[0])  # compile / warm up
    best = 0.0
    for _ in range(3):  # best of three: the machine is shared
        start = time.perf_counter()
        for pose in samples:
            cast_one(pose)
        best = max(best, len(samples) / (time.perf_counter() - start))
    print(f"  {label:<38} {best:10,.0f} scans/s  {best * beams / 1e6:7.2f} M rays/s")
    return best


def main(argv: list[str] | None = None) -> int:
    parser = cli.parser("raycast", __doc__, 2000, "scans per caster and repeat")
    parser.add_argument("--resolution", type=float, default=0.05, help="grid cell size, m (default %(default)s)")
    args = parser.parse_args(argv)
    lidar = load(LidarParams)
    course = building()
    grid = rasterize(course.walls, args.resolution, margin=0.0)
    rows, cols = grid.occupied.shape
    samples = poses(grid, args.scans, np.random.default_rng(0))
    beams = lidar.beam_angles
    out = np.empty(lidar.beams)
    print(f"map {grid.size_m[0]:.1f} m x {grid.size_m[1]:.1f} m, {cols} x {rows} cells of {args.resolution} m; "
          f"{lidar.beams} beams, range {lidar.range_max} m; {args.scans} random poses; one core")

    def marching(p):
        march(grid.occupied, grid.field, grid.resolution, p[0], p[1], p[2] + beams, lidar.range_max, out)

    def fixed(p):
        march_fixed_step(grid.occupied, grid.resolution, p[0], p[1], p[2] + beams, lidar.range_max, out)

    def segments(p):
        cast_segments((p[0], p[1]), p[2] + beams, course.walls)  # the grid is not shifted: margin 0

    rm = rate("ray marching on distance field", marching, samples, lidar.beams)
    base = rate("baseline: fixed half-cell steps", fixed, samples, lidar.beams)
    seg = rate("exact segments (numpy)", segments, samples[: max(1, args.scans // 10)], lidar.beams)
    print(f"ray marching / baseline = {rm / base:.1f}x; exact segments / baseline = {seg / base:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
