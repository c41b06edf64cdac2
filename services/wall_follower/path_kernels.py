"""The pursuit's path sampling and look-ahead search, compiled with numba:
a few hundred points per scan, in one pass, without numpy's per-call cost on
small arrays. `pursuit.Pursuit` documents the geometry; these take and give
plain floats and arrays."""
from __future__ import annotations

import math

import numba
import numpy as np

WARM_UP_STEP_M, WARM_UP_LENGTH_M = 0.1, 1.0  # `warm_up`'s path: any will do, these are short


@numba.njit(cache=True, nogil=True)
def sample_path(foot_x, foot_y, dir_x, dir_y, turns, start_x, start_y, centre_x, centre_y, end_x, end_y,
                after_x, after_y, radius, origin_x, origin_y, yaw, step, length, blend):  # pragma: no cover
    """Points every `step` m from the foot point along the line (foot, dir) for `length` m; or,
    if it `turns`: along it to the arc's start (over the last `blend` m ramping sideways onto
    it), round the arc about the centre to its end, then `length` m on along `after`. Given
    in the frame at `origin` turned by `yaw`, as rows (x, y)."""
    if not turns:
        s = np.arange(0.0, length, step)
        px, py = foot_x + s * dir_x, foot_y + s * dir_y
    else:
        to_start_x, to_start_y = start_x - foot_x, start_y - foot_y
        along = to_start_x * dir_x + to_start_y * dir_y
        s = np.arange(0.0, max(along, 0.0), step)
        ramp = np.minimum(np.maximum(1.0 - (along - s) / blend, 0.0), 1.0)
        shift_x, shift_y = to_start_x - along * dir_x, to_start_y - along * dir_y  # the lateral step
        a0 = math.atan2(start_y - centre_y, start_x - centre_x)
        a1 = math.atan2(end_y - centre_y, end_x - centre_x)
        sweep = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
        count = max(2, int(abs(sweep) * radius / step))
        arc = a0 + np.linspace(0, sweep, count)
        rest = np.arange(0.0, length, step)
        px = np.concatenate((foot_x + s * dir_x + ramp * shift_x, centre_x + radius * np.cos(arc),
                             end_x + rest * after_x))
        py = np.concatenate((foot_y + s * dir_y + ramp * shift_y, centre_y + radius * np.sin(arc),
                             end_y + rest * after_y))
    c, s_ = math.cos(-yaw), math.sin(-yaw)
    out = np.empty((px.shape[0], 2))
    for i in range(px.shape[0]):
        rx, ry = px[i] - origin_x, py[i] - origin_y
        out[i, 0], out[i, 1] = c * rx - s_ * ry, s_ * rx + c * ry
    return out


@numba.njit(cache=True, nogil=True)
def lookahead_index(path, lookahead):  # pragma: no cover - compiled
    """The first point of the path ahead of the car (x > 0) at least `lookahead` from it; else the last."""
    for i in range(path.shape[0]):
        if path[i, 0] > 0.0 and math.hypot(path[i, 0], path[i, 1]) >= lookahead:
            return i
    return path.shape[0] - 1


def warm_up() -> None:
    """Run both kernels once on a made-up quarter turn: numba loads them from its cache or, on a
    fresh install, compiles them now, before the node listens, not on the first scan."""
    path = sample_path(0.0, 0.0, 1.0, 0.0, True, 1.0, 0.0, 1.0, 1.0, 2.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0,
                       WARM_UP_STEP_M, WARM_UP_LENGTH_M, WARM_UP_STEP_M)
    lookahead_index(path, WARM_UP_STEP_M)
