"""Closed loop (racecar/evaluation/closed_loop.py run_loop): runs are deterministic, and
a crash is in the recorded states. Short runs only (each well under 1 s)."""
from __future__ import annotations

import numpy as np
import pytest

from racecar.evaluation.closed_loop import LoopResult, run_loop
from runtime.params import WallFollowerParams, load
from services.sim.courses import u_course
from services.sim.geometry import Pose
from services.sim.world import World

WF = load(WallFollowerParams)


def drive(world: World, start: Pose, follower: WallFollowerParams, duration: float, end=None, seed: int = 0):
    """run_loop, also keeping the Simulator so the true final state can be checked."""
    box = {}
    result = run_loop(world, start, follower, duration, end=end, seed=seed,
                      on_scan=lambda sim, _state: box.setdefault("sim", sim))
    return result, box["sim"]


# ------------------------------------------------------------- determinism


def _short(seed: int = 0, controller: str = "pursuit") -> LoopResult:
    course = u_course()
    return run_loop(course.world(), course.starts["right"], WF.model_copy(update={"controller": controller}), 2.0,
                    seed=seed)


@pytest.mark.parametrize("controller", ["pursuit", "seed"])
def test_identical_runs_give_identical_states(controller):
    a, b = _short(controller=controller), _short(controller=controller)
    assert len(a.states) == len(b.states) == 80  # 2 s of 40 Hz scans
    assert a.states == b.states
    assert a.modes == b.modes


def test_the_noise_seed_matters():
    """The determinism check above is not vacuous: another LiDAR noise seed changes the run."""
    a, b = _short(seed=0), _short(seed=1)
    assert a.states != b.states


# --------------------------------------------------- collision bookkeeping


def _crash() -> tuple[LoopResult, object]:
    """The seed controller driven straight at a wall 2 m ahead with nothing else around: it hits it."""
    world = World(np.array([[2.0, -5.0, 2.0, 5.0]]))
    return drive(world, Pose(0.0, 0.0, 0.0), WF.model_copy(update={"controller": "seed"}), 10.0, end=None)


def test_crash_stops_the_loop():
    result, sim = _crash()
    assert sim.truth.collided
    assert sim.time < 10.0
    assert result.states[-1].stamp <= sim.time


def test_crash_is_in_the_recorded_states():
    result, sim = _crash()
    assert sim.truth.collided
    assert result.states[-1].collided
    assert any(s.collided for s in result.states)
