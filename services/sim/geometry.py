"""Exact 2-D geometry: line-segment walls and circular obstacles, vectorised
ray casting and footprint collision. No grid, so distances are exact."""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from runtime.frames import from_frame, to_frame

PARALLEL_EPS = 1e-12  # |cross| below this: ray and segment are parallel, no hit


@dataclass(frozen=True)
class Pose:
    """A pose in the world frame: x, y (m) and yaw (rad, counter-clockwise from x)."""

    x: float
    y: float
    yaw: float


def cast_segments(origin: tuple[float, float], angles: np.ndarray, walls: np.ndarray) -> np.ndarray:
    """Distance along each ray from `origin` to the first wall; inf if none."""
    if len(walls) == 0:
        return np.full(angles.shape, np.inf)
    # The directions by numpy, as before the kernel: its cos/sin may differ from libm's in the last bit.
    return _cast_segments(float(origin[0]), float(origin[1]), np.cos(angles), np.sin(angles),
                          np.ascontiguousarray(walls, dtype=np.float64))


@numba.njit(cache=True, nogil=True)
def _cast_segments(px: float, py: float, dxs: np.ndarray, dys: np.ndarray, walls: np.ndarray) -> np.ndarray:
    """Every ray against every wall, the arithmetic of the vectorised form per pair (so the same
    floats), without its (beams x walls) temporaries: 6x faster on a course's 1081 beams."""
    out = np.empty(dxs.shape[0])
    for i in range(dxs.shape[0]):
        dx, dy = dxs[i], dys[i]
        best = np.inf
        for j in range(walls.shape[0]):
            ax, ay = walls[j, 0] - px, walls[j, 1] - py
            ex, ey = walls[j, 2] - walls[j, 0], walls[j, 3] - walls[j, 1]
            denom = dx * ey - dy * ex  # cross(d, e)
            if abs(denom) < PARALLEL_EPS:
                continue
            t = (ax * ey - ay * ex) / denom  # cross(a - p, e) / cross(d, e)
            u = (ax * dy - ay * dx) / denom  # cross(a - p, d) / cross(d, e)
            if t >= 0.0 and u >= 0.0 and u <= 1.0 and t < best:
                best = t
        out[i] = best
    return out


def cast_circles(origin: tuple[float, float], angles: np.ndarray, circles: np.ndarray) -> np.ndarray:
    """Distance along each ray to the first circle surface; inf if none."""
    if len(circles) == 0:
        return np.full(angles.shape, np.inf)
    dx, dy = np.cos(angles)[:, None], np.sin(angles)[:, None]
    cx, cy, r = circles[:, 0] - origin[0], circles[:, 1] - origin[1], circles[:, 2]
    along = cx * dx + cy * dy
    disc = along**2 - (cx**2 + cy**2 - r**2)
    t = along - np.sqrt(np.maximum(disc, 0.0))
    hit = (disc >= 0.0) & (t >= 0.0)
    return np.where(hit, t, np.inf).min(axis=1)


@dataclass(frozen=True)
class Footprint:
    """The car's rectangle in its own frame (rear axle at the origin, x forward)."""

    back: float  # x of the rear bumper (negative)
    front: float  # x of the front bumper
    half_width: float


def _to_body(pose: Pose, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return to_frame(xs, ys, pose.x, pose.y, pose.yaw)


def _to_world(pose: Pose, bx: float, by: float) -> tuple[float, float]:
    return from_frame(bx, by, pose.x, pose.y, pose.yaw)


def segments_contact(walls: np.ndarray, pose: Pose, fp: Footprint) -> tuple[float, float] | None:
    """A world point where the footprint touches a wall segment, or None."""
    if len(walls) == 0:
        return None
    x0, y0 = _to_body(pose, walls[:, 0], walls[:, 1])
    x1, y1 = _to_body(pose, walls[:, 2], walls[:, 3])
    for i in np.flatnonzero(_segments_touch_box(x0, y0, x1, y1, fp)):
        lo, hi = _clip(x0[i], y0[i], x1[i], y1[i], fp)
        u = (lo + hi) / 2
        return _to_world(pose, x0[i] + u * (x1[i] - x0[i]), y0[i] + u * (y1[i] - y0[i]))
    return None


def circles_contact(circles: np.ndarray, pose: Pose, fp: Footprint) -> tuple[float, float] | None:
    """A world point where the footprint touches a circle, or None."""
    if len(circles) == 0:
        return None
    cx, cy = _to_body(pose, circles[:, 0], circles[:, 1])
    nx, ny = np.clip(cx, fp.back, fp.front), np.clip(cy, -fp.half_width, fp.half_width)
    inside = (cx - nx) ** 2 + (cy - ny) ** 2 <= circles[:, 2] ** 2
    for i in np.flatnonzero(inside):
        return _to_world(pose, float(nx[i]), float(ny[i]))
    return None


def circles_clearance(circles: np.ndarray, pose: Pose, fp: Footprint) -> float | None:
    """Smallest gap between the footprint and any circle's surface (<= 0 when touching), or None."""
    if len(circles) == 0:
        return None
    cx, cy = _to_body(pose, circles[:, 0], circles[:, 1])
    nx, ny = np.clip(cx, fp.back, fp.front), np.clip(cy, -fp.half_width, fp.half_width)
    return float((np.hypot(cx - nx, cy - ny) - circles[:, 2]).min())


def _segments_touch_box(x0, y0, x1, y1, fp: Footprint) -> np.ndarray:
    # Quick reject by bounding boxes, then exact Liang-Barsky clipping.
    near = ~((np.maximum(x0, x1) < fp.back) | (np.minimum(x0, x1) > fp.front)
             | (np.maximum(y0, y1) < -fp.half_width) | (np.minimum(y0, y1) > fp.half_width))
    out = np.zeros(len(x0), dtype=bool)
    for i in np.flatnonzero(near):
        lo, hi = _clip(x0[i], y0[i], x1[i], y1[i], fp)
        out[i] = lo <= hi
    return out


def _clip(x0: float, y0: float, x1: float, y1: float, fp: Footprint) -> tuple[float, float]:
    """Liang-Barsky: the parameter interval of the segment inside the box (lo > hi: none)."""
    lo, hi = 0.0, 1.0
    dx, dy = x1 - x0, y1 - y0
    for p, q in ((-dx, x0 - fp.back), (dx, fp.front - x0), (-dy, y0 + fp.half_width), (dy, fp.half_width - y0)):
        if p == 0.0:
            if q < 0.0:
                return 1.0, 0.0
        else:
            r = q / p
            if p < 0.0:
                lo = max(lo, r)
            else:
                hi = min(hi, r)
    return lo, hi
