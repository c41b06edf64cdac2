"""The ground truth for grid ray casting: an exact cell-by-cell traversal
(Amanatides and Woo, "A Fast Voxel Traversal Algorithm", Eurographics 1987)
from the start, every cell the ray passes through checked, no leaps. Written
apart from the sim's caster (services/sim/grid_raycast.py) so that it checks
it rather than shares its mistakes; the benchmark and the unit tests compare
the two."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from services.sim.grid import GridMap

LEAK_TOLERANCE_CELLS = 1.0  # a beam leaks if it reaches more than one cell past the exact hit


@numba.njit(cache=True, nogil=True)
def traverse(occupied, resolution, gx, gy, angles, max_range, out):  # pragma: no cover - compiled
    """Range in metres from (gx, gy) (grid frame, metres) along each grid-frame
    angle to the first occupied cell the ray enters; inf past max_range, on
    leaving the grid, or from outside it."""
    rows, cols = occupied.shape
    for k in range(angles.shape[0]):
        out[k] = math.inf
        dx, dy = math.cos(angles[k]), math.sin(angles[k])
        px, py = gx / resolution, gy / resolution
        j, i = int(math.floor(px)), int(math.floor(py))
        if i < 0 or j < 0 or i >= rows or j >= cols:
            continue
        if occupied[i, j]:
            out[k] = 0.0
            continue
        step_j = 1 if dx > 0 else -1
        step_i = 1 if dy > 0 else -1
        # range (in cells) to cross one whole cell along each axis, and to the first crossing
        cross_j = 1.0 / abs(dx) if dx != 0.0 else math.inf
        cross_i = 1.0 / abs(dy) if dy != 0.0 else math.inf
        next_j = ((j + 1 - px) if dx > 0 else (px - j)) * cross_j if dx != 0.0 else math.inf
        next_i = ((i + 1 - py) if dy > 0 else (py - i)) * cross_i if dy != 0.0 else math.inf
        limit = max_range / resolution
        while True:
            if next_j < next_i:
                t, j, next_j = next_j, j + step_j, next_j + cross_j
            else:
                t, i, next_i = next_i, i + step_i, next_i + cross_i
            if t > limit or i < 0 or j < 0 or i >= rows or j >= cols:
                break
            if occupied[i, j]:
                out[k] = t * resolution
                break


def exact_ranges(grid: GridMap, origin: tuple[float, float], angles: np.ndarray, max_range: float) -> np.ndarray:
    """`GridMap.cast`'s ranges, by the exact traversal."""
    gx, gy = grid.to_grid(origin[0], origin[1])
    out = np.empty(len(angles))
    traverse(grid.occupied, grid.resolution, float(gx), float(gy),
             np.ascontiguousarray(angles - grid.origin.yaw, dtype=np.float64), float(max_range), out)
    return out


@dataclass(frozen=True)
class Disagreement:
    """How a caster's ranges differ from the exact ones, beam by beam."""
    beams: int
    leaks: int  # past the exact hit by more than the tolerance, or no hit where there is one
    early: int  # a hit more than the tolerance before the exact one, or where there is none

    def __add__(self, other: Disagreement) -> Disagreement:
        return Disagreement(self.beams + other.beams, self.leaks + other.leaks, self.early + other.early)


def compare(ranges: np.ndarray, exact: np.ndarray, resolution: float) -> Disagreement:
    tolerance = LEAK_TOLERANCE_CELLS * resolution
    leaks = ~(ranges <= exact + tolerance)  # inf <= inf holds; inf against a finite exact range leaks
    early = ~(exact <= ranges + tolerance)
    return Disagreement(len(ranges), int(leaks.sum()), int(early.sum()))
