"""Unit tests of what safety computes once per scan geometry (services/safety/beams.py) and of the
swept footprint's pruning (services/safety/predictive.py): the same answers as computing it all anew."""
from __future__ import annotations

import numpy as np
import pytest

from runtime.frames import to_frame
from runtime.params import CarParams, LidarParams, load
from runtime.scan_geometry import BeamFan, ScanAngles
from runtime.swept import swept_contact
from schemas import LaserScan
from services.safety.beams import PerBeams

CAR = load(CarParams)
LIDAR = load(LidarParams)
STEP_M = 0.02
SCENES = 300


def scan(angle_min: float = LIDAR.angle_min, beams: int = LIDAR.beams) -> LaserScan:
    return LaserScan(stamp=0.0, angle_min=angle_min, angle_max=angle_min + LIDAR.angle_increment * (beams - 1),
                     angle_increment=LIDAR.angle_increment, scan_time=0.025, range_min=LIDAR.range_min,
                     range_max=LIDAR.range_max, ranges=[1.0] * beams)


def test_scan_angles_are_the_scans_own_read_only_and_kept_while_the_geometry_stays():
    angles = ScanAngles()
    first = angles.of(scan())
    np.testing.assert_array_equal(first, scan().angles())
    assert not first.flags.writeable
    assert angles.of(scan()) is first  # another scan of the same scanner: the same array
    other = angles.of(scan(angle_min=-1.0, beams=9))
    assert other is not first and len(other) == 9


def test_per_beams_builds_again_only_for_other_angles():
    built = []
    trig = PerBeams(lambda a: built.append(a) or BeamFan(a))
    angles = ScanAngles().of(scan())
    np.testing.assert_array_equal(trig.of(angles).cos, np.cos(angles))
    trig.of(angles)
    trig.of(angles.copy())  # equal values, another array: compared, not rebuilt
    assert len(built) == 1
    np.testing.assert_array_equal(trig.of(angles[::2]).sin, np.sin(angles[::2]))
    assert len(built) == 2


def every_point_against_every_pose(points, curvature, max_distance, step):
    """The first contact of the sweep with no point left out (straight or constant-curvature path)."""
    back, front, half = -CAR.rear_axle_to_back, CAR.rear_axle_to_front, CAR.width / 2
    s = np.arange(0.0, max_distance + step, step)
    kappa = np.full_like(s, curvature)
    yaw = np.concatenate([[0.0], np.cumsum(kappa[:-1] * step)])
    px = np.concatenate([[0.0], np.cumsum(np.cos(yaw[:-1] + kappa[:-1] * step / 2) * step)])
    py = np.concatenate([[0.0], np.cumsum(np.sin(yaw[:-1] + kappa[:-1] * step / 2) * step)])
    reach = max_distance + np.hypot(front, half)
    near = points[np.hypot(points[:, 0], points[:, 1]) <= reach]
    if len(near) == 0:
        return None
    bx, by = to_frame(near[:, 0][None, :], near[:, 1][None, :], px[:, None], py[:, None], yaw[:, None])
    hit = np.flatnonzero(((bx >= back) & (bx <= front) & (np.abs(by) <= half)).any(axis=1))
    return float(s[hit[0]]) if len(hit) else None


@pytest.mark.parametrize("seed", range(3))
def test_the_pruned_sweep_finds_the_contact_testing_every_point_finds(seed):
    rng = np.random.default_rng(seed)
    contacts = 0
    for _ in range(SCENES):
        points = rng.uniform(-2.0, 5.0, (int(rng.integers(1, 300)), 2))
        curvature, max_distance = rng.uniform(-1.5, 1.5), rng.uniform(0.2, 4.0)
        expected = every_point_against_every_pose(points, curvature, max_distance, STEP_M)
        assert swept_contact(points, curvature, CAR, max_distance, STEP_M) == expected
        contacts += expected is not None
    assert 0 < contacts < SCENES  # both kinds of scene were met
