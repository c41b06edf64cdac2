"""Closed-loop tests of the pursuit wall follower with racecar/evaluation/closed_loop.py
`run_loop` (sim -> perception -> follower in one process, deterministic):
the U-course pass and its wall-distance error.

Each full pass takes 1-2.5 s, so the other runs have files of their own to
keep every file well under 5 s: test_closed_loop_seed.py (the seed controller
on the U-course), test_closed_loop_corridor.py
(the corridor), test_closed_loop_determinism.py (determinism, crash bookkeeping).
"""
from __future__ import annotations

import numpy as np
import pytest

from racecar.evaluation.closed_loop import LoopResult, run_loop
from racecar.evaluation.metrics import reached, wall_errors
from runtime.params import WallFollowerParams, load
from schemas import FollowerMode
from services.sim.courses import u_course
from services.sim.geometry import Pose
from services.sim.world import World

WF = load(WallFollowerParams)
U_END = u_course().ends["right"]  # the end of the return corridor
DURATION = 60.0  # s, far more than a pass needs: the run ends at U_END


def drive(world: World, start: Pose, follower: WallFollowerParams, duration: float = DURATION, end=U_END,
          seed: int = 0):
    """run_loop, also keeping the Simulator so the true final state can be checked."""
    box = {}
    result = run_loop(world, start, follower, duration, end=end, seed=seed,
                      on_scan=lambda sim, _state: box.setdefault("sim", sim))
    return result, box["sim"]


@pytest.fixture(scope="module")
def pursuit_u() -> tuple[LoopResult, object]:
    course = u_course()
    return drive(course.world(), course.starts["right"], WF.model_copy(update={"controller": "pursuit",
                                                                               "velocity": 1.0}))


def test_pursuit_completes_the_u_course(pursuit_u):
    result, sim = pursuit_u
    states = result.states
    assert states
    assert reached(states[-1], U_END)
    assert not any(s.collided for s in states)
    assert not sim.truth.collided
    assert states[-1].stamp < DURATION
    assert states[-1].distance_driven > 20.0  # the whole U: 2 x ~11 m corridors plus the turns


def test_pursuit_u_course_modes(pursuit_u):
    result, _ = pursuit_u
    assert len(result.modes) == len(result.states)
    # the return corridor ends at a wall: a dead end, braked for, not a corner turned into
    assert set(result.modes) <= {FollowerMode.FOLLOW, FollowerMode.CORNER, FollowerMode.CENTRE, FollowerMode.OTHER_WALL,
                                 FollowerMode.BLIND, FollowerMode.DEAD_END}
    assert FollowerMode.FOLLOW in result.modes and FollowerMode.CORNER in result.modes  # two concave turns


def test_pursuit_u_course_wall_error(pursuit_u):
    result, _ = pursuit_u
    errors = np.abs(wall_errors(result.states, -1, 1.0, after_s=3.0))
    assert errors.size > 500
    assert errors.mean() <= 0.05
    assert errors.max() <= 0.25


def test_pursuit_u_course_keeps_the_speed(pursuit_u):
    result, _ = pursuit_u
    speeds = np.array([s.speed for s in result.states if s.stamp >= 3.0])
    assert speeds.max() <= 1.0 + 1e-9
    assert np.median(speeds) == pytest.approx(1.0, abs=0.05)
