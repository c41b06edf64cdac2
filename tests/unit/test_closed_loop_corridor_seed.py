"""Closed loop (racecar/closed_loop.py run_loop) on services.sim.courses.corridor
at 2.0 m/s: the seed controller does not reach the end, it fails at the
narrowing to 1.6 m (the pursuit controller's run: test_closed_loop_corridor.py)."""
from __future__ import annotations

import pytest

from racecar.closed_loop import run_loop
from racecar.metrics import STOPPED_SPEED, reached
from racecar.params import WallFollowerParams, load
from services.sim.courses import corridor

WF = load(WallFollowerParams)
END = (37.0, 1.25, 1.0)
DURATION = 60.0
NARROWING = (26.0, 31.0)  # x of the tapers and the 1.6 m section


@pytest.fixture(scope="module")
def seed_run():
    course = corridor()
    box = {}
    result = run_loop(course.world(), course.starts["right"],
                      WF.model_copy(update={"controller": "seed", "velocity": 2.0}), DURATION, end=END,
                      on_scan=lambda sim, state: box.setdefault("sim", sim))
    return result, box["sim"]


def test_seed_does_not_reach_the_end(seed_run):
    result, sim = seed_run
    assert not any(reached(s, END) for s in result.states)
    crashed, stopped = sim.truth.collided, abs(sim.truth.speed) < STOPPED_SPEED
    assert crashed or stopped
    assert NARROWING[0] - 1.0 <= sim.truth.pose.x <= NARROWING[1]  # it fails at the narrowing


@pytest.mark.xfail(strict=True, reason=(
    "BUG in racecar/closed_loop.py run_loop: the seed controller hits the left wall at the narrowing "
    "(sim t=13.185 s, contact (26.57, 2.50)) but the loop exits on `not sim.truth.collided` before appending "
    "that scan's state: the last recorded state (t=13.175 s) has collided=False and no state reports the crash."))
def test_seed_crash_is_recorded(seed_run):
    result, sim = seed_run
    assert sim.truth.collided
    assert any(s.collided for s in result.states)
