"""LiDAR ray casting on an occupancy grid, as exact as walking every cell the ray passes through
(Amanatides-Woo) but leaping over free space on a distance field, compiled. How: docs/services/sim.md."""
from __future__ import annotations

import math

import numba
import numpy as np
from numba import uint64
from scipy.ndimage import binary_dilation, distance_transform_edt

OCCUPIED = -1.0  # leap-field value of an occupied cell
NO_WALL_LEAP_CELLS = 1e9  # leap-field value everywhere on a grid without an occupied cell: past any range
# A direction component smaller than this is this small (with its sign), so its inverse stays finite: 1e12
# cells to cross one cell, beyond any grid.
MIN_DIRECTION = 1e-12
# A point this close to a cell boundary (in cells) counts as in the cell ahead along the ray: a step that
# lands on a boundary moves on from the next cell. Far above float64 rounding of cell coordinates (about
# 1e-13 for grids of thousands of cells), far below any distance that matters (a cell is 5 cm).
BOUNDARY_NUDGE_CELLS = 1e-9
BEAM_FIELDS = 6  # per-beam state: direction (x, y), its inverse (x, y), range where it ends, range reached


def leap_field(occupied: np.ndarray) -> np.ndarray:
    """float32 (rows + 2, cols + 2): for a free cell, the distance in cells
    from any point of it to any point of an occupied cell (rounded down); for
    an occupied cell OCCUPIED; a free border of one cell all round.

    The distance between cells offset by (di, dj) is
    hypot(max(|di| - 1, 0), max(|dj| - 1, 0)): the distance between cell
    centres once the occupied cells are grown by one cell each way (a 3 x 3
    dilation), which one Euclidean distance transform gives."""
    grown = binary_dilation(occupied, structure=np.ones((3, 3), dtype=bool))
    distance = distance_transform_edt(~grown) if grown.any() else np.full(occupied.shape, NO_WALL_LEAP_CELLS)
    padded = np.zeros((occupied.shape[0] + 2, occupied.shape[1] + 2))
    padded[1:-1, 1:-1] = np.where(occupied, OCCUPIED, distance)
    field = padded.astype(np.float32)
    rounded_up = field.astype(np.float64) > padded  # a leap must never exceed the true distance
    field[rounded_up] = np.nextafter(field[rounded_up], np.float32(0.0))
    return field


@numba.njit(cache=True, nogil=True)
def cast_fan(field, resolution, gx, gy, cos_yaw, sin_yaw, beam_cos, beam_sin, max_cells, out):  # pragma: no cover
    """Range in metres of each beam from (gx, gy) (in cells, unpadded grid)
    along the direction of beam k turned by yaw (given as its cos and sin),
    into `out`; inf for no hit within max_cells, or from outside the grid.

    Indices are unsigned (numba then skips its negative-index wraparound, a
    fifth of the time): a ray is stepped only while inside the grid, where
    its padded coordinates are above 1 - BOUNDARY_NUDGE_CELLS, so positive."""
    n = beam_cos.shape[0]
    rows, cols = field.shape[0] - 2, field.shape[1] - 2
    for k in range(n):
        out[k] = math.inf
    if not (0.0 <= gx < cols and 0.0 <= gy < rows):
        return  # outside the grid there are no returns
    ox, oy = gx + 1.0, gy + 1.0  # in the padded field
    cells = field.ravel()
    stride = uint64(field.shape[1])
    state = np.empty((BEAM_FIELDS, n))
    dir_x, dir_y, inv_x, inv_y, end, reach = state[0], state[1], state[2], state[3], state[4], state[5]
    active = np.empty(n, np.uint64)
    for k in range(n):
        dx = cos_yaw * beam_cos[k] - sin_yaw * beam_sin[k]
        dy = sin_yaw * beam_cos[k] + cos_yaw * beam_sin[k]
        ix = 1.0 / dx if abs(dx) >= MIN_DIRECTION else math.copysign(1.0 / MIN_DIRECTION, dx)
        iy = 1.0 / dy if abs(dy) >= MIN_DIRECTION else math.copysign(1.0 / MIN_DIRECTION, dy)
        dir_x[k], dir_y[k], inv_x[k], inv_y[k] = dx, dy, ix, iy
        leave_x = ((cols + 1.0 if ix > 0.0 else 1.0) - ox) * ix  # where the ray leaves the grid
        leave_y = ((rows + 1.0 if iy > 0.0 else 1.0) - oy) * iy
        end[k] = min(max_cells, leave_x, leave_y)
        reach[k] = 0.0
        active[k] = k
    remaining = uint64(n)
    while remaining > 0:
        kept = uint64(0)
        a = uint64(0)
        while a < remaining:
            k = active[a]
            a += uint64(1)
            t, ix, iy = reach[k], inv_x[k], inv_y[k]
            px, py = ox + t * dir_x[k], oy + t * dir_y[k]
            j = uint64(px + math.copysign(BOUNDARY_NUDGE_CELLS, ix))  # the cell ahead (truncation is floor)
            i = uint64(py + math.copysign(BOUNDARY_NUDGE_CELLS, iy))
            leap = cells[i * stride + j]
            if leap < 0.0:
                out[k] = t * resolution
                continue
            # range to where the ray leaves cell (i, j): to its far side along x and along y
            to_exit = min((j - px) * ix + max(ix, 0.0), (i - py) * iy + max(iy, 0.0))
            t += max(leap, to_exit)
            if t <= end[k]:
                reach[k] = t
                active[kept] = k
                kept += uint64(1)
        remaining = kept
