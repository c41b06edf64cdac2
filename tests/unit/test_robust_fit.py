"""Unit tests of services/perception/robust_fit.py (and the robust part of
estimate.estimate) on LiDAR scans synthesised by exact ray casting.

Laser frame: x forward, y left; side +1 = left wall, -1 = right wall. A scan
is cast from the LiDAR at `origin` against wall segments (and round cones),
with the sensor's 1 cm Gaussian noise; beams that hit nothing are NaN, as
LaserScan.ranges_array gives them.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.params import CarParams, LidarParams, PerceptionParams, load
from schemas import LineFeature, WallEstimate
from services.perception.estimate import estimate
from services.perception.features import fit_front, fit_side, fit_wall, line_feature
from services.perception.robust_fit import Line, largest_run, points, side_window
from services.sim.courses import corridor, u_course
from services.sim.geometry import cast_circles, cast_segments
from services.sim.simulator import Simulator

PARAMS = load(PerceptionParams)
LIDAR = load(LidarParams)
ANGLES = LIDAR.beam_angles
NOISE = 0.01  # m, the Hokuyo's (and the sim's) range noise
DIST_TOL = 0.01  # m
ANGLE_TOL = 0.01  # rad
FAR = 30.0  # m, half length of a "straight wall" segment


def cast(walls, circles=(), origin=(0.0, 0.0), noise: float = NOISE, seed: int = 0, yaw: float = 0.0) -> np.ndarray:
    """A scan from `origin` (heading `yaw`) of the wall segments [x0, y0, x1, y1] and circles [x, y, r]."""
    beams = ANGLES + yaw
    ranges = cast_segments(origin, beams, np.asarray(walls, dtype=float).reshape(-1, 4))
    if len(circles):
        ranges = np.minimum(ranges, cast_circles(origin, beams, np.asarray(circles, dtype=float).reshape(-1, 3)))
    if noise:
        ranges = ranges + np.random.default_rng(seed).normal(0.0, noise, ranges.shape)
    ranges = np.where(ranges > LIDAR.range_max, np.inf, ranges)
    return np.where(np.isfinite(ranges), ranges, np.nan)


def side_wall(distance: float, angle: float, side: int) -> tuple[list[float], np.ndarray]:
    """A long straight wall on `side` at perpendicular `distance` whose direction
    is `angle` from the heading; returns the segment and the expected unit normal."""
    normal = side * np.array([-math.sin(angle), math.cos(angle)])
    direction = np.array([math.cos(angle), math.sin(angle)])
    foot = normal * distance
    a, b = foot - FAR * direction, foot + FAR * direction
    return [a[0], a[1], b[0], b[1]], normal


def assert_line(line: Line | None, distance: float, angle: float, normal=None, tol=DIST_TOL, angle_tol=ANGLE_TOL):
    assert line is not None
    assert line.c == pytest.approx(distance, abs=tol)
    assert line.angle == pytest.approx(angle, abs=angle_tol)
    assert math.hypot(line.nx, line.ny) == pytest.approx(1.0, abs=1e-9)
    assert line.c >= 0
    if normal is not None:
        assert (line.nx, line.ny) == pytest.approx(tuple(normal), abs=angle_tol)


def front_angle_ok(line: Line) -> bool:
    """A wall straight across the path has angle +-pi/2 (the range is (-pi/2, pi/2])."""
    return abs(abs(line.angle) - math.pi / 2) < 0.02


# ------------------------------------------------------------- straight walls


@pytest.mark.parametrize("side", [1, -1])
@pytest.mark.parametrize("angle_deg", [0.0, 20.0, -20.0])
@pytest.mark.parametrize("distance", [0.6, 1.0, 1.8])
def test_fit_side_straight_wall(side, angle_deg, distance):
    angle = math.radians(angle_deg)
    wall, normal = side_wall(distance, angle, side)
    line = fit_side(ANGLES, cast([wall], seed=int(distance * 10) + side), side, PARAMS)
    assert_line(line, distance, angle, normal)
    assert line.inliers >= 100
    assert line.along_min < 0 < line.along_max  # the foot of the normal is beside the car: inliers on both sides
    assert 0.003 < line.rms < 0.02  # the 1 cm noise, cut at the inlier band


@pytest.mark.parametrize("side", [1, -1])
def test_fit_side_does_not_see_the_wall_on_the_other_side(side):
    wall, _ = side_wall(1.0, 0.0, side)
    assert fit_side(ANGLES, cast([wall]), -side, PARAMS) is None


def test_side_windows_are_mirrored():
    lo, hi = side_window(+1, PARAMS)
    assert side_window(-1, PARAMS) == (-hi, -lo)
    assert 0 < lo < hi


@pytest.mark.parametrize("side", [1, -1])
def test_fit_side_on_a_simulated_u_course_scan(side):
    """The Simulator's own noisy scan at the u_course starts: the followed outer
    wall at 1.0 m and the divider (other side) at 1.5 m."""
    course = u_course()
    start = course.starts["right" if side < 0 else "left"]
    sim = Simulator(course.world(), load(CarParams), LIDAR, start, seed=3)
    ranges = sim.scan()
    ranges = np.where(np.isfinite(ranges), ranges, np.nan)
    assert_line(fit_side(sim.lidar.beam_angles, ranges, side, PARAMS), 1.0, 0.0, (0.0, float(side)))
    assert_line(fit_side(sim.lidar.beam_angles, ranges, -side, PARAMS), 1.5, 0.0, (0.0, float(-side)))


# ------------------------------------------------------------------ outliers


@pytest.mark.parametrize("side", [1, -1])
@pytest.mark.parametrize("cone_x", [0.3, 1.0, 2.0])
def test_fit_side_ignores_a_cone_between_car_and_wall(side, cone_x):
    wall, normal = side_wall(1.0, 0.0, side)
    cone = (cone_x, side * 0.5, 0.15)
    ranges = cast([wall], [cone])
    clean = cast([wall])
    hidden = np.flatnonzero(np.abs(ranges - clean) > 0.1)
    assert len(hidden) >= 20  # the cone really hides a stretch of the wall
    assert_line(fit_side(ANGLES, ranges, side, PARAMS), 1.0, 0.0, normal)
    # The seed's least-squares fit is bent by the same cone: the outliers matter.
    seed = fit_wall(ANGLES, ranges, side, PARAMS)
    seed_clean = fit_wall(ANGLES, clean, side, PARAMS)
    assert seed is not None and seed_clean is not None
    assert abs(seed.distance - seed_clean.distance) > 0.01 or abs(seed.angle - seed_clean.angle) > 0.01


@pytest.mark.parametrize("side", [1, -1])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fit_side_ignores_random_spikes(side, seed):
    """10 % of the beams replaced by random returns anywhere between 5 cm and 8 m."""
    wall, normal = side_wall(1.0, math.radians(10) * side, side)
    ranges = cast([wall], seed=seed)
    rng = np.random.default_rng(100 + seed)
    spikes = rng.choice(len(ANGLES), len(ANGLES) // 10, replace=False)
    ranges[spikes] = rng.uniform(0.05, 8.0, len(spikes))
    assert_line(fit_side(ANGLES, ranges, side, PARAMS), 1.0, math.radians(10) * side, normal)


@pytest.mark.parametrize("side", [1, -1])
def test_fit_side_ignores_short_spikes_on_the_wall(side):
    """Spikes all short of the wall (dust, a hand): the fit stays on the wall, not in front of it."""
    wall, normal = side_wall(1.2, 0.0, side)
    ranges = cast([wall], seed=4)
    rng = np.random.default_rng(5)
    spikes = rng.choice(len(ANGLES), len(ANGLES) // 10, replace=False)
    ranges[spikes] = ranges[spikes] * rng.uniform(0.2, 0.9, len(spikes))
    assert_line(fit_side(ANGLES, ranges, side, PARAMS), 1.2, 0.0, normal)


# -------------------------------------------------------------- gap, doorway


def _gappy_wall(side: int, x0: float, x1: float, room: bool) -> list[list[float]]:
    """The wall y = side*1.0 with [x0, x1] missing; with `room`, a 2 m deep room behind the opening."""
    y = side * 1.0
    walls = [[-FAR, y, x0, y], [x1, y, FAR, y]]
    if room:
        deep = side * 3.0
        walls += [[x0, y, x0, deep], [x0, deep, x1, deep], [x1, deep, x1, y]]
    return walls


@pytest.mark.parametrize("side", [1, -1])
@pytest.mark.parametrize("room", [False, True], ids=["gap", "doorway"])
@pytest.mark.parametrize("x0", [-0.6, 0.4, 1.5])
def test_fit_side_survives_a_gap_or_doorway(side, room, x0):
    whole = fit_side(ANGLES, cast(_gappy_wall(side, FAR, FAR, False), seed=7), side, PARAMS)
    line = fit_side(ANGLES, cast(_gappy_wall(side, x0, x0 + 1.2, room), seed=7), side, PARAMS)
    assert_line(whole, 1.0, 0.0, (0.0, side))
    assert_line(line, 1.0, 0.0, (0.0, side))
    assert line.c == pytest.approx(whole.c, abs=DIST_TOL)
    assert line.angle == pytest.approx(whole.angle, abs=ANGLE_TOL)
    # One wall segment: the inliers do not straddle the 1.2 m opening.
    along_x0, along_x1 = sorted((-side * x0, -side * (x0 + 1.2)))  # along = -side * x for the normal (0, side)
    assert line.along_max <= along_x0 + 0.05 or line.along_min >= along_x1 - 0.05


# ----------------------------------------------------------- concave corner


@pytest.mark.parametrize("side", [1, -1])
def test_concave_corner_side_and_front(side):
    """Side wall at 1 m and a perpendicular wall 2 m ahead, joined at the corner."""
    y = side * 1.0
    walls = [[-FAR, y, 2.0, y], [2.0, y, 2.0, -side * 4.0]]
    ranges = cast(walls, seed=11)
    assert_line(fit_side(ANGLES, ranges, side, PARAMS), 1.0, 0.0, (0.0, side))
    front = fit_front(ANGLES, ranges, PARAMS)
    assert front is not None
    assert front.c == pytest.approx(2.0, abs=DIST_TOL)
    assert (front.nx, front.ny) == pytest.approx((1.0, 0.0), abs=ANGLE_TOL)
    assert front_angle_ok(front)
    # The front wall's inliers reach the corner (along = y for the normal (1, 0)).
    if side > 0:
        assert front.along_max == pytest.approx(1.0, abs=0.1)
    else:
        assert front.along_min == pytest.approx(-1.0, abs=0.1)


@pytest.mark.parametrize("lidar_x,ahead", [(11.0, 3.5), (12.0, 2.5), (12.5, 2.0)])
def test_u_course_approaching_the_first_turn(lidar_x, ahead):
    """u_course from `right`: the outer wall y = 0 on the right, the end wall
    x = 14.5 ahead. The side fit stays on the right wall, the front fit is the end wall."""
    ranges = cast(u_course().walls, origin=(lidar_x, 1.0), seed=12)
    assert_line(fit_side(ANGLES, ranges, -1, PARAMS), 1.0, 0.0, (0.0, -1.0))
    front = fit_front(ANGLES, ranges, PARAMS)
    assert front is not None
    assert front.c == pytest.approx(ahead, abs=DIST_TOL)
    assert front_angle_ok(front)
    assert front.nx == pytest.approx(1.0, abs=1e-3)


def test_fit_front_none_in_a_straight_corridor():
    ranges = cast([side_wall(1.0, 0.0, 1)[0], side_wall(1.5, 0.0, -1)[0]])
    assert fit_front(ANGLES, ranges, PARAMS) is None


def test_fit_front_is_across_the_path_and_fit_side_along_it():
    """The two fits split by max_side_angle: a wall at 60 deg is a front wall, at 30 deg a side wall."""
    steep, _ = side_wall(1.5, math.radians(60), -1)
    shallow, _ = side_wall(1.5, math.radians(30), -1)
    steep_front = fit_front(ANGLES, cast([steep]), PARAMS)
    assert steep_front is not None and abs(steep_front.angle) > PARAMS.max_side_angle
    assert steep_front.c == pytest.approx(1.5, abs=DIST_TOL)
    shallow_side = fit_side(ANGLES, cast([shallow]), -1, PARAMS)
    assert_line(shallow_side, 1.5, math.radians(30))


# ---------------------------------------------------------------- largest_run


def test_largest_run_keeps_the_longest_stretch():
    normal = np.array([0.0, 1.0])  # the line y = 1, along = -x
    long_run = np.column_stack([np.arange(0.0, 1.0, 0.05), np.ones(20)])
    short_run = np.column_stack([np.arange(2.0, 2.5, 0.05), np.ones(10)])
    lone = np.array([[5.0, 1.0]])
    pts = np.vstack([short_run, lone, long_run])  # not in order along the line
    kept = largest_run(pts, normal, 0.3)
    assert len(kept) == 20
    assert set(map(tuple, kept)) == set(map(tuple, long_run))


def test_largest_run_joins_points_closer_than_the_gap():
    normal = np.array([1.0, 0.0])  # the line x = c, along = y
    pts = np.column_stack([np.full(6, 2.0), [0.0, 0.25, 0.5, 0.75, 1.0, 1.25]])
    assert len(largest_run(pts, normal, 0.3)) == 6
    assert len(largest_run(pts, normal, 0.2)) == 1


@pytest.mark.parametrize("lidar_x", [7.0, 7.5, 8.0])
def test_alcove_far_wall_does_not_include_the_side_walls_crossing_its_line(lidar_x):
    """services.sim.courses.corridor: the right wall has a gap at x = 8..9.5 with
    an alcove behind it (back wall y = -1.5, far wall x = 9.5 from y = -1.5 to 0).
    The front fit is that far wall; the left wall y = 2.5 crosses its line at
    laser y = +1.5, but only the alcove wall's stretch is kept (laser y -2.5..-1)."""
    ranges = cast(corridor().walls, origin=(lidar_x, 1.0), seed=13)
    front = fit_front(ANGLES, ranges, PARAMS)
    assert front is not None
    assert front.c == pytest.approx(9.5 - lidar_x, abs=0.03)
    assert front.nx == pytest.approx(1.0, abs=1e-3)
    assert front_angle_ok(front)
    assert -2.6 <= front.along_min <= -2.3
    assert -1.1 <= front.along_max <= -0.9  # not +1.5: the left wall's points on the same line are dropped


def test_without_largest_run_the_alcove_line_would_reach_the_left_wall():
    """The check above is meaningful: all inliers of the same line (no gap splits them into
    runs) include the left wall's crossing."""
    ranges = cast(corridor().walls, origin=(7.5, 1.0), seed=13)
    front = fit_front(ANGLES, ranges, PARAMS.model_copy(update={"segment_gap": math.inf}))
    assert front is not None
    assert front.along_max > 1.3


# ------------------------------------------------------- seed contamination


@pytest.mark.parametrize("side", [1, -1])
def test_far_wall_fit_is_not_contaminated(side):
    """The case that breaks the seed's window (tests/unit/test_wall_fit.py::
    test_u_course_far_wall_fit_is_not_contaminated): the followed wall at
    1.0 m, the far wall at 1.5 m on the other side."""
    walls = [side_wall(1.0, 0.0, side)[0], side_wall(1.5, 0.0, -side)[0]]
    ranges = cast(walls, seed=21)
    assert_line(fit_side(ANGLES, ranges, -side, PARAMS), 1.5, 0.0, (0.0, -side))
    assert_line(fit_side(ANGLES, ranges, side, PARAMS), 1.0, 0.0, (0.0, side))
    seed = fit_wall(ANGLES, ranges, -side, PARAMS)  # the seed's fit, for contrast
    assert seed is not None and abs(seed.distance - 1.5) > 0.05


# ------------------------------------------------------------- few points


def _only_beams(ranges: np.ndarray, side: int, count: int) -> np.ndarray:
    """Keep `count` consecutive usable beams of the side window, next to the car (NaN elsewhere)."""
    lo, hi = side_window(side, PARAMS)
    usable = np.flatnonzero((ANGLES >= lo) & (ANGLES <= hi) & ~np.isnan(ranges) & (ranges <= PARAMS.robust_max_range))
    middle = usable[np.argmin(np.abs(np.abs(ANGLES[usable]) - math.pi / 2))]
    keep = np.arange(middle, middle + count)
    out = np.full_like(ranges, np.nan)
    out[keep] = ranges[keep]
    return out


@pytest.mark.parametrize("side", [1, -1])
def test_fewer_than_min_points_gives_none(side):
    ranges = cast([side_wall(1.0, 0.0, side)[0]], noise=0.0)
    few = _only_beams(ranges, side, PARAMS.min_points - 1)
    assert np.count_nonzero(~np.isnan(few)) == PARAMS.min_points - 1
    assert fit_side(ANGLES, few, side, PARAMS) is None


@pytest.mark.parametrize("side", [1, -1])
def test_exactly_min_points_gives_a_line(side):
    ranges = cast([side_wall(1.0, 0.0, side)[0]], noise=0.0)
    just = _only_beams(ranges, side, PARAMS.min_points)
    line = fit_side(ANGLES, just, side, PARAMS)
    assert line is not None
    assert line.inliers == PARAMS.min_points
    assert line.c == pytest.approx(1.0, abs=1e-6)


def test_all_nan_gives_none():
    ranges = np.full(ANGLES.shape, np.nan)
    assert fit_side(ANGLES, ranges, 1, PARAMS) is None
    assert fit_side(ANGLES, ranges, -1, PARAMS) is None
    assert fit_front(ANGLES, ranges, PARAMS) is None


def test_points_respects_window_range_and_nan():
    angles = np.array([-0.5, 0.0, 0.5, 1.0, 1.5])
    ranges = np.array([1.0, np.nan, 2.0, 5.0, 1.0])
    pts = points(angles, ranges, 0.0, 1.2, 4.0)
    assert pts == pytest.approx(np.array([[2.0 * math.cos(0.5), 2.0 * math.sin(0.5)]]))


# ----------------------------------------------------------------- Line.angle


@pytest.mark.parametrize("angle", [0.0, 0.3, -0.3, 1.2, -1.2, math.pi / 2])
@pytest.mark.parametrize("sign", [1, -1])
def test_line_angle_is_the_direction_in_half_open_range(angle, sign):
    nx, ny = sign * -math.sin(angle), sign * math.cos(angle)
    line = Line(nx, ny, 1.0, 10, -1.0, 1.0, 0.0)
    assert -math.pi / 2 < line.angle <= math.pi / 2
    assert line.angle == pytest.approx(angle, abs=1e-12)


# ------------------------------------------------------------------ estimate


def _front_wall(x: float) -> list[float]:
    return [x, -FAR, x, FAR]


def test_estimate_fills_the_robust_fields():
    walls = [side_wall(1.5, 0.0, 1)[0], side_wall(1.0, 0.0, -1)[0], _front_wall(3.0)]
    ranges = cast(walls, seed=31)
    est = estimate(2.0, ANGLES, ranges, PARAMS)
    assert isinstance(est, WallEstimate)
    assert isinstance(est.left_robust, LineFeature) and isinstance(est.right_robust, LineFeature)
    assert est.left_robust == line_feature(fit_side(ANGLES, ranges, 1, PARAMS))
    assert est.right_robust == line_feature(fit_side(ANGLES, ranges, -1, PARAMS))
    assert est.front == line_feature(fit_front(ANGLES, ranges, PARAMS))
    assert est.robust(1) is est.left_robust and est.robust(-1) is est.right_robust
    assert est.left_robust.distance == pytest.approx(1.5, abs=DIST_TOL)
    assert est.right_robust.distance == pytest.approx(1.0, abs=DIST_TOL)
    assert est.right_robust.normal == pytest.approx((0.0, -1.0), abs=ANGLE_TOL)
    assert est.front.distance == pytest.approx(3.0, abs=DIST_TOL)
    assert abs(abs(est.front.angle) - math.pi / 2) < 0.02
    assert est.free_ahead == pytest.approx(3.0, abs=0.05)


def test_feature_copies_the_line():
    line = Line(0.6, -0.8, 1.25, 42, -2.0, 3.0, 0.004)
    f = line_feature(line)
    assert f.normal == (0.6, -0.8)
    assert (f.distance, f.angle, f.inliers, f.along_min, f.along_max, f.rms_residual) == (
        1.25, line.angle, 42, -2.0, 3.0, 0.004)
    assert line_feature(None) is None


def test_estimate_free_ahead_is_the_wall_ahead():
    walls = [side_wall(1.0, 0.0, -1)[0], _front_wall(3.0)]
    est = estimate(0.0, ANGLES, cast(walls, noise=0.0), PARAMS)
    assert est.free_ahead == pytest.approx(3.0, abs=1e-9)


@pytest.mark.parametrize("sign", [1, -1])
def test_estimate_free_ahead_ignores_a_cone_just_outside_the_lane(sign):
    half, radius = PARAMS.free_ahead_half_width, 0.15
    walls = [side_wall(1.0, 0.0, -1)[0], _front_wall(3.0)]
    outside = (1.5, sign * (half + radius + 0.01), radius)  # nearest point 1 cm outside the lane
    ranges = cast(walls, [outside], noise=0.0)
    assert np.nanmin(ranges[np.abs(ANGLES) < 0.5]) < 1.6  # the cone is in the scan
    assert estimate(0.0, ANGLES, ranges, PARAMS).free_ahead == pytest.approx(3.0, abs=1e-9)
    inside = (1.5, sign * (half + radius - 0.03), radius)  # 3 cm into the lane: it counts
    blocked = estimate(0.0, ANGLES, cast(walls, [inside], noise=0.0), PARAMS).free_ahead
    assert 1.35 < blocked < 1.5 + 1e-9


def test_estimate_free_ahead_none_when_the_lane_is_empty():
    walls = [side_wall(1.0, 0.0, -1)[0], side_wall(1.0, 0.0, 1)[0]]
    est = estimate(0.0, ANGLES, cast(walls, noise=0.0), PARAMS)
    assert est.free_ahead is None
    assert est.front is None


def test_estimate_all_nan_has_no_robust_fields():
    est = estimate(0.0, ANGLES, np.full(ANGLES.shape, np.nan), PARAMS)
    assert est.left_robust is None and est.right_robust is None and est.front is None
    assert est.free_ahead is None


# ----------------------------------------------------------------------- cost


def test_fit_side_runs_many_times_and_is_deterministic():
    """Not a timing test: 200 fits of one noisy scan with outliers all run and all agree."""
    walls = [side_wall(1.0, 0.1, -1)[0], side_wall(1.4, 0.1, 1)[0], _front_wall(4.0)]
    ranges = cast(walls, [(1.0, -0.5, 0.15)], seed=41)
    first = fit_side(ANGLES, ranges, -1, PARAMS)
    assert first is not None and first.c == pytest.approx(1.0, abs=DIST_TOL)
    results = [fit_side(ANGLES, ranges, -1, PARAMS) for _ in range(200)]
    assert all(r == first for r in results)
