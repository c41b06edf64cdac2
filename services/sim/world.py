"""The world the car drives in: a static map (exact wall segments, or an
occupancy grid loaded from a map file) plus round obstacles that can be added
and removed at run time."""
from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from runtime.scan_geometry import BeamFan
from services.sim.geometry import (
    Footprint,
    Pose,
    cast_circles,
    cast_segments,
    circles_clearance,
    circles_contact,
    segments_contact,
)
from services.sim.grid import GridMap


def nearer(ranges: np.ndarray, hits: np.ndarray, max_range: float) -> np.ndarray:
    """`ranges`, shortened to `hits` (another layer's ranges along the same beams) where those are
    nearer and within `max_range`."""
    hits[hits > max_range] = np.inf
    return np.minimum(ranges, hits)


class SegmentMap:
    """A static map of exact wall segments (rows x0, y0, x1, y1, m)."""

    def __init__(self, walls: np.ndarray | list) -> None:
        self.walls = np.asarray(walls, dtype=float).reshape(-1, 4)

    def cast(self, origin: tuple[float, float], angles: np.ndarray, max_range: float) -> np.ndarray:
        """Range along each world angle from `origin` to the first wall; inf if none within `max_range`."""
        ranges = cast_segments(origin, angles, self.walls)
        ranges[ranges > max_range] = np.inf
        return ranges

    def cast_fan(self, origin: tuple[float, float], yaw: float, fan: BeamFan, max_range: float) -> np.ndarray:
        """`cast` along the beams of `fan` turned by `yaw`."""
        return self.cast(origin, fan.at(yaw), max_range)

    def contact(self, pose: Pose, fp: Footprint) -> tuple[float, float] | None:
        """A world point where the footprint at `pose` touches a wall; None if none."""
        return segments_contact(self.walls, pose, fp)


StaticMap = SegmentMap | GridMap


class World:
    """The static map (segments or a grid) and the round obstacles, added and removed at run time: what the car's rays
    and footprint meet."""

    def __init__(self, static: StaticMap | np.ndarray | list, obstacles: np.ndarray | list | tuple = ()) -> None:
        self.static: StaticMap = static if isinstance(static, (SegmentMap, GridMap)) else SegmentMap(static)
        self._obstacles: dict[int, tuple[float, float, float]] = {}
        self._next_id = 0
        self._array = np.zeros((0, 3))
        for x, y, r in np.asarray(obstacles, dtype=float).reshape(-1, 3):
            self.add_obstacle(x, y, r)

    @property
    def walls(self) -> np.ndarray:
        """The map's wall segments (none for a grid map)."""
        return self.static.walls if isinstance(self.static, SegmentMap) else np.zeros((0, 4))

    @property
    def obstacles(self) -> np.ndarray:
        """(M, 3): x, y, radius of every obstacle, in id order."""
        return self._array

    def obstacle_items(self) -> list[tuple[int, float, float, float]]:
        """(id, x, y, radius) of every obstacle, in id order."""
        return [(i, *o) for i, o in self._obstacles.items()]

    def add_obstacle(self, x: float, y: float, radius: float) -> int:
        """Add a round obstacle; its id. ValueError for a position not finite or a radius not positive."""
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"obstacle position must be finite, got ({x}, {y})")
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"obstacle radius must be positive, got {radius}")
        obstacle_id = self._next_id
        self._next_id += 1
        self._obstacles[obstacle_id] = (float(x), float(y), float(radius))
        self._refresh()
        return obstacle_id

    def remove_obstacle(self, obstacle_id: int) -> None:
        """Remove obstacle `obstacle_id`; KeyError if there is none."""
        if obstacle_id not in self._obstacles:
            raise KeyError(f"no obstacle with id {obstacle_id}; ids: {sorted(self._obstacles)}")
        del self._obstacles[obstacle_id]
        self._refresh()

    def _refresh(self) -> None:
        self._array = np.array(list(self._obstacles.values()), dtype=float).reshape(-1, 3)

    def cast(self, origin: tuple[float, float], angles: np.ndarray, max_range: float = math.inf,
             include_obstacles: bool = True) -> np.ndarray:
        """Range along each world angle from `origin` to the map or, with `include_obstacles`, an obstacle; inf if none
        within `max_range`."""
        ranges = self.static.cast(origin, angles, max_range)
        return self._nearer_obstacles(ranges, origin, angles, max_range) if include_obstacles else ranges

    def cast_fan(self, origin: tuple[float, float], yaw: float, fan: BeamFan, max_range: float = math.inf,
                 include_obstacles: bool = True) -> np.ndarray:
        """`cast` along the beams of `fan` turned by `yaw`: a grid map turns the fan's cos/sin table."""
        ranges = self.static.cast_fan(origin, yaw, fan, max_range)
        return self._nearer_obstacles(ranges, origin, fan.at(yaw), max_range) if include_obstacles else ranges

    def _nearer_obstacles(self, ranges: np.ndarray, origin: tuple[float, float], angles: np.ndarray,
                          max_range: float) -> np.ndarray:
        """`ranges`, shortened where an obstacle is nearer along the beam."""
        if not len(self._array):
            return ranges
        return nearer(ranges, cast_circles(origin, angles, self._array), max_range)

    def contact(self, pose: Pose, fp: Footprint) -> tuple[float, float] | None:
        """A world point where the footprint at `pose` touches the map or an obstacle; None if none."""
        return self.static.contact(pose, fp) or circles_contact(self._array, pose, fp)

    def obstacle_clearance(self, pose: Pose, fp: Footprint) -> float | None:
        """Smallest gap between the footprint at `pose` and an obstacle's surface (<= 0: touching); None without
        obstacles."""
        return circles_clearance(self._array, pose, fp)


class WorldView(Protocol):
    """What a simulated car meets and changes: a World, or a fleet car's view of one (services/sim/fleet.py)."""

    def cast_fan(self, origin: tuple[float, float], yaw: float, fan: BeamFan, max_range: float = math.inf,
                 include_obstacles: bool = True) -> np.ndarray:
        """Range along each beam of `fan` turned by `yaw` (World.cast_fan)."""

    def contact(self, pose: Pose, fp: Footprint) -> tuple[float, float] | None:
        """Where the footprint at `pose` touches something; None if nowhere."""

    def obstacle_clearance(self, pose: Pose, fp: Footprint) -> float | None:
        """Smallest gap from the footprint at `pose` to an obstacle; None without obstacles."""

    def obstacle_items(self) -> list[tuple[int, float, float, float]]:
        """(id, x, y, radius) of every obstacle."""

    def add_obstacle(self, x: float, y: float, radius: float) -> int:
        """Add a round obstacle; its id."""

    def remove_obstacle(self, obstacle_id: int) -> None:
        """Remove an obstacle by id; KeyError if there is none."""
