"""Several cars in one world, as f1tenth_gym's `num_agents`: each car a Simulator of its own (its
actuators, dynamics, LiDAR, watchdog) whose view of the world is the shared map and obstacles plus
every other car's body, so its LiDAR sees the others and it collides with them.

A step is order-free: every car steps against the others' bodies as they were at the start of the
step, then each pair is checked where both ended, so the names' order changes nothing."""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from runtime.frames import from_frame
from runtime.params import CarParams, LidarParams
from runtime.scan_geometry import BeamFan
from services.sim.geometry import Footprint, Pose, cast_segments, segments_contact
from services.sim.simulator import Simulator
from services.sim.world import World, nearer


def body_edges(pose: Pose, fp: Footprint) -> np.ndarray:
    """(4, 4): the footprint's four edges in the world, x0 y0 x1 y1 each, as wall segments."""
    bx = np.array([fp.back, fp.front, fp.front, fp.back])
    by = np.array([-fp.half_width, -fp.half_width, fp.half_width, fp.half_width])
    x, y = from_frame(bx, by, pose.x, pose.y, pose.yaw)
    return np.column_stack([x, y, np.roll(x, -1), np.roll(y, -1)])


def _point_to_segments(px: float, py: float, segments: np.ndarray) -> float:
    ax, ay, bx, by = segments.T
    ex, ey = bx - ax, by - ay
    u = np.clip(((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey), 0.0, 1.0)
    return float(np.hypot(px - (ax + u * ex), py - (ay + u * ey)).min())


def footprint_gap(a: Pose, fp_a: Footprint, b: Pose, fp_b: Footprint) -> float:
    """Distance between two cars' bodies: 0 when they touch or overlap."""
    edges_a, edges_b = body_edges(a, fp_a), body_edges(b, fp_b)
    if segments_contact(edges_b, a, fp_a) is not None or segments_contact(edges_a, b, fp_b) is not None:
        return 0.0
    # Two disjoint convex polygons are nearest at a corner of one against an edge of the other.
    return min(min(_point_to_segments(x, y, edges_b) for x, y in edges_a[:, :2]),
               min(_point_to_segments(x, y, edges_a) for x, y in edges_b[:, :2]))


class CarView:
    """What one car's sensors and bumpers meet: the shared world, and the other cars' bodies as moving
    obstacles (seen by the LiDAR, not walls: a wall distance ignores them, as it ignores cones)."""

    def __init__(self, world: World) -> None:
        self.shared = world
        self.others = np.zeros((0, 4))  # the other cars' body edges, set by the fleet before each step

    def __getattr__(self, name: str):  # obstacles, walls, add/remove_obstacle: the shared world's
        return getattr(self.shared, name)

    def _nearer_cars(self, ranges: np.ndarray, origin: tuple[float, float], angles: np.ndarray,
                     max_range: float) -> np.ndarray:
        if not len(self.others):
            return ranges
        return nearer(ranges, cast_segments(origin, angles, self.others), max_range)

    def cast(self, origin: tuple[float, float], angles: np.ndarray, max_range: float = math.inf,
             include_obstacles: bool = True) -> np.ndarray:
        """The shared world's `cast`, shortened where another car's body is nearer (when obstacles count)."""
        ranges = self.shared.cast(origin, angles, max_range, include_obstacles)
        return self._nearer_cars(ranges, origin, angles, max_range) if include_obstacles else ranges

    def cast_fan(self, origin: tuple[float, float], yaw: float, fan: BeamFan, max_range: float = math.inf,
                 include_obstacles: bool = True) -> np.ndarray:
        """The shared world's `cast_fan`, shortened where another car's body is nearer (when obstacles count)."""
        ranges = self.shared.cast_fan(origin, yaw, fan, max_range, include_obstacles)
        return self._nearer_cars(ranges, origin, fan.at(yaw), max_range) if include_obstacles else ranges

    def contact(self, pose: Pose, fp: Footprint) -> tuple[float, float] | None:
        """Contact with the shared world's map and obstacles only: the fleet checks the cars against each other."""
        return self.shared.contact(pose, fp)  # another car's: the fleet's check, once every car has stepped

    def obstacle_clearance(self, pose: Pose, fp: Footprint) -> float | None:
        """The shared world's obstacle clearance (the other cars do not count)."""
        return self.shared.obstacle_clearance(pose, fp)


@dataclass(frozen=True)
class CarSpec:
    """A car of a fleet: its name (its keys' prefix), its car and LiDAR parameters, and its start (rear axle)."""

    name: str
    car: CarParams
    lidar: LidarParams
    start: Pose


@dataclass(frozen=True)
class Contact:
    """Two cars coming into touch: the sim time, their names in order, and the point of contact (m)."""

    time: float
    cars: tuple[str, str]  # in name order
    point: tuple[float, float]


class Fleet:
    """Several cars in one world, each a Simulator whose LiDAR sees the others' bodies; stepped together, with every
    contact and each pair's closest approach kept."""

    def __init__(self, world: World, cars: list[CarSpec], seed: int = 0) -> None:
        names = [c.name for c in cars]
        if not names or len(set(names)) != len(names):
            raise ValueError(f"a fleet needs cars with distinct names, got {names}")
        self.world = world
        # Each car's LiDAR noise from its own stream, by name, so adding a car changes no other's draws.
        self.cars: dict[str, Simulator] = {}
        self._views: dict[str, CarView] = {}  # each car's world, whose `others` the fleet sets
        for c in cars:
            view = self._views[c.name] = CarView(world)
            try:
                self.cars[c.name] = Simulator(view, c.car, c.lidar, c.start,
                                              seed=seed + sorted(names).index(c.name))
            except ValueError as exc:
                raise ValueError(f"car {c.name}: {exc}") from None
        self.contacts: list[Contact] = []  # each pair's every coming into touch, in time order
        self._touching: set[tuple[str, str]] = set()
        self.closest: dict[tuple[str, str], float] = {}
        for a, b in self.pairs():
            gap = self.gap(a, b)
            if gap <= 0.0:
                raise ValueError(f"cars {a} and {b} overlap at the start")
            self.closest[(a, b)] = gap
        self._share_bodies()

    def pairs(self) -> list[tuple[str, str]]:
        """Every pair of cars' names, each pair in name order."""
        return list(itertools.combinations(sorted(self.cars), 2))

    def gap(self, a: str, b: str) -> float:
        """Distance between the bodies of cars `a` and `b` now, m (0: touching)."""
        sa, sb = self.cars[a], self.cars[b]
        return footprint_gap(sa.truth.pose, sa.footprint, sb.truth.pose, sb.footprint)

    def _share_bodies(self) -> None:
        edges = {name: body_edges(sim.truth.pose, sim.footprint) for name, sim in self.cars.items()}
        for name in self.cars:
            others = [edges[other] for other in sorted(edges) if other != name]
            self._views[name].others = np.concatenate(others) if others else np.zeros((0, 4))

    def step(self, dt: float) -> None:
        """Step every car `dt` s against the others' bodies of the step's start,
        then check every pair where both ended."""
        for name in sorted(self.cars):
            self.cars[name].step(dt)  # its LiDAR sees the others' bodies of the step's start (_share_bodies)
        for a, b in self.pairs():
            gap = self.gap(a, b)
            self.closest[(a, b)] = min(self.closest[(a, b)], gap)
            if gap > 0.0:
                self._touching.discard((a, b))
            elif (a, b) not in self._touching:
                self._collide(a, b)
        self._share_bodies()

    def _collide(self, a: str, b: str) -> None:
        """Both cars stop at the first step they touch, within one step's travel of the contact, and stay
        there until reset, as a car that hits a wall does."""
        sa, sb = self.cars[a], self.cars[b]
        point = (segments_contact(body_edges(sb.truth.pose, sb.footprint), sa.truth.pose, sa.footprint)
                 or segments_contact(body_edges(sa.truth.pose, sa.footprint), sb.truth.pose, sb.footprint))
        assert point is not None  # they touch (gap 0): an edge of one body meets the other's footprint
        for sim in (sa, sb):
            sim.crash(point)
        self._touching.add((a, b))
        self.contacts.append(Contact(sa.time, (a, b), point))

    def reset(self, name: str, pose: Pose) -> None:
        """Place one car at rest at `pose` (Simulator.reset), not onto another car."""
        sim = self.cars[name]
        for other in sorted(set(self.cars) - {name}):
            so = self.cars[other]
            if footprint_gap(pose, sim.footprint, so.truth.pose, so.footprint) <= 0.0:
                raise ValueError(f"pose ({pose.x:g}, {pose.y:g}, {pose.yaw:g}) overlaps car {other}")
        sim.reset(pose)
        self._share_bodies()
