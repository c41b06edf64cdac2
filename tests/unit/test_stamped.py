"""Pairing by stamp (runtime/stamped.py) and the sim's own end of a run (services/sim/run_end.py)."""
from __future__ import annotations

from runtime.stamped import StampHistory
from services.sim.geometry import Pose
from services.sim.run_end import RunEnd
from services.sim.simulator import Truth


def test_a_scan_pairs_with_the_message_of_its_instant_whatever_arrived_last():
    history: StampHistory[str] = StampHistory()
    for stamp in (0.0, 0.025, 0.05):
        history.add(stamp, f"odom {stamp}")
    assert history.at_or_before(0.025) == "odom 0.025"
    assert history.before(0.025) == "odom 0.0"
    assert history.at_or_before(0.04) == "odom 0.025"
    assert history.at_or_before(-1.0) is None and history.latest == "odom 0.05"


def test_time_that_jumps_back_forgets_the_old_timeline():
    history: StampHistory[str] = StampHistory()
    history.add(5.0, "old")
    history.add(0.0, "new sim")
    assert history.at_or_before(10.0) == "new sim"


def test_the_run_ends_at_its_limit_its_zone_a_collision_or_a_rest():
    truth = Truth(Pose(0.0, 0.0, 0.0))
    assert RunEnd(time_limit=2.0).reason(1.995, truth) is None
    assert RunEnd(time_limit=2.0).reason(2.0, truth) == "time limit"
    assert RunEnd(zone=(0.5, 0.0, 1.0)).reason(0.1, truth) == "reached the end zone"
    truth.collided = True
    assert RunEnd(on_collision=True).reason(0.1, truth) == "collided"
    rested = Truth(Pose(0.0, 0.0, 0.0), distance=3.0)
    rested.rest(4.0, 3.0)
    assert RunEnd(at_rest_for=1.0).reason(4.5, rested) is None
    assert RunEnd(at_rest_for=1.0).reason(5.0, rested) == "at rest for 1 s"
    assert RunEnd(at_rest_for=1.0).reason(9.0, Truth(Pose(0.0, 0.0, 0.0))) is None  # never moved
    assert RunEnd().reason(1e6, truth) is None  # a sim with no end runs on (racecar up)
