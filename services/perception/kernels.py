"""Perception's per-beam loops, compiled with numba: one pass over the beams
per fit, no temporary arrays per beam, no Python per beam. The callers
(`wall_fit`, `robust_fit`, `openings`, `estimate`) turn the plain tuples
these return into lines and messages; the maths is documented there.

Beams are given as their angle, range (NaN: no return) and laser-frame point
(x, y), computed once per scan (`Beams`). A window is the beams with
lo <= angle <= hi, a valid range and range <= max_range.
"""
from __future__ import annotations

import math

import numba
import numpy as np

MIN_PAIR_LENGTH_M = 1e-6  # a hypothesis' two points closer than this give no direction
# Beyond this many insertion-sort moves per point a full sort is cheaper. One wall's inliers in beam
# order need far fewer: on benchmarks/control.py's scans 28 moves in all for ~450 points on average,
# 42 at most.
INSERTION_MOVES_PER_POINT = 8
NO_LINE = (False, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0)  # ok, nx, ny, c, inliers, along_min, along_max, rms


@numba.njit(cache=True, nogil=True)
def window_points(angles, ranges, x, y, lo, hi, max_range):  # pragma: no cover - compiled
    """The window's points in beam order, as two arrays."""
    n = angles.shape[0]
    px, py = np.empty(n), np.empty(n)
    count = 0
    for i in range(n):
        r = ranges[i]
        if angles[i] >= lo and angles[i] <= hi and r == r and r <= max_range:
            px[count], py[count] = x[i], y[i]
            count += 1
    return px[:count], py[:count]


@numba.njit(cache=True, nogil=True)
def least_squares_line(px, py):  # pragma: no cover - compiled
    """y = slope x + intercept fitted to the points: (ok, slope, intercept, rms residual)."""
    n = px.shape[0]
    xm, ym = px.mean(), py.mean()
    sxx, sxy = 0.0, 0.0
    for i in range(n):
        dx = px[i] - xm
        sxx += dx * dx
        sxy += dx * (py[i] - ym)
    if sxx <= 0.0:
        return False, 0.0, 0.0, 0.0  # every point at one x: no slope
    slope = sxy / sxx
    intercept = ym - slope * xm
    square = 0.0
    for i in range(n):
        e = py[i] - (slope * px[i] + intercept)
        square += e * e
    return True, slope, intercept, math.sqrt(square / n)


@numba.njit(cache=True, nogil=True)
def total_least_squares(px, py):  # pragma: no cover - compiled
    """The line n.p = c (|n| = 1, c >= 0) nearest the points perpendicularly, with the points'
    extent along (-ny, nx) and the rms residual: the normal is the covariance's minor axis."""
    n = px.shape[0]
    xm, ym = px.mean(), py.mean()
    sxx, syy, sxy = 0.0, 0.0, 0.0
    for i in range(n):
        dx, dy = px[i] - xm, py[i] - ym
        sxx += dx * dx
        syy += dy * dy
        sxy += dx * dy
    major = 0.5 * math.atan2(2.0 * sxy, sxx - syy)  # direction of the points' spread
    nx, ny = -math.sin(major), math.cos(major)
    c = nx * xm + ny * ym
    if c < 0.0:
        nx, ny, c = -nx, -ny, -c
    along_min, along_max, square = math.inf, -math.inf, 0.0
    for i in range(n):
        e = px[i] * nx + py[i] * ny - c
        square += e * e
        a = -ny * px[i] + nx * py[i]
        along_min, along_max = min(along_min, a), max(along_max, a)
    return nx, ny, c, along_min, along_max, math.sqrt(square / n)


@numba.njit(cache=True, nogil=True)
def order_along(along):  # pragma: no cover - compiled
    """Indices sorting `along`. A wall's inliers come in beam order, which is nearly their order
    along the line (forwards or backwards), so an insertion sort from that order does a few
    moves per point; if the moves mount up (walls far apart on one line), a full sort."""
    n = along.shape[0]
    order = np.arange(n)
    if n > 1 and along[n - 1] < along[0]:
        order = order[::-1].copy()
    moves, limit = 0, INSERTION_MOVES_PER_POINT * n
    for k in range(1, n):
        index, value, j = order[k], along[order[k]], k
        while j > 0 and along[order[j - 1]] > value:
            order[j] = order[j - 1]
            j -= 1
        moves += k - j
        order[j] = index
        if moves > limit:
            return np.argsort(along)
    return order


@numba.njit(cache=True, nogil=True)
def largest_run(px, py, nx, ny, gap):  # pragma: no cover - compiled
    """Indices of the biggest stretch of the points with no gap over `gap` along the line of
    normal (nx, ny), in order along it (the first such stretch when two are as long)."""
    along = -ny * px + nx * py
    order = order_along(along)
    best_start, best_length, start = 0, 0, 0
    for k in range(1, order.shape[0] + 1):
        if k == order.shape[0] or along[order[k]] - along[order[k - 1]] > gap:
            if k - start > best_length:
                best_start, best_length = start, k - start
            start = k
    return order[best_start:best_start + best_length]


@numba.njit(cache=True, nogil=True)
def ransac_line(px, py, pair_gap, stride, side_sin_limit, along, inlier_distance, segment_gap,
                min_points):  # pragma: no cover - compiled
    """The best line through the points (in beam order) among those through every stride-th
    pair `pair_gap` beams apart, `along` the heading (|sin| of its angle to the heading at most
    `side_sin_limit`) or across it; scored on every stride-th point, refined by total least
    squares on the largest run of its inliers. NO_LINE if none has `min_points` inliers."""
    n = px.shape[0]
    if n < min_points:
        return NO_LINE
    gap = max(2, min(pair_gap, n // 2))
    sx, sy = np.ascontiguousarray(px[::stride]), np.ascontiguousarray(py[::stride])  # the scoring sample
    best_score, best_nx, best_ny, best_c = -1, 0.0, 0.0, 0.0
    for j in range(0, n - gap, stride):
        dx, dy = px[j + gap] - px[j], py[j + gap] - py[j]
        length = math.hypot(dx, dy)
        if length <= MIN_PAIR_LENGTH_M:
            continue
        nx, ny = -dy / length, dx / length
        if (abs(nx) <= side_sin_limit) != along:
            continue
        c = nx * px[j] + ny * py[j]
        score = 0
        for i in range(sx.shape[0]):
            score += abs(sx[i] * nx + sy[i] * ny - c) < inlier_distance
        if score > best_score:
            best_score, best_nx, best_ny, best_c = score, nx, ny, c
    if best_score < 0:
        return NO_LINE
    inlier = np.empty(n, np.int64)
    count = 0
    for i in range(n):
        if abs(px[i] * best_nx + py[i] * best_ny - best_c) < inlier_distance:
            inlier[count] = i
            count += 1
    ix, iy = px[inlier[:count]], py[inlier[:count]]
    run = largest_run(ix, iy, best_nx, best_ny, segment_gap)
    if run.shape[0] < min_points:
        return NO_LINE
    nx, ny, c, along_min, along_max, rms = total_least_squares(ix[run], iy[run])
    return True, nx, ny, c, run.shape[0], along_min, along_max, rms


@numba.njit(cache=True, nogil=True)
def opening_past(ranges, x, y, nx, ny, c, tx, ty, end, tolerance, step, check_length,
                 depth_percentile):  # pragma: no cover - compiled
    """Past the forward end `end` (along the unit direction (tx, ty)) of the line n.p = c: where
    the wall resumes (the first valid return back on the line, within `tolerance`, more than
    `step` and less than `check_length` past the end; else end + check_length) and the
    `depth_percentile` of how far behind the line the returns seen through the gap lie.
    (seen, far side, depth); nothing seen through: seen is False."""
    n = ranges.shape[0]
    limit = end + check_length
    far_side = limit
    for i in range(n):
        if ranges[i] == ranges[i]:
            along, behind = x[i] * tx + y[i] * ty, x[i] * nx + y[i] * ny - c
            if abs(behind) <= tolerance and along > end + step and along < limit:
                far_side = min(far_side, along)
    depths = np.empty(n)
    count = 0
    for i in range(n):
        if ranges[i] == ranges[i]:
            along, behind = x[i] * tx + y[i] * ty, x[i] * nx + y[i] * ny - c
            crossing = along * c / max(behind + c, 1e-9)  # where the beam crossed the line
            if behind > tolerance and crossing > end and crossing < far_side:
                depths[count] = behind
                count += 1
    if count == 0:
        return False, far_side, 0.0
    return True, far_side, np.percentile(depths[:count], depth_percentile)


@numba.njit(cache=True, nogil=True)
def nearest_ahead(angles, ranges, x, y, lo, hi, half_width):  # pragma: no cover - compiled
    """The smallest valid range with lo <= angle <= hi, and the smallest x of a valid point
    ahead (x > 0) within `half_width` of the heading's line; NaN for none."""
    sector, lane = math.nan, math.nan
    for i in range(angles.shape[0]):
        r = ranges[i]
        if r != r:
            continue
        if angles[i] >= lo and angles[i] <= hi and not r >= sector:
            sector = r
        if x[i] > 0.0 and abs(y[i]) <= half_width and not x[i] >= lane:
            lane = x[i]
    return sector, lane


# scan_features' settings, in one array built once per perception (features.settings).
(S_SEED_LEFT_LO, S_SEED_LEFT_HI, S_SEED_RIGHT_LO, S_SEED_RIGHT_HI, S_MAX_FIT_RANGE, S_MIN_POINTS,
 S_SIDE_LEFT_LO, S_SIDE_LEFT_HI, S_SIDE_RIGHT_LO, S_SIDE_RIGHT_HI, S_ROBUST_MAX_RANGE, S_ROBUST_FRONT_HALF,
 S_ROBUST_FRONT_RANGE, S_SIDE_SIN_LIMIT, S_INLIER_DISTANCE, S_SEGMENT_GAP, S_PAIR_GAP, S_STRIDE,
 S_OPENING_TOLERANCE, S_OPENING_STEP, S_OPENING_CHECK_LENGTH, S_DEPTH_PERCENTILE, S_FRONT_HALF,
 S_LANE_HALF_WIDTH, SETTINGS) = range(25)
# Its output, one row: the seed's lines (ok, slope, intercept, rms, points), the robust side walls
# (ok, nx, ny, c, inliers, along_min, along_max, rms, then the opening past their end: seen, start,
# far side, depth), the front wall (ok, ... rms), the nearest returns (front sector, lane ahead; NaN none).
SEED_FIELDS, LINE_FIELDS, OPENING_FIELDS = 5, 8, 4
F_SEED_LEFT, F_SEED_RIGHT = 0, SEED_FIELDS
F_ROBUST_LEFT = 2 * SEED_FIELDS
F_ROBUST_RIGHT = F_ROBUST_LEFT + LINE_FIELDS + OPENING_FIELDS
F_FRONT = F_ROBUST_RIGHT + LINE_FIELDS + OPENING_FIELDS
F_NEAREST = F_FRONT + LINE_FIELDS
FEATURES = F_NEAREST + 2


@numba.njit(cache=True, nogil=True)
def _seed_into(out, at, angles, ranges, x, y, lo, hi, s):  # pragma: no cover - compiled
    px, py = window_points(angles, ranges, x, y, lo, hi, s[S_MAX_FIT_RANGE])
    if px.shape[0] < s[S_MIN_POINTS]:
        return
    ok, slope, intercept, rms = least_squares_line(px, py)
    if ok:
        out[at], out[at + 1], out[at + 2], out[at + 3], out[at + 4] = 1.0, slope, intercept, rms, px.shape[0]


@numba.njit(cache=True, nogil=True)
def _line_into(out, at, angles, ranges, x, y, lo, hi, max_range, along, s):  # pragma: no cover - compiled
    px, py = window_points(angles, ranges, x, y, lo, hi, max_range)
    ok, nx, ny, c, inliers, along_min, along_max, rms = ransac_line(
        px, py, int(s[S_PAIR_GAP]), int(s[S_STRIDE]), s[S_SIDE_SIN_LIMIT], along, s[S_INLIER_DISTANCE],
        s[S_SEGMENT_GAP], int(s[S_MIN_POINTS]))
    if ok:
        out[at], out[at + 1], out[at + 2], out[at + 3] = 1.0, nx, ny, c
        out[at + 4], out[at + 5], out[at + 6], out[at + 7] = inliers, along_min, along_max, rms
    return ok


@numba.njit(cache=True, nogil=True)
def _opening_into(out, at, ranges, x, y, s):  # pragma: no cover - compiled
    """The opening past the forward end of the line in out[at:] (runtime.lines.forward_end)."""
    nx, ny, c, along_min, along_max = out[at + 1], out[at + 2], out[at + 3], out[at + 5], out[at + 6]
    ahead = -ny >= 0.0  # the line's direction (-ny, nx) points ahead
    tx, ty, end = (-ny, nx, along_max) if ahead else (ny, -nx, -along_min)
    seen, far_side, depth = opening_past(ranges, x, y, nx, ny, c, tx, ty, end, s[S_OPENING_TOLERANCE],
                                         s[S_OPENING_STEP], s[S_OPENING_CHECK_LENGTH], s[S_DEPTH_PERCENTILE])
    if seen:
        o = at + LINE_FIELDS
        out[o], out[o + 1], out[o + 2], out[o + 3] = 1.0, end, far_side, depth


@numba.njit(cache=True, nogil=True)
def scan_features(angles, ranges, x, y, s):  # pragma: no cover - compiled
    """Every feature perception reports of one scan, in one call (one row, FEATURES long): the
    same fits as the functions above called one by one, without Python between them."""
    out = np.full(FEATURES, np.nan)
    _seed_into(out, F_SEED_LEFT, angles, ranges, x, y, s[S_SEED_LEFT_LO], s[S_SEED_LEFT_HI], s)
    _seed_into(out, F_SEED_RIGHT, angles, ranges, x, y, s[S_SEED_RIGHT_LO], s[S_SEED_RIGHT_HI], s)
    for at, lo, hi in ((F_ROBUST_LEFT, s[S_SIDE_LEFT_LO], s[S_SIDE_LEFT_HI]),
                       (F_ROBUST_RIGHT, s[S_SIDE_RIGHT_LO], s[S_SIDE_RIGHT_HI])):
        if _line_into(out, at, angles, ranges, x, y, lo, hi, s[S_ROBUST_MAX_RANGE], True, s):
            _opening_into(out, at, ranges, x, y, s)
    half = s[S_ROBUST_FRONT_HALF]
    _line_into(out, F_FRONT, angles, ranges, x, y, -half, half, s[S_ROBUST_FRONT_RANGE], False, s)
    out[F_NEAREST], out[F_NEAREST + 1] = nearest_ahead(angles, ranges, x, y, -s[S_FRONT_HALF], s[S_FRONT_HALF],
                                                       s[S_LANE_HALF_WIDTH])
    return out
