"""Simulated 2-D LiDAR: exact ray casting, Gaussian range noise, the
sensor's range resolution; no return beyond range_max (reported as inf)."""
from __future__ import annotations

import numpy as np

from racecar.params import LidarParams
from services.sim.geometry import Pose, World, cast


class Lidar:
    def __init__(self, params: LidarParams, mount_x: float, rng: np.random.Generator) -> None:
        self.params = params
        self.mount_x = mount_x
        self.rng = rng
        self.beam_angles = params.angle_min + params.angle_increment * np.arange(params.beams)

    def origin(self, pose: Pose) -> tuple[float, float]:
        return pose.x + self.mount_x * np.cos(pose.yaw), pose.y + self.mount_x * np.sin(pose.yaw)

    def scan(self, world: World, pose: Pose) -> np.ndarray:
        p = self.params
        ranges = cast(world, self.origin(pose), pose.yaw + self.beam_angles)
        if p.noise_std > 0:
            ranges = ranges + self.rng.normal(0.0, p.noise_std, ranges.shape)
        if p.range_resolution > 0:
            ranges = np.round(ranges / p.range_resolution) * p.range_resolution
        ranges[ranges > p.range_max] = np.inf
        return np.maximum(ranges, 0.0)

    def wall_distances(self, world: World, pose: Pose, fan_beams: int) -> tuple[float | None, float | None]:
        """True distance from the LiDAR to the nearest wall in the left and the
        right half-plane of the laser frame (walls only: obstacles are not
        walls), noise-free; None if no wall within range_max."""
        half = np.linspace(0.0, np.pi, fan_beams)
        origin = self.origin(pose)
        left = cast(world, origin, pose.yaw + half, include_obstacles=False).min()
        right = cast(world, origin, pose.yaw - half, include_obstacles=False).min()
        limit = self.params.range_max
        return (float(left) if left <= limit else None), (float(right) if right <= limit else None)
