"""Occupancy-grid maps: ray casting by ray marching on a distance field
(range_libc's "RM" method), compiled with numba, and footprint collision.

Cell (row i, column j) covers [j*res, (j+1)*res) x [i*res, (i+1)*res) in the
grid frame, whose origin and yaw in the world are the map's `origin` (the ROS
map_server convention: row 0 is the *bottom* of the map here, the image is
flipped on load). Outside the grid there are no returns, and the car may not
drive there (it counts as an obstacle for collisions).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.ndimage import distance_transform_edt

from runtime.frames import from_frame, to_frame
from services.sim.geometry import Footprint, Pose

FOOTPRINT_SAMPLE_CELLS = 0.5  # spacing of the footprint's test points, in cells
# > sqrt(2): a rasterized wall is 4-connected (side-adjacent cells), never joined only at corners
RASTER_THICKNESS_CELLS = 1.42


@dataclass
class GridMap:
    occupied: np.ndarray  # bool (rows, cols), row 0 at the bottom
    resolution: float  # m per cell
    origin: Pose  # world pose of the grid frame (the lower-left corner of cell 0, 0)

    def __post_init__(self) -> None:
        self.occupied = np.ascontiguousarray(self.occupied, dtype=bool)
        if self.occupied.ndim != 2 or self.occupied.size == 0:
            raise ValueError("an occupancy grid must be a non-empty 2-D array")
        if not self.resolution > 0:
            raise ValueError(f"map resolution must be positive, got {self.resolution}")
        # Free distance in metres, made conservative by one cell: a leap from
        # anywhere in a cell cannot reach an occupied cell.
        edt = distance_transform_edt(~self.occupied) if self.occupied.any() else np.full(self.occupied.shape, 1e9)
        self.field = np.ascontiguousarray(np.maximum(edt - 1.0, 0.0) * self.resolution, dtype=np.float64)

    @property
    def size_m(self) -> tuple[float, float]:
        rows, cols = self.occupied.shape
        return cols * self.resolution, rows * self.resolution

    def to_grid(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        return to_frame(np.asarray(x), np.asarray(y), self.origin.x, self.origin.y, self.origin.yaw)

    def to_world(self, gx: float, gy: float) -> tuple[float, float]:
        return from_frame(gx, gy, self.origin.x, self.origin.y, self.origin.yaw)

    def cast(self, origin: tuple[float, float], angles: np.ndarray, max_range: float) -> np.ndarray:
        gx, gy = self.to_grid(origin[0], origin[1])
        out = np.empty(len(angles))
        march(self.occupied, self.field, self.resolution, float(gx), float(gy),
              np.ascontiguousarray(angles - self.origin.yaw, dtype=np.float64), float(max_range), out)
        return out

    def contact(self, pose: Pose, fp: Footprint) -> tuple[float, float] | None:
        step = self.resolution * FOOTPRINT_SAMPLE_CELLS
        along = max(2, int(math.ceil((fp.front - fp.back) / step)) + 1)
        across = max(2, int(math.ceil(2 * fp.half_width / step)) + 1)
        bx, by = np.meshgrid(np.linspace(fp.back, fp.front, along), np.linspace(-fp.half_width, fp.half_width, across))
        wx, wy = from_frame(bx, by, pose.x, pose.y, pose.yaw)
        gx, gy = self.to_grid(wx.ravel(), wy.ravel())
        cols, rows = np.floor(gx / self.resolution).astype(int), np.floor(gy / self.resolution).astype(int)
        n_rows, n_cols = self.occupied.shape
        outside = (rows < 0) | (rows >= n_rows) | (cols < 0) | (cols >= n_cols)
        hit = outside.copy()
        inside = ~outside
        hit[inside] = self.occupied[rows[inside], cols[inside]]
        if not hit.any():
            return None
        k = int(np.flatnonzero(hit)[0])
        return float(wx.ravel()[k]), float(wy.ravel()[k])


@numba.njit(cache=True, nogil=True, fastmath=True)
def march(occupied, field, resolution, ox, oy, angles, max_range, out):  # pragma: no cover - compiled
    """Ray marching in the grid frame: leap by the free distance while far
    from walls; within a cell of one, walk cell by cell (Amanatides-Woo), so
    no occupied cell is ever stepped over, not even where a diagonal wall's
    cells touch only at their corners. Stops on entering an occupied cell
    (hit), leaving the grid or passing max_range (no return: inf)."""
    rows, cols = occupied.shape
    inv = 1.0 / resolution
    for k in range(angles.shape[0]):
        dx, dy = math.cos(angles[k]), math.sin(angles[k])
        out[k] = math.inf
        t = 0.0
        while t <= max_range:
            px, py = (ox + t * dx) * inv, (oy + t * dy) * inv
            if px < 0.0 or py < 0.0:
                break
            j, i = int(px), int(py)  # truncation is floor for non-negative values
            if i >= rows or j >= cols:
                break
            if occupied[i, j]:
                out[k] = t
                break
            d = field[i, j]
            if d >= resolution:
                t += d
                continue
            # Near a wall: advance to the next cell boundary the ray crosses.
            tx = ((j + 1 - px) if dx > 0 else (px - j)) * resolution / abs(dx) if dx != 0.0 else math.inf
            ty = ((i + 1 - py) if dy > 0 else (py - i)) * resolution / abs(dy) if dy != 0.0 else math.inf
            t += min(tx, ty) + 1e-9


def rasterize(walls: np.ndarray, resolution: float, margin: float = 1.0, thickness: float | None = None) -> GridMap:
    """Draw wall segments into a grid (cells whose centre lies within
    `thickness`/2 of a segment), `margin` metres around them. The default
    thickness, 1.42 cells, joins the cells of any wall side to side, never only
    at a corner, so a closed room stays closed."""
    walls = np.asarray(walls, dtype=float).reshape(-1, 4)
    half = (thickness if thickness is not None else RASTER_THICKNESS_CELLS * resolution) / 2
    x_lo, y_lo = walls[:, [0, 2]].min() - margin, walls[:, [1, 3]].min() - margin
    x_hi, y_hi = walls[:, [0, 2]].max() + margin, walls[:, [1, 3]].max() + margin
    cols, rows = int(math.ceil((x_hi - x_lo) / resolution)), int(math.ceil((y_hi - y_lo) / resolution))
    cx = x_lo + (np.arange(cols) + 0.5) * resolution
    cy = y_lo + (np.arange(rows) + 0.5) * resolution
    occupied = np.zeros((rows, cols), dtype=bool)
    for x0, y0, x1, y1 in walls:
        # only the cells in the segment's bounding box (plus the half thickness) can be on it
        j0 = np.searchsorted(cx, min(x0, x1) - half - resolution)
        j1 = np.searchsorted(cx, max(x0, x1) + half + resolution)
        i0 = np.searchsorted(cy, min(y0, y1) - half - resolution)
        i1 = np.searchsorted(cy, max(y0, y1) + half + resolution)
        px, py = np.meshgrid(cx[j0:j1], cy[i0:i1])
        ex, ey = x1 - x0, y1 - y0
        length2 = ex * ex + ey * ey
        u = np.clip(((px - x0) * ex + (py - y0) * ey) / length2, 0.0, 1.0) if length2 > 0 else 0.0
        dist2 = (px - (x0 + u * ex)) ** 2 + (py - (y0 + u * ey)) ** 2
        occupied[i0:i1, j0:j1] |= dist2 <= half * half
    return GridMap(occupied, resolution, Pose(x_lo, y_lo, 0.0))
