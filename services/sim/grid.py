"""Occupancy-grid maps: ray casting (grid_raycast: exact to the cell,
leaping over free space) and footprint collision.

Cell (row i, column j) covers [j*res, (j+1)*res) x [i*res, (i+1)*res) in the
grid frame, whose origin and yaw in the world are the map's `origin` (the ROS
map_server convention: row 0 is the *bottom* of the map here, the image is
flipped on load). Outside the grid there are no returns, and the car may not
drive there (it counts as an obstacle for collisions).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime.frames import from_frame, to_frame
from runtime.scan_geometry import BeamFan
from services.sim.geometry import Footprint, Pose
from services.sim.grid_raycast import cast_fan, leap_field

FOOTPRINT_SAMPLE_CELLS = 0.5  # spacing of the footprint's test points, in cells
# > sqrt(2): a rasterized wall is 4-connected (side-adjacent cells), never joined only at corners
RASTER_THICKNESS_CELLS = 1.42


@dataclass
class GridMap:
    """An occupancy grid as the sim's static map: bool cells, row 0 at the bottom, `resolution` m a cell, its frame at
    `origin` in the world; it casts rays and checks footprints."""

    occupied: np.ndarray  # bool (rows, cols), row 0 at the bottom
    resolution: float  # m per cell
    origin: Pose  # world pose of the grid frame (the lower-left corner of cell 0, 0)

    def __post_init__(self) -> None:
        self.occupied = np.ascontiguousarray(self.occupied, dtype=bool)
        if self.occupied.ndim != 2 or self.occupied.size == 0:
            raise ValueError("an occupancy grid must be a non-empty 2-D array")
        if not self.resolution > 0:
            raise ValueError(f"map resolution must be positive, got {self.resolution}")
        self.leap_field = leap_field(self.occupied)

    @property
    def size_m(self) -> tuple[float, float]:
        """The grid's width and height, m."""
        rows, cols = self.occupied.shape
        return cols * self.resolution, rows * self.resolution

    def to_grid(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) in the grid's frame, m."""
        return to_frame(np.asarray(x), np.asarray(y), self.origin.x, self.origin.y, self.origin.yaw)

    def to_world(self, gx: float, gy: float) -> tuple[float, float]:
        """The grid frame's (gx, gy) in the world, m."""
        return from_frame(gx, gy, self.origin.x, self.origin.y, self.origin.yaw)

    def cast(self, origin: tuple[float, float], angles: np.ndarray, max_range: float) -> np.ndarray:
        """Range along each world angle from `origin` to the first occupied cell; inf if none."""
        return self.cast_fan(origin, 0.0, BeamFan(angles), max_range)

    def cast_fan(self, origin: tuple[float, float], yaw: float, fan: BeamFan, max_range: float) -> np.ndarray:
        """Range along each beam of `fan` turned by `yaw` (world angles `fan.at(yaw)`)."""
        # scalars, not to_grid's arrays: this runs once a scan
        gx, gy = to_frame(origin[0], origin[1], self.origin.x, self.origin.y, self.origin.yaw)
        turn = yaw - self.origin.yaw
        out = np.empty(len(fan))
        cast_fan(self.leap_field, self.resolution, gx / self.resolution, gy / self.resolution, math.cos(turn),
                 math.sin(turn), fan.cos, fan.sin, max_range / self.resolution, out)
        return out

    def contact(self, pose: Pose, fp: Footprint) -> tuple[float, float] | None:
        """A world point of the footprint at `pose` that is in an occupied cell or off the grid; None if none."""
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
