"""Unit tests of runtime/sim_time.py."""
from __future__ import annotations

from runtime.sim_time import SimTime


def test_follows_time_forward_and_notices_a_new_sim():
    t = SimTime()
    assert t.now is None
    assert not t.update(1.0) and t.now == 1.0
    assert not t.update(1.0) and not t.update(1.01) and t.now == 1.01
    assert t.update(0.0)  # a restarted sim starts again at 0
    assert t.now == 0.0
    assert not t.update(0.01) and t.now == 0.01
