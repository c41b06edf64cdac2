"""Built-in courses, generated in code. Each gives the walls and named start
poses (rear axle, map frame)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.sim.geometry import Pose, World


@dataclass(frozen=True)
class Course:
    name: str
    walls: np.ndarray
    starts: dict[str, Pose]
    description: str

    def world(self) -> World:
        return World(self.walls.copy())


def _polyline(*points: tuple[float, float]) -> list[list[float]]:
    return [[*a, *b] for a, b in zip(points, points[1:])]


def u_course(length: float = 12.0, width: float = 2.5, divider: float = 1.0) -> Course:
    """The seed's test path: a long corridor, two 90-degree turns through a
    connecting corridor, and a return corridor, `width` wide each. The outer
    wall is a rectangle; a divider `divider` thick separates the corridors.
    Both named starts follow the outer wall: `right` drives the lower corridor
    with the outer wall on its right (left turns), `left` the upper corridor
    with the outer wall on its left (right turns)."""
    top = 2 * width + divider
    outer = _polyline((0, 0), (length + width, 0), (length + width, top), (0, top), (0, 0))
    inner = _polyline((0, width), (length, width), (length, width + divider), (0, width + divider))
    return Course(
        name="u_course",
        walls=np.array(outer + inner, dtype=float),
        starts={"right": Pose(1.5, 1.0, 0.0), "left": Pose(1.5, top - 1.0, 0.0)},
        description=f"U-shaped corridor, {length:g} m long, {width:g} m wide, two 90-degree turns",
    )


COURSES = {"u_course": u_course}


def get_course(name: str) -> Course:
    try:
        return COURSES[name]()
    except KeyError:
        raise ValueError(f"unknown course {name!r}; built-in courses: {', '.join(sorted(COURSES))}") from None
