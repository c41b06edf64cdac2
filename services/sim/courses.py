"""Built-in courses, generated in code as exact wall segments. Each has named
start poses (rear axle, map frame) and may carry obstacles."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from services.sim.geometry import Pose
from services.sim.world import World


@dataclass(frozen=True)
class Course:
    """A built-in course: exact wall segments (rows x0, y0, x1, y1, m), named starts (rear axle), a description, the
    obstacles it comes with (x, y, radius) and, for some starts, an end zone (x, y, radius)."""

    name: str
    walls: np.ndarray
    starts: dict[str, Pose]
    description: str
    obstacles: tuple[tuple[float, float, float], ...] = field(default=())
    # End zones (x, y, radius) of one pass from a named start, where the course has one.
    ends: dict[str, tuple[float, float, float]] = field(default_factory=dict)

    def world(self) -> World:
        """A new world of the course: a copy of its walls, and its obstacles."""
        return World(self.walls.copy(), list(self.obstacles))


def _polyline(*points: tuple[float, float]) -> list[list[float]]:
    return [[*a, *b] for a, b in zip(points, points[1:])]


def _box(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    return _polyline((x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0))


def u_course(length: float = 12.0, width: float = 2.5, divider: float = 1.0) -> Course:
    """The seed's test path: a long corridor, two 90-degree turns through a
    connecting corridor, and a return corridor, `width` wide each. The outer
    wall is a rectangle; a divider `divider` thick separates the corridors.
    Both named starts follow the outer wall: `right` drives the lower corridor
    with the outer wall on its right (left turns), `left` the upper corridor
    with the outer wall on its left (right turns)."""
    top = 2 * width + divider
    outer = _box(0, 0, length + width, top)
    inner = _polyline((0, width), (length, width), (length, width + divider), (0, width + divider))
    return Course("u_course", np.array(outer + inner, dtype=float),
                  {"right": Pose(1.5, 1.0, 0.0), "left": Pose(1.5, top - 1.0, 0.0)},
                  f"U-shaped corridor, {length:g} m long, {width:g} m wide, two 90-degree turns",
                  # the return corridor's end, in the lane 1 m off the outer wall
                  ends={"right": (2.5, top - 1.0, 1.0)})


def straight_wall(length: float = 40.0, cone_x: float = 10.0) -> Course:
    """One straight wall along y = 0 and a cone 1 m from it at x = cone_x,
    straight in the path of a car following the wall at 1 m (the seed's
    safety-controller test)."""
    return Course("straight_wall", np.array([[-5.0, 0.0, length, 0.0]]),
                  {"right": Pose(0.0, 1.0, 0.0), "left": Pose(length - 5.0, 1.0, np.pi)},
                  "a straight wall with a cone 1 m from it", obstacles=((cone_x, 1.0, 0.15),))


def corridor(length: float = 40.0, width: float = 2.5) -> Course:
    """A corridor with what breaks naive wall fits: a gap in the right wall
    with an alcove behind it, a doorway into a room on each side, and a
    narrowing to 1.6 m with 45-degree tapers."""
    w = width
    right = (_polyline((0, 0), (8, 0)) + _polyline((8, 0), (8, -1.5), (9.5, -1.5), (9.5, 0))  # alcove behind a gap
             + _polyline((9.5, 0), (14, 0)) + _polyline((14, 0), (12, 0), (12, -4), (18, -4), (18, 0), (15, 0))  # room
             + _polyline((15, 0), (26, 0), (26.9, 0.9), (30.1, 0.9), (31, 0), (length, 0)))  # narrowing
    left = (_polyline((0, w), (20, w)) + _polyline((20, w), (18, w), (18, w + 4), (23, w + 4), (23, w), (21, w))  # room
            + _polyline((21, w), (length, w)))
    ends = _polyline((0, 0), (0, w)) + _polyline((length, 0), (length, w))
    return Course("corridor", np.array(right + left + ends, dtype=float),
                  {"right": Pose(1.5, 1.0, 0.0), "left": Pose(1.5, w - 1.0, 0.0)},
                  f"{length:g} m corridor, {w:g} m wide, with a gap, two doorways and a narrowing to 1.6 m",
                  ends={"right": (length - 3.0, w / 2, 1.0)})


def loop(length: float = 24.0, depth: float = 12.0, width: float = 2.5) -> Course:
    """A closed ring corridor `width` wide round a block: the demo course (it
    never ends). `right` drives it anticlockwise on the outer wall (four
    concave corners), `left` anticlockwise on the block (four convex corners
    to wrap round); one lap is about 2 * (length + depth) - 4 * width long."""
    w = width
    outer = _box(0, 0, length, depth)
    block = _box(w, w, length - w, depth - w)
    return Course("loop", np.array(outer + block, dtype=float),
                  {"right": Pose(2.0, 1.0, 0.0), "left": Pose(2.0, w - 1.0, 0.0)},
                  f"{length:g} m x {depth:g} m ring corridor, {w:g} m wide, round a block")


def dead_end(length: float = 12.0, width: float = 1.8, alcove: float = 0.75) -> Course:
    """A corridor as narrow as Levine Hall's (1.8 m, under twice the car's
    0.92 m turning radius plus its width, so no U-turn in one go), closed at
    the far end, with an alcove `alcove` wide and 1 m deep in the right wall
    half-way: the follower must pass the alcove by, turn round at the end with
    a multi-point turn, and come back out. Its end zone is back at the start."""
    w, x = width, length / 2
    right = _polyline((0, 0), (x, 0), (x, -1.0), (x + alcove, -1.0), (x + alcove, 0), (length, 0))
    walls = right + _polyline((length, 0), (length, w), (0, w))
    return Course("dead_end", np.array(walls, dtype=float),
                  {"right": Pose(2.0, w / 2, 0.0), "left": Pose(2.0, w / 2, 0.0)},
                  f"{length:g} m dead-end corridor, {w:g} m wide, a {alcove:g} m alcove half-way",
                  ends={"right": (0.6, w / 2, 0.5), "left": (0.6, w / 2, 0.5)})


def open_room(size: float = 10.0) -> Course:
    """A square room with nothing in it."""
    return Course("open_room", np.array(_box(0, 0, size, size), dtype=float),
                  {"center": Pose(size / 2, size / 2, 0.0), "right": Pose(1.5, 1.0, 0.0)},
                  f"{size:g} m square room")


def building(width: float = 35.0, height: float = 32.0) -> Course:
    """A building-sized floor plan (35 m x 32 m): a ring corridor round a core
    of rooms, offices along the outside walls, doorways everywhere. For the
    ray-casting benchmark and for driving around."""
    walls = _box(0, 0, width, height)
    c = 2.5  # corridor width
    inner = (7.0 + c, 7.0 + c, width - 7.0 - c, height - 7.0 - c)  # the core's outline
    walls += _box(7.0, 7.0, width - 7.0, height - 7.0)  # outer face of the ring corridor
    walls += _box(*inner)  # inner face
    offices = []
    for x in np.arange(5.0, width, 5.0):  # office partitions along the bottom and top
        offices += [[x, 0.0, x, 7.0], [x, height - 7.0, x, height]]
    for y in np.arange(5.0, height, 5.0):  # and along the sides
        offices += [[0.0, y, 7.0, y], [width - 7.0, y, width, y]]
    plan = np.array(walls + offices, dtype=float)
    # Doorways: cut 1 m openings in the corridor's outer face every 5 m.
    cut = []
    for x0, y0, x1, y1 in plan:
        if (x0, y0, x1, y1) in [tuple(s) for s in _box(7.0, 7.0, width - 7.0, height - 7.0)]:
            length = np.hypot(x1 - x0, y1 - y0)
            d = np.array([x1 - x0, y1 - y0]) / length
            for s in np.arange(0.0, length, 5.0):
                a, b = s + 1.0, min(s + 5.0, length)  # door in [s, s + 1)
                cut.append([x0 + d[0] * a, y0 + d[1] * a, x0 + d[0] * b, y0 + d[1] * b])
        else:
            cut.append([x0, y0, x1, y1])
    return Course("building", np.array(cut, dtype=float),
                  {"right": Pose(9.5, 8.5, 0.0), "center": Pose(width / 2, 8.25, 0.0)},
                  f"{width:g} m x {height:g} m floor plan: ring corridor, offices, doorways")


def junction(length: float = 30.0, width: float = 2.5, side_x: float = 12.0, side_length: float = 10.0) -> Course:
    """A corridor `width` wide, closed at both ends, with a side corridor as wide joining it from the
    left (north) at `side_x`, closed `side_length` up: where a car pulls out of a side corridor into
    the path of one driving down the main one. `right` follows the main corridor's right (south)
    wall eastwards, past the junction on its left; `side` drives down the side corridor southwards on
    its left (east) wall, which turns left round the corner into the main corridor, eastwards."""
    w, x0, x1, top = width, side_x, side_x + width, width + side_length
    walls = (_polyline((0, 0), (length, 0), (length, w), (x1, w), (x1, top), (x0, top), (x0, w), (0, w), (0, 0)))
    return Course("junction", np.array(walls, dtype=float),
                  {"right": Pose(2.0, 1.0, 0.0), "side": Pose(x1 - 1.0, top - 2.0, -np.pi / 2)},
                  f"{length:g} m corridor, {w:g} m wide, a side corridor joining it from the left at {x0:g} m")


COURSES: dict[str, Callable[[], Course]] = {
    "u_course": u_course, "straight_wall": straight_wall, "corridor": corridor, "loop": loop,
    "dead_end": dead_end, "open_room": open_room, "building": building, "junction": junction}


def get_course(name: str) -> Course:
    """The built-in course `name` at its default size; ValueError naming the known ones."""
    try:
        return COURSES[name]()
    except KeyError:
        raise ValueError(f"unknown course {name!r}; built-in courses: {', '.join(sorted(COURSES))}") from None
