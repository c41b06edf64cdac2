"""Unit tests of services/sim/lidar_artifacts.py and the realistic LiDAR
profile: incidence from the ranges, mixed pixels, lost returns; seeded."""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.params import LidarParams, load
from services.sim.geometry import Pose, cast_circles, cast_segments
from services.sim.lidar import Lidar
from services.sim.lidar_artifacts import incidence, lost_returns, mixed_pixels
from services.sim.world import World

IDEAL = load(LidarParams)
REAL = load(LidarParams, "realistic")
ANGLES = IDEAL.beam_angles


def wall_scan(distance: float = 1.0) -> np.ndarray:
    """A straight wall `distance` to the left of the LiDAR, along x."""
    return cast_segments((0.0, 0.0), ANGLES, np.array([[-50.0, distance, 50.0, distance]]))


def test_incidence_of_a_wall_is_the_angle_from_its_normal():
    r = wall_scan(1.0)
    inc = incidence(r, IDEAL.angle_increment)
    at = lambda deg: int(np.argmin(np.abs(ANGLES - math.radians(deg))))  # noqa: E731
    assert inc[at(90)] == pytest.approx(0.0, abs=1e-3)  # straight at the wall
    assert inc[at(45)] == pytest.approx(math.radians(45), abs=1e-3)
    assert inc[at(10)] == pytest.approx(math.radians(80), abs=2e-3)  # nearly grazing
    assert inc[at(-90)] == pytest.approx(math.pi / 2)  # no return: undefined, treated as grazing


def test_grazing_beams_are_lost_far_more_often_than_square_ones():
    r = wall_scan(1.0)
    inc = incidence(r, IDEAL.angle_increment)
    rng = np.random.default_rng(0)
    lost = np.mean([lost_returns(r, inc, rng, REAL.dropout, REAL.grazing_start, REAL.grazing_dropout)
                    for _ in range(200)], axis=0)
    square = (inc < math.radians(30)) & np.isfinite(r)
    grazing = (inc > math.radians(85)) & np.isfinite(r)
    assert lost[square].mean() == pytest.approx(REAL.dropout, abs=0.005)
    assert lost[grazing].mean() > 0.5
    assert not lost[~np.isfinite(r)].any()  # no return already: nothing to lose


def test_mixed_pixels_blend_only_across_depth_edges():
    walls = np.array([[-50.0, -2.0, 50.0, -2.0]])
    cone = np.array([[1.0, -0.5, 0.2]])
    r = np.minimum(cast_segments((0.0, 0.0), ANGLES, walls), cast_circles((0.0, 0.0), ANGLES, cone))
    out = mixed_pixels(r, np.random.default_rng(1), REAL.edge_jump, 1.0)
    changed = np.flatnonzero(out != r)
    assert 1 <= len(changed) <= 4  # the cone's two edges against the wall behind it
    for i in changed:
        near = min(r[max(i - 1, 0)], r[min(i + 1, len(r) - 1)])
        assert near <= out[i] <= r[i]  # between the cone and the wall behind
    assert np.array_equal(mixed_pixels(r, np.random.default_rng(1), REAL.edge_jump, 0.0), r)


def test_realistic_scans_are_seeded_and_the_clean_model_is_unchanged():
    world = World(np.array([[-50.0, 1.0, 50.0, 1.0], [-50.0, -1.0, 50.0, -1.0]]), [(3.0, 0.0, 0.15)])
    pose = Pose(0.0, 0.0, 0.0)
    a = Lidar(REAL, 0.0, np.random.default_rng(7)).scan(world, pose)
    b = Lidar(REAL, 0.0, np.random.default_rng(7)).scan(world, pose)
    assert np.array_equal(a, b)
    lost = np.isinf(a) & np.isfinite(Lidar(IDEAL.model_copy(update={"noise_std": 0.0}), 0.0,
                                           np.random.default_rng(7)).scan(world, pose))
    assert lost.sum() > 10  # grazing beams along the corridor walls, and 1 % anywhere
    # the packaged (clean) model draws only its Gaussian noise: nothing lost
    clean = Lidar(IDEAL, 0.0, np.random.default_rng(7)).scan(world, pose)
    in_range = world.cast((0.0, 0.0), ANGLES, IDEAL.range_max)
    assert np.isfinite(clean).sum() == np.isfinite(in_range).sum()
