"""Closed loop (racecar/closed_loop.py run_loop) on services.sim.courses.corridor
at 2.0 m/s: the pursuit controller gets through the gap, the doorways and the
narrowing to 1.6 m (the seed controller's run: test_closed_loop_corridor_seed.py)."""
from __future__ import annotations

import pytest

from racecar.closed_loop import run_loop
from racecar.metrics import reached
from racecar.params import WallFollowerParams, load
from services.sim.courses import corridor

WF = load(WallFollowerParams)
END = (37.0, 1.25, 1.0)
DURATION = 60.0
NARROWING = (26.0, 31.0)  # x of the tapers and the 1.6 m section


@pytest.fixture(scope="module")
def pursuit_run():
    course = corridor()
    box = {}
    result = run_loop(course.world(), course.starts["right"],
                      WF.model_copy(update={"controller": "pursuit", "velocity": 2.0}), DURATION, end=END,
                      on_scan=lambda sim, state: box.setdefault("sim", sim))
    return result, box["sim"]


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
    assert modes and "centre" in modes
