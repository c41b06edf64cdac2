"""The compiled kernels of services/perception/kernels.py against plain numpy
statements of the same maths (the vectorised implementation they replaced),
on scans of random rooms: the same lines, inliers, openings and nearest
returns, so compiling changed the speed and nothing else. The fits are read
from perception's one compiled call per scan (services/perception/features.py),
so these check that call too."""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.params import CarParams, LidarParams, PerceptionParams, load
from runtime.scan_geometry import BeamFan
from schemas import LaserScan, Odometry, decode, encode
from services.perception import beams, kernels, local_map_kernels
from services.perception.beams import Beams
from services.perception.estimate import ScanPerception, estimate, warm_up
from services.perception.features import fit_front, fit_side, fit_wall
from services.perception.openings import DEPTH_PERCENTILE, opening
from services.perception.robust_fit import side_window
from services.perception.wall_fit import window
from services.sim.geometry import cast_segments

PARAMS = load(PerceptionParams)
LIDAR = load(LidarParams)
CAR = load(CarParams)
ANGLES = LIDAR.beam_angles
ROOMS = 40  # random rooms, each a scan
NOISE_M = 0.01  # the UST-10LX's range noise
CLOSE = 1e-9  # m, rad: float rounding between the two formulations


def room(seed: int) -> np.ndarray:
    """A scan from the origin of a random room: two side walls at random distances and angles,
    a wall ahead, random gaps in them (doorways), a few posts as short segments; NaN no return."""
    rng = np.random.default_rng(seed)
    walls = []
    for side in (1, -1):
        d, a = rng.uniform(0.4, 2.5), rng.uniform(-0.4, 0.4)
        ux, uy = math.cos(a), math.sin(a)
        nx, ny = -uy * side, ux * side
        gap_start, gap = rng.uniform(-1.0, 6.0), rng.uniform(0.0, 1.5)
        for s0, s1 in ((-10.0, gap_start), (gap_start + gap, 12.0)):
            walls.append([nx * d + ux * s0, ny * d + uy * s0, nx * d + ux * s1, ny * d + uy * s1])
    ahead = rng.uniform(1.0, 9.0)
    walls.append([ahead, -5.0, ahead + rng.uniform(-1.0, 1.0), 5.0])
    for _ in range(rng.integers(0, 4)):
        x, y = rng.uniform(0.5, 6.0), rng.uniform(-2.0, 2.0)
        walls.append([x, y, x + 0.05, y + 0.05])
    ranges = cast_segments((0.0, 0.0), ANGLES, np.array(walls)) + rng.normal(0.0, NOISE_M, len(ANGLES))
    ranges[rng.random(len(ANGLES)) < 0.05] = np.nan  # lost returns
    return np.where(np.isfinite(ranges) & (ranges <= LIDAR.range_max), ranges, np.nan)


SCANS = [room(seed) for seed in range(ROOMS)]


# ------------------------------------------------- the numpy formulations
def numpy_points(ranges, lo, hi, max_range):
    use = (ANGLES >= lo) & (ANGLES <= hi) & ~np.isnan(ranges) & (ranges <= max_range)
    return np.column_stack([ranges[use] * np.cos(ANGLES[use]), ranges[use] * np.sin(ANGLES[use])])


def numpy_ransac(pts, along):
    """(nx, ny, c, inliers, along_min, along_max, rms) or None, by one broadcast of every hypothesis."""
    p = PARAMS
    n = len(pts)
    if n < p.min_points:
        return None
    gap = max(2, min(p.ransac_pair_gap, n // 2))
    a, b = pts[:-gap:p.ransac_stride], pts[gap::p.ransac_stride]
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    ok = length > kernels.MIN_PAIR_LENGTH_M
    a, d, length = a[ok], d[ok], length[ok]
    normals = np.column_stack([-d[:, 1], d[:, 0]]) / length[:, None]
    limit = math.sin(p.max_side_angle)
    keep = np.abs(normals[:, 0]) <= limit if along else np.abs(normals[:, 0]) > limit
    if not keep.any():
        return None
    normals, offsets = normals[keep], np.einsum("ij,ij->i", normals[keep], a[keep])
    sample = pts[::p.ransac_stride]
    score = (np.abs(sample @ normals.T - offsets) < p.inlier_distance).sum(axis=0)
    best = int(np.argmax(score))
    inliers = pts[np.abs(pts @ normals[best] - offsets[best]) < p.inlier_distance]
    t = np.array([-normals[best][1], normals[best][0]])
    order = np.argsort(inliers @ t, kind="stable")
    runs = np.split(order, np.flatnonzero(np.diff((inliers @ t)[order]) > p.segment_gap) + 1)
    inliers = inliers[max(runs, key=len)]
    if len(inliers) < p.min_points:
        return None
    centre = inliers.mean(axis=0)
    nx, ny = np.linalg.svd(inliers - centre)[2][1]
    c = nx * centre[0] + ny * centre[1]
    if c < 0:
        nx, ny, c = -nx, -ny, -c
    residual = inliers @ np.array([nx, ny]) - c
    extent = inliers @ np.array([-ny, nx])
    return nx, ny, c, len(inliers), extent.min(), extent.max(), np.sqrt(np.mean(residual**2))


def same_line(line, expected):
    if expected is None:
        assert line is None
        return
    assert line is not None
    nx, ny, c, inliers, along_min, along_max, rms = expected
    assert line.inliers == inliers
    for got, want in ((line.nx, nx), (line.ny, ny), (line.c, c), (line.along_min, along_min),
                      (line.along_max, along_max), (line.rms, rms)):
        assert got == pytest.approx(want, abs=CLOSE)


# ----------------------------------------------------------------- tests
@pytest.mark.parametrize("side", [1, -1])
def test_side_lines_are_the_broadcast_ransac_s(side):
    lo, hi = side_window(side, PARAMS)
    for ranges in SCANS:
        same_line(fit_side(ANGLES, ranges, side, PARAMS),
                  numpy_ransac(numpy_points(ranges, lo, hi, PARAMS.robust_max_range), along=True))


def test_front_lines_are_the_broadcast_ransac_s():
    half = PARAMS.robust_front_half_angle
    found = 0
    for ranges in SCANS:
        expected = numpy_ransac(numpy_points(ranges, -half, half, PARAMS.robust_front_range), along=False)
        same_line(fit_front(ANGLES, ranges, PARAMS), expected)
        found += expected is not None
    assert found > ROOMS // 2  # the rooms do have walls ahead: the comparison is not of two Nones


@pytest.mark.parametrize("side", [1, -1])
def test_seed_fits_are_polyfit_s(side):
    lo, hi = window(side, PARAMS)
    for ranges in SCANS:
        pts = numpy_points(ranges, lo, hi, PARAMS.max_fit_range)
        wall = fit_wall(ANGLES, ranges, side, PARAMS)
        if len(pts) < PARAMS.min_points:
            assert wall is None
            continue
        slope, intercept = np.polyfit(pts[:, 0], pts[:, 1], 1)
        residual = pts[:, 1] - (slope * pts[:, 0] + intercept)
        assert wall.slope == pytest.approx(slope, abs=1e-7)
        assert wall.intercept == pytest.approx(intercept, abs=1e-7)
        assert wall.points == len(pts)
        assert wall.rms_residual == pytest.approx(np.sqrt(np.mean(residual**2)), abs=1e-7)


def test_openings_are_the_numpy_statement_s():
    """Past each robust side wall's end: the far side and the depth percentile of the beams seen
    through, from the kernel and as the estimate reports it."""
    p, checked = PARAMS, 0
    for ranges in SCANS:
        beams = Beams.of(ANGLES, ranges)
        reported = estimate(0.0, ANGLES, ranges, p)
        for side in (1, -1):
            line = fit_side(ANGLES, ranges, side, p)
            if line is None:
                continue
            t = np.array([-line.ny, line.nx]) * (1.0 if -line.ny >= 0 else -1.0)
            end = line.along_max if -line.ny >= 0 else -line.along_min
            valid = ~np.isnan(ranges)
            x, y = beams.x[valid], beams.y[valid]
            along, behind = x * t[0] + y * t[1], x * line.nx + y * line.ny - line.c
            limit = end + p.opening_check_length
            resumes = along[(np.abs(behind) <= p.opening_tolerance) & (along > end + p.opening_step)
                            & (along < limit)]
            far_side = resumes.min() if len(resumes) else limit
            crossing = along * line.c / np.maximum(behind + line.c, 1e-9)
            through = (behind > p.opening_tolerance) & (crossing > end) & (crossing < far_side)
            seen, got_far, depth = kernels.opening_past(
                beams.ranges, beams.x, beams.y, line.nx, line.ny, line.c, t[0], t[1], end, p.opening_tolerance,
                p.opening_step, p.opening_check_length, DEPTH_PERCENTILE)
            assert seen == bool(through.any())
            wall = reported.robust(side)
            if seen:
                checked += 1
                assert got_far == pytest.approx(far_side, abs=CLOSE)
                assert depth == pytest.approx(np.percentile(behind[through], DEPTH_PERCENTILE), abs=CLOSE)
                expected = opening(end, far_side, np.percentile(behind[through], DEPTH_PERCENTILE))
                assert wall.opening.start == expected.start and wall.opening.width == pytest.approx(expected.width)
                assert wall.opening.depth == pytest.approx(expected.depth)
            else:
                assert wall.opening is None
    assert checked > 0  # the rooms' doorways do show openings


def test_nearest_returns_are_the_numpy_statement_s():
    half = PARAMS.front_half_angle
    for ranges in SCANS:
        got = estimate(0.0, ANGLES, ranges, PARAMS)
        inside = (ANGLES >= -half) & (ANGLES <= half) & ~np.isnan(ranges)
        assert got.front_min_range == (float(ranges[inside].min()) if inside.any() else None)
        x, y = ranges * np.cos(ANGLES), ranges * np.sin(ANGLES)
        lane = ~np.isnan(ranges) & (x > 0) & (np.abs(y) <= PARAMS.free_ahead_half_width)
        assert got.free_ahead == pytest.approx(float(x[lane].min()) if lane.any() else None, abs=CLOSE)



def test_after_the_warm_up_a_scan_off_the_wire_compiles_nothing_more():
    """The node's warm-up covers the kinds of array a real scan brings (a read-only array would
    be another numba signature, compiled on the first slow scan: the dead end's failure)."""
    warm_up(PARAMS, CAR)

    def signatures() -> dict[str, int]:
        return {f"{m.__name__}.{name}": len(fn.signatures) for m in (beams, kernels, local_map_kernels)
                for name, fn in vars(m).items() if hasattr(fn, "signatures")}

    before = signatures()
    scan = LaserScan(stamp=1.0, angle_min=LIDAR.angle_min, angle_max=float(ANGLES[-1]),
                     angle_increment=LIDAR.angle_increment, scan_time=1.0 / LIDAR.rate_hz,
                     range_min=LIDAR.range_min, range_max=LIDAR.range_max,
                     ranges=[None if np.isnan(r) else float(r) for r in SCANS[0]])
    at_rest = Odometry(stamp=1.0, speed=0.0, steering_angle=0.0)
    ScanPerception(PARAMS, CAR).on_scan(decode(LaserScan, encode(scan)), at_rest)
    assert signatures() == before


@pytest.mark.parametrize("wire", ["binary", "json"])
def test_a_scans_beams_in_one_pass_are_its_masked_ranges_and_their_points(wire):
    """Beams.of_scan (one compiled pass) against LaserScan.ranges_array and BeamFan.points: the same
    ranges, NaN where a return is missing, infinite, NaN or outside [range_min, range_max]."""
    rng = np.random.default_rng(7)
    raw = rng.uniform(0.0, 1.2 * LIDAR.range_max, len(ANGLES))
    raw[::50], raw[5::50], raw[9::50] = np.inf, np.nan, LIDAR.range_min / 2
    raw[1], raw[2] = 1.5 * LIDAR.range_min, LIDAR.range_max  # near and at a bound: valid returns
    scan = LaserScan(stamp=1.0, angle_min=LIDAR.angle_min, angle_max=float(ANGLES[-1]),
                     angle_increment=LIDAR.angle_increment, scan_time=1.0 / LIDAR.rate_hz,
                     range_min=LIDAR.range_min, range_max=LIDAR.range_max,
                     ranges=[None if np.isnan(r) else float(np.float32(r)) for r in raw])
    payload = encode(scan) if wire == "binary" else scan.model_dump_json().encode()
    received = decode(LaserScan, payload)
    fan = BeamFan(ANGLES)
    one_pass = Beams.of_scan(fan, received)
    expected = Beams.on(fan, received.ranges_array())
    for got, want in ((one_pass.ranges, expected.ranges), (one_pass.x, expected.x), (one_pass.y, expected.y)):
        np.testing.assert_array_equal(got, want)  # NaN where the other has NaN, the rest bit for bit
    assert np.isnan(one_pass.ranges).sum() > 3 * len(ANGLES) // 50  # the masked beams are there
    assert one_pass.ranges[1] == np.float32(1.5 * LIDAR.range_min) and one_pass.ranges[2] == LIDAR.range_max
