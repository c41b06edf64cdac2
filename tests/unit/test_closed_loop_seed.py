"""Closed loop (racecar/evaluation/closed_loop.py run_loop): the seed report's PD
controller also completes the U-course pass at 1.0 m/s (its own file: a full
pass takes 1-2.5 s; see test_closed_loop.py for the pursuit controller)."""
from __future__ import annotations

import numpy as np
import pytest

from racecar.evaluation.metrics import reached, wall_errors
from runtime.params import CarParams, WallFollowerParams, load
from services.sim.courses import u_course

WF = load(WallFollowerParams)
CAR = load(CarParams)
U_END = u_course().ends["right"]
DURATION = 60.0


@pytest.fixture(scope="module")
def seed_u(closed_loop):
    return closed_loop("u_course", "seed", 1.0)


def test_seed_completes_the_u_course(seed_u):
    result, sim = seed_u
    states = result.states
    assert states and reached(states[-1], U_END)
    assert not any(s.collided for s in states)
    assert not sim.truth.collided
    assert states[-1].stamp < DURATION
    assert set(result.modes) == {"seed"}


def test_seed_u_course_error_is_bounded(seed_u):
    """Not a tuning target, just that it follows the wall (the pursuit controller is held to 5 cm / 25 cm)."""
    result, _ = seed_u
    errors = np.abs(wall_errors(result.states, -1, 1.0, after_s=3.0))
    assert errors.size > 500
    assert errors.mean() <= 0.1
    assert errors.max() <= 0.5
    # constant speed once the speed loop has brought the car to it (from the first command, a scan in)
    reached_at = next(s.stamp for s in result.states if abs(s.speed - 1.0) < 1e-6)
    assert reached_at <= CAR.settle_time(0.0, 1.0) + CAR.command_delay + 0.1
    assert all(abs(s.speed - 1.0) < 1e-6 for s in result.states if s.stamp >= reached_at)
