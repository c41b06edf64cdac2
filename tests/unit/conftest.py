"""Shared fixtures of the unit tests."""
from __future__ import annotations

import pytest

from racecar.evaluation.closed_loop import LoopResult, run_loop
from runtime.params import WallFollowerParams, load
from services.sim.courses import get_course

DURATION_S = 60.0


@pytest.fixture(scope="session")
def closed_loop():
    """`closed_loop(course, controller, velocity)` -> (LoopResult, Simulator): one
    in-process pass from the course's "right" start to its end, run once per session."""
    cache: dict[tuple[str, str, float], tuple[LoopResult, object]] = {}

    def run(course_name: str, controller: str, velocity: float) -> tuple[LoopResult, object]:
        key = (course_name, controller, velocity)
        if key not in cache:
            course, box = get_course(course_name), {}
            follower = load(WallFollowerParams).model_copy(update={"controller": controller, "velocity": velocity})
            result = run_loop(course.world(), course.starts["right"], follower, DURATION_S, end=course.ends["right"],
                              on_scan=lambda sim, _state: box.setdefault("sim", sim))
            cache[key] = (result, box["sim"])
        return cache[key]

    return run
