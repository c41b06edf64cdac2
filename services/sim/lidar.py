"""Simulated 2-D LiDAR: ray casting in the world, then (each off unless its
lidar.yaml figure is set) mixed pixels at depth edges and lost returns at
grazing incidence (`lidar_artifacts`), Gaussian range noise and the sensor's
range resolution; no return beyond range_max (reported as inf).
Also the noise-free measures the run metrics need."""
from __future__ import annotations

from typing import Callable

import numpy as np

from runtime.params import LidarParams
from runtime.scan_geometry import BeamFan, scan_points
from services.sim.geometry import Pose
from services.sim.lidar_artifacts import incidence, lost_returns, mixed_pixels
from services.sim.world import WorldView

SWEEP_GROUP_S = 0.001  # s of a sweep cast from one pose: 57 beams of the UST-10LX's 17.4 us each
MIT_BOX_AHEAD_M = 1.5  # the MIT wall_follower test scores beams with 0 < x < 1.5 m in the laser frame


class Lidar:
    """The simulated LiDAR, mounted `mount_x` m ahead of the rear axle: casts its beams in a world and measures them as
    the sensor would, its randomness drawn from `rng`."""

    def __init__(self, params: LidarParams, mount_x: float, rng: np.random.Generator) -> None:
        self.params = params
        self.mount_x = mount_x
        self.rng = rng
        self.beam_angles = params.beam_angles
        self.fan = BeamFan(self.beam_angles)
        self._half_fans: dict[int, tuple[BeamFan, BeamFan]] = {}  # fan_beams -> (left, right) for wall_distances
        # A sweep is cast in groups of beams taken within SWEEP_GROUP_S of each other, each group from the
        # pose at its middle beam's time: at 4 m/s a beam is then at most 2 mm from where it was taken.
        per_group = max(1, int(SWEEP_GROUP_S / params.time_increment)) if params.sweep else params.beams
        self._sweep_groups = [(i, min(i + per_group, params.beams)) for i in range(0, params.beams, per_group)]
        self._sweep_fans = [BeamFan(self.beam_angles[i:j]) for i, j in self._sweep_groups]

    def origin(self, pose: Pose) -> tuple[float, float]:
        """Where the LiDAR is when the rear axle is at `pose`."""
        return pose.x + self.mount_x * np.cos(pose.yaw), pose.y + self.mount_x * np.sin(pose.yaw)

    def true_ranges(self, world: WorldView, pose: Pose) -> np.ndarray:
        """The noise-free range of every beam from `pose` (inf: nothing within range_max)."""
        return world.cast_fan(self.origin(pose), pose.yaw, self.fan, self.params.range_max)

    def swept_ranges(self, world: WorldView, pose_at: Callable[[float], Pose], start: float) -> np.ndarray:
        """True ranges of a sweep begun at `start`: beam i taken at start + i * time_increment, from the
        pose `pose_at` gives for that time, as a spinning head takes them while the car moves."""
        out = np.empty(self.params.beams)
        for (i, j), fan in zip(self._sweep_groups, self._sweep_fans):
            pose = pose_at(start + (i + j - 1) / 2 * self.params.time_increment)
            out[i:j] = world.cast_fan(self.origin(pose), pose.yaw, fan, self.params.range_max)
        return out

    def measure(self, true_ranges: np.ndarray) -> np.ndarray:
        """What the sensor reports for these true ranges (no return: inf)."""
        p = self.params
        ranges = true_ranges
        if p.mixed_pixel_probability > 0:
            ranges = mixed_pixels(ranges, self.rng, p.edge_jump, p.mixed_pixel_probability)
        if p.dropout > 0 or p.grazing_dropout > 0:
            lost = lost_returns(true_ranges, incidence(true_ranges, p.angle_increment), self.rng, p.dropout,
                                p.grazing_start, p.grazing_dropout)
            ranges = np.where(lost, np.inf, ranges)
        if p.noise_std > 0:
            ranges = ranges + self.rng.normal(0.0, p.noise_std, ranges.shape)
        if p.range_resolution > 0:
            ranges = np.round(ranges / p.range_resolution) * p.range_resolution
        ranges[ranges > p.range_max] = np.inf
        return np.maximum(ranges, 0.0)

    def scan(self, world: WorldView, pose: Pose) -> np.ndarray:
        """A measured scan from `pose`, all beams from that one pose."""
        return self.measure(self.true_ranges(world, pose))

    def wall_distances(self, world: WorldView, pose: Pose, fan_beams: int) -> tuple[float | None, float | None]:
        """True distance from the LiDAR to the nearest wall in the left and the
        right half-plane of the laser frame (walls only: obstacles are not
        walls), noise-free; None if no wall within range_max."""
        if fan_beams not in self._half_fans:
            half = np.linspace(0.0, np.pi, fan_beams)
            self._half_fans[fan_beams] = BeamFan(half), BeamFan(-half)
        left_fan, right_fan = self._half_fans[fan_beams]
        origin, limit = self.origin(pose), self.params.range_max
        left = world.cast_fan(origin, pose.yaw, left_fan, limit, include_obstacles=False).min()
        right = world.cast_fan(origin, pose.yaw, right_fan, limit, include_obstacles=False).min()
        return (float(left) if left <= limit else None), (float(right) if right <= limit else None)

    def mit_mean_abs_y(self, true_ranges: np.ndarray) -> tuple[float | None, float | None]:
        """Per side, the mean |y| of the noise-free beams with side*y > 0 and
        0 < x < 1.5 m in the laser frame: the MIT wall_follower test's measure."""
        finite = np.isfinite(true_ranges)
        x, y = scan_points(self.beam_angles, true_ranges)
        x, y = np.where(finite, x, np.nan), np.where(finite, y, np.nan)
        ahead = finite & (x > 0) & (x < MIT_BOX_AHEAD_M)
        out = []
        for side in (1, -1):
            use = ahead & (side * y > 0)
            out.append(float(np.abs(y[use]).mean()) if use.any() else None)
        return out[0], out[1]
