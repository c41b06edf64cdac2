"""Closed loop (racecar/evaluation/closed_loop.py run_loop) on services.sim.courses.corridor
at 2.0 m/s: the pursuit controller gets through the gap, the doorways and the
narrowing to 1.6 m; the seed controller fails at the narrowing."""
from __future__ import annotations

import pytest

from racecar.evaluation.metrics import STOPPED_SPEED, reached
from schemas import FollowerMode

END = (37.0, 1.25, 1.0)
DURATION = 60.0
NARROWING = (26.0, 31.0)  # x of the tapers and the 1.6 m section


@pytest.fixture(scope="module")
def pursuit_run(closed_loop):
    return closed_loop("corridor", "pursuit", 2.0)


@pytest.fixture(scope="module")
def seed_run(closed_loop):
    return closed_loop("corridor", "seed", 2.0)


def test_pursuit_reaches_the_end(pursuit_run):
    result, sim = pursuit_run
    assert reached(result.states[-1], END)
    assert not any(s.collided for s in result.states)
    assert not sim.truth.collided
    assert result.states[-1].stamp < DURATION
    assert max(s.speed for s in result.states) == pytest.approx(2.0, abs=1e-6)


def test_pursuit_centres_in_the_narrowing(pursuit_run):
    result, _ = pursuit_run
    modes = [m for s, m in zip(result.states, result.modes) if NARROWING[0] + 1 < s.x < NARROWING[1] - 1]
    assert modes and FollowerMode.CENTRE in modes


def test_seed_does_not_reach_the_end(seed_run):
    result, sim = seed_run
    assert not any(reached(s, END) for s in result.states)
    crashed, stopped = sim.truth.collided, abs(sim.truth.speed) < STOPPED_SPEED
    assert crashed or stopped
    assert NARROWING[0] - 1.0 <= sim.truth.pose.x <= NARROWING[1]  # it fails at the narrowing


def test_seed_crash_is_recorded(seed_run):
    result, sim = seed_run
    assert sim.truth.collided
    assert any(s.collided for s in result.states)
