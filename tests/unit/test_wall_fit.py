"""Unit tests of services/perception/wall_fit.py on analytically synthesised scans.

Laser frame: x forward, y left. A wall is the line y = m*x + b; the range of
the beam at angle theta is the distance along (cos theta, sin theta) to it.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.params import LidarParams, PerceptionParams, load
from schemas import WallEstimate, WallLine
from services.perception.estimate import estimate
from services.perception.features import fit_wall
from services.perception.wall_fit import window

PARAMS = load(PerceptionParams)
LIDAR = load(LidarParams)
ANGLES = LIDAR.beam_angles


def line_ranges(angles: np.ndarray, slope: float, intercept: float) -> np.ndarray:
    """Range along each ray to the line y = slope*x + intercept; NaN if the ray misses it."""
    # r*sin(t) = slope*r*cos(t) + intercept  ->  r = intercept / (sin(t) - slope*cos(t))
    denom = np.sin(angles) - slope * np.cos(angles)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = intercept / denom
    return np.where((np.abs(denom) > 1e-12) & (r > 0), r, np.nan)


def scan_of(*lines: tuple[float, float], angles: np.ndarray = ANGLES) -> np.ndarray:
    """Nearest return over several walls (NaN where no wall is hit)."""
    stack = np.vstack([line_ranges(angles, m, b) for m, b in lines])
    with np.errstate(all="ignore"):
        out = np.fmin.reduce(stack, axis=0)
    return out


def usable_count(angles, ranges, side, params=PARAMS) -> int:
    lo, hi = window(side, params)
    ok = (angles >= lo) & (angles <= hi) & np.isfinite(ranges) & (ranges <= params.max_fit_range)
    return int(ok.sum())


# --------------------------------------------------------------------- window


def test_window_left_is_the_params_window():
    assert window(+1, PARAMS) == (PARAMS.window_near, PARAMS.window_far)


def test_window_right_is_the_mirror_of_left():
    lo_l, hi_l = window(+1, PARAMS)
    lo_r, hi_r = window(-1, PARAMS)
    assert (lo_r, hi_r) == (-hi_l, -lo_l)
    assert lo_r < hi_r


def test_packaged_window_is_the_seed_window():
    assert window(+1, PARAMS) == pytest.approx((-math.pi / 8, 3 * math.pi / 8), abs=1e-12)
    assert window(-1, PARAMS) == pytest.approx((-3 * math.pi / 8, math.pi / 8), abs=1e-12)


def test_window_follows_param_variants():
    p = PARAMS.model_copy(update={"window_near": 0.1, "window_far": 1.0})
    assert window(+1, p) == (0.1, 1.0)
    assert window(-1, p) == (-1.0, -0.1)


# ------------------------------------------------------------------- fit_wall


def test_left_parallel_wall():
    ranges = scan_of((0.0, 1.2))
    wall = fit_wall(ANGLES, ranges, +1, PARAMS)
    assert isinstance(wall, WallLine)
    assert wall.distance == pytest.approx(1.2, abs=1e-9)
    assert wall.slope == pytest.approx(0.0, abs=1e-9)
    assert wall.intercept == pytest.approx(1.2, abs=1e-9)
    assert wall.angle == pytest.approx(0.0, abs=1e-9)
    assert wall.rms_residual == pytest.approx(0.0, abs=1e-9)
    assert wall.points == usable_count(ANGLES, ranges, +1)
    assert wall.points >= PARAMS.min_points


def test_left_tilted_wall():
    ranges = scan_of((0.3, 1.0))
    wall = fit_wall(ANGLES, ranges, +1, PARAMS)
    assert wall is not None
    assert wall.distance == pytest.approx(1.0 / math.sqrt(1.0 + 0.3**2), abs=1e-9)
    assert wall.slope == pytest.approx(0.3, abs=1e-9)
    assert wall.intercept == pytest.approx(1.0, abs=1e-9)
    assert wall.angle == pytest.approx(math.atan(0.3), abs=1e-9)
    assert wall.rms_residual < 1e-9


def test_left_wall_tilted_away():
    ranges = scan_of((-0.2, 1.5))
    wall = fit_wall(ANGLES, ranges, +1, PARAMS)
    assert wall is not None
    assert wall.distance == pytest.approx(1.5 / math.sqrt(1.04), abs=1e-9)
    assert wall.slope == pytest.approx(-0.2, abs=1e-9)
    assert wall.angle == pytest.approx(math.atan(-0.2), abs=1e-9)


def test_right_parallel_wall():
    ranges = scan_of((0.0, -1.2))
    wall = fit_wall(ANGLES, ranges, -1, PARAMS)
    assert wall is not None
    assert wall.distance == pytest.approx(1.2, abs=1e-9)
    assert wall.slope == pytest.approx(0.0, abs=1e-9)
    assert wall.intercept == pytest.approx(-1.2, abs=1e-9)
    assert wall.points == usable_count(ANGLES, ranges, -1)


def test_right_tilted_wall():
    ranges = scan_of((-0.3, -1.0))
    wall = fit_wall(ANGLES, ranges, -1, PARAMS)
    assert wall is not None
    assert wall.distance == pytest.approx(1.0 / math.sqrt(1.09), abs=1e-9)
    assert wall.slope == pytest.approx(-0.3, abs=1e-9)
    assert wall.angle == pytest.approx(-math.atan(0.3), abs=1e-9)


@pytest.mark.parametrize("slope,intercept", [(0.0, 1.2), (0.3, 1.0), (-0.25, 0.8), (0.1, 2.0)])
def test_right_fit_is_the_mirror_of_left_fit(slope, intercept):
    """Mirroring the scan (negating every beam angle) mirrors the wall: same
    distance and point count, slope/intercept/angle negated."""
    ranges = scan_of((slope, intercept))
    left = fit_wall(ANGLES, ranges, +1, PARAMS)
    right = fit_wall(-ANGLES, ranges, -1, PARAMS)
    assert left is not None and right is not None
    assert right.distance == pytest.approx(left.distance, abs=1e-12)
    assert right.slope == pytest.approx(-left.slope, abs=1e-12)
    assert right.intercept == pytest.approx(-left.intercept, abs=1e-12)
    assert right.angle == pytest.approx(-left.angle, abs=1e-12)
    assert right.points == left.points


def test_left_wall_is_not_seen_by_the_right_window():
    ranges = scan_of((0.0, 1.2))
    assert fit_wall(ANGLES, ranges, -1, PARAMS) is None


def test_right_wall_is_not_seen_by_the_left_window():
    ranges = scan_of((0.0, -1.2))
    assert fit_wall(ANGLES, ranges, +1, PARAMS) is None


def test_corridor_fits_each_wall_independently():
    ranges = scan_of((0.0, 1.2), (0.0, -1.3))
    left = fit_wall(ANGLES, ranges, +1, PARAMS)
    right = fit_wall(ANGLES, ranges, -1, PARAMS)
    assert left.distance == pytest.approx(1.2, abs=1e-9)
    assert right.distance == pytest.approx(1.3, abs=1e-9)


@pytest.mark.parametrize("side", [-1, 1])
def test_u_course_followed_wall_fit_is_exact(side):
    """u_course corridors are 2.5 m wide and the starts are 1.0 m from the
    followed wall: that wall's fit is not disturbed by the far wall."""
    followed, other = 1.0, 1.5
    ranges = scan_of((0.0, side * followed), (0.0, -side * other))
    wall = fit_wall(ANGLES, ranges, side, PARAMS)
    assert wall.distance == pytest.approx(followed, abs=1e-9)
    assert wall.slope == pytest.approx(0.0, abs=1e-9)


@pytest.mark.xfail(
    strict=True,
    reason="known limitation of the seed's window, kept in the baseline: the left window starts at -pi/8 "
    "(front-right beams), so a right wall closer than max_fit_range*sin(pi/8) ~= 1.15 m leaks into the "
    "left fit (mirrored for the right). The robust fit of issue 4 must make this pass.",
)
@pytest.mark.parametrize("side", [-1, 1])
def test_u_course_far_wall_fit_is_not_contaminated(side):
    followed, other = 1.0, 1.5
    ranges = scan_of((0.0, side * followed), (0.0, -side * other))
    wall = fit_wall(ANGLES, ranges, -side, PARAMS)
    assert wall is not None
    assert wall.distance == pytest.approx(other, abs=1e-6)


def test_only_beams_inside_the_window_are_used():
    """Garbage outside the window does not change the fit."""
    ranges = scan_of((0.0, 1.2))
    lo, hi = window(+1, PARAMS)
    dirty = ranges.copy()
    outside = (ANGLES < lo) | (ANGLES > hi)
    dirty[outside] = 0.4  # close returns everywhere else
    wall = fit_wall(ANGLES, dirty, +1, PARAMS)
    assert wall.distance == pytest.approx(1.2, abs=1e-9)
    assert wall.slope == pytest.approx(0.0, abs=1e-9)


def test_nan_beams_are_ignored():
    ranges = scan_of((0.3, 1.0))
    clean = fit_wall(ANGLES, ranges, +1, PARAMS)
    dirty = ranges.copy()
    lo, hi = window(+1, PARAMS)
    in_window = np.flatnonzero((ANGLES >= lo) & (ANGLES <= hi) & (ranges <= PARAMS.max_fit_range))
    dropped = in_window[::3]
    dirty[dropped] = np.nan
    wall = fit_wall(ANGLES, dirty, +1, PARAMS)
    assert wall is not None
    assert wall.points == clean.points - len(dropped)
    assert wall.distance == pytest.approx(clean.distance, abs=1e-9)
    assert wall.slope == pytest.approx(0.3, abs=1e-9)


def test_beams_beyond_max_fit_range_are_ignored():
    """Far returns (a far wall / corridor end) inside the window do not bend the fit."""
    ranges = scan_of((0.0, 1.2))
    lo, hi = window(+1, PARAMS)
    dirty = ranges.copy()
    far = (ANGLES >= lo) & (ANGLES <= hi) & ~(ranges <= PARAMS.max_fit_range)
    assert far.any()
    dirty[far] = PARAMS.max_fit_range + 0.5  # a far object just beyond the limit
    wall = fit_wall(ANGLES, dirty, +1, PARAMS)
    assert wall.distance == pytest.approx(1.2, abs=1e-9)
    assert wall.slope == pytest.approx(0.0, abs=1e-9)
    assert wall.points == usable_count(ANGLES, ranges, +1)
    # Sanity: with the limit raised the far points are used and spoil the fit.
    wide = PARAMS.model_copy(update={"max_fit_range": 10.0})
    spoiled = fit_wall(ANGLES, dirty, +1, wide)
    assert spoiled.points > wall.points
    assert abs(spoiled.distance - 1.2) > 0.01


def test_beam_exactly_at_max_fit_range_is_used():
    p = PARAMS.model_copy(update={"min_points": 2})
    angles = np.array([0.5, 0.7, 0.9])
    ranges = np.array([1.0, 1.0, 1.0])
    at_limit = ranges.copy()
    at_limit[2] = p.max_fit_range
    assert fit_wall(angles, at_limit, +1, p).points == 3
    beyond = ranges.copy()
    beyond[2] = np.nextafter(p.max_fit_range, np.inf)
    assert fit_wall(angles, beyond, +1, p).points == 2


def test_inf_beams_are_ignored():
    ranges = scan_of((0.0, 1.2))
    ranges = np.where(np.isnan(ranges), np.inf, ranges)
    wall = fit_wall(ANGLES, ranges, +1, PARAMS)
    assert wall.distance == pytest.approx(1.2, abs=1e-9)


def _keep_only(ranges: np.ndarray, side: int, k: int) -> np.ndarray:
    lo, hi = window(side, PARAMS)
    usable = np.flatnonzero((ANGLES >= lo) & (ANGLES <= hi) & (ranges <= PARAMS.max_fit_range))
    out = np.full_like(ranges, np.nan)
    keep = usable[:: max(1, len(usable) // k)][:k]
    out[keep] = ranges[keep]
    return out


def test_exactly_min_points_gives_a_fit():
    ranges = _keep_only(scan_of((0.0, 1.2)), +1, PARAMS.min_points)
    wall = fit_wall(ANGLES, ranges, +1, PARAMS)
    assert wall is not None
    assert wall.points == PARAMS.min_points
    assert wall.distance == pytest.approx(1.2, abs=1e-9)


def test_fewer_than_min_points_gives_none():
    ranges = _keep_only(scan_of((0.0, 1.2)), +1, PARAMS.min_points - 1)
    assert np.count_nonzero(~np.isnan(ranges)) == PARAMS.min_points - 1
    assert fit_wall(ANGLES, ranges, +1, PARAMS) is None


def test_min_points_param_variant():
    ranges = _keep_only(scan_of((0.0, 1.2)), +1, 5)
    assert fit_wall(ANGLES, ranges, +1, PARAMS) is None
    assert fit_wall(ANGLES, ranges, +1, PARAMS.model_copy(update={"min_points": 5})) is not None


def test_all_nan_scan_gives_none():
    ranges = np.full(ANGLES.shape, np.nan)
    assert fit_wall(ANGLES, ranges, +1, PARAMS) is None
    assert fit_wall(ANGLES, ranges, -1, PARAMS) is None


def test_far_wall_gives_none():
    """A wall entirely beyond max_fit_range yields no usable beams."""
    ranges = scan_of((0.0, PARAMS.max_fit_range + 0.5))
    assert fit_wall(ANGLES, ranges, +1, PARAMS) is None


def test_noisy_wall_has_positive_residual_and_close_fit():
    rng = np.random.default_rng(1)
    ranges = scan_of((0.0, 1.2)) + rng.normal(0.0, 0.01, ANGLES.shape)
    wall = fit_wall(ANGLES, ranges, +1, PARAMS)
    assert wall.distance == pytest.approx(1.2, abs=0.01)
    assert abs(wall.slope) < 0.02
    assert 0.001 < wall.rms_residual < 0.02


def test_distance_is_perpendicular_distance_for_many_walls():
    rng = np.random.default_rng(7)
    for _ in range(20):
        m = rng.uniform(-0.5, 0.5)
        b = rng.uniform(0.5, 2.0)
        wall = fit_wall(ANGLES, scan_of((m, b)), +1, PARAMS)
        assert wall is not None
        assert wall.distance == pytest.approx(abs(b) / math.hypot(1.0, m), abs=1e-9)
        assert wall.angle == pytest.approx(math.atan(m), abs=1e-9)


# ------------------------------------------------------------------- estimate


def test_estimate_corridor_with_front_wall():
    ranges = scan_of((0.0, 1.2), (0.0, -1.25))
    # a front wall x = 2.0 (vertical line): range 2/cos(theta) for |theta| < pi/2
    with np.errstate(divide="ignore"):
        front = np.where(np.cos(ANGLES) > 1e-12, 2.0 / np.cos(ANGLES), np.nan)
    ranges = np.fmin(ranges, front)
    est = estimate(3.5, ANGLES, ranges, PARAMS)
    assert isinstance(est, WallEstimate)
    assert est.stamp == 3.5
    assert est.left is not None and est.right is not None
    assert est.wall(+1) is est.left and est.wall(-1) is est.right
    cone = np.abs(ANGLES) <= PARAMS.front_half_angle
    assert est.front_min_range == pytest.approx(np.nanmin(ranges[cone]), abs=1e-12)
    assert est.front_min_range == pytest.approx(2.0, abs=1e-9)  # straight ahead


def test_estimate_walls_match_fit_wall():
    ranges = scan_of((0.1, 1.1), (-0.1, -0.9))
    est = estimate(0.0, ANGLES, ranges, PARAMS)
    assert est.left == fit_wall(ANGLES, ranges, +1, PARAMS)
    assert est.right == fit_wall(ANGLES, ranges, -1, PARAMS)


def _front_probe_scan() -> np.ndarray:
    return np.full(ANGLES.shape, 8.0)


def test_estimate_front_min_inside_cone():
    ranges = _front_probe_scan()
    i = int(np.argmin(np.abs(ANGLES - math.radians(25))))
    ranges[i] = 0.3
    assert estimate(0.0, ANGLES, ranges, PARAMS).front_min_range == pytest.approx(0.3)
    j = int(np.argmin(np.abs(ANGLES + math.radians(25))))
    ranges = _front_probe_scan()
    ranges[j] = 0.4
    assert estimate(0.0, ANGLES, ranges, PARAMS).front_min_range == pytest.approx(0.4)


def test_estimate_front_min_ignores_outside_cone():
    ranges = _front_probe_scan()
    for deg in (35, -35, 90, -120):
        ranges[int(np.argmin(np.abs(ANGLES - math.radians(deg))))] = 0.2
    assert estimate(0.0, ANGLES, ranges, PARAMS).front_min_range == pytest.approx(8.0)


def test_estimate_front_cone_edges_are_inclusive():
    half = PARAMS.front_half_angle
    angles = np.array([-half - 1e-6, -half, 0.0, half, half + 1e-6])
    assert estimate(0.0, angles, np.array([9.0, 1.0, 5.0, 5.0, 9.0]), PARAMS).front_min_range == 1.0
    assert estimate(0.0, angles, np.array([0.1, 5.0, 5.0, 2.0, 0.1]), PARAMS).front_min_range == 2.0


def test_estimate_front_min_ignores_nan():
    ranges = np.full(ANGLES.shape, np.nan)
    ranges[int(np.argmin(np.abs(ANGLES)))] = 1.7
    est = estimate(0.0, ANGLES, ranges, PARAMS)
    assert est.front_min_range == pytest.approx(1.7)


def test_estimate_all_nan():
    est = estimate(1.0, ANGLES, np.full(ANGLES.shape, np.nan), PARAMS)
    assert est.left is None and est.right is None
    assert est.front_min_range is None


def test_estimate_front_half_angle_variant():
    ranges = _front_probe_scan()
    ranges[int(np.argmin(np.abs(ANGLES - math.radians(40))))] = 0.5
    assert estimate(0.0, ANGLES, ranges, PARAMS).front_min_range == pytest.approx(8.0)
    wide = PARAMS.model_copy(update={"front_half_angle": math.radians(45)})
    assert estimate(0.0, ANGLES, ranges, wide).front_min_range == pytest.approx(0.5)
