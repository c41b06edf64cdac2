"""The whole fault matrix (racecar/evaluation/faults.py) through real processes: every
service SIGKILLed and SIGSTOPped, the router SIGKILLed, for 0.5 s and 3 s, at
2 and 4 m/s on the U-course heading for its end wall. Run by .ci/run on its
own (about 5 minutes); `racecar faults` prints the same table."""
from __future__ import annotations

import pytest

from racecar.evaluation.faults import SPEEDS, cases, reaction_bound, run_matrix, table


@pytest.mark.parametrize("speed", SPEEDS)
def test_every_fault_ends_at_rest_without_a_collision_and_the_car_drives_on(tmp_path, speed):
    rows = run_matrix(speed, cases((speed,)), tmp_path)
    print(f"\n{table(rows)}")
    assert len(rows) == 22
    assert not any(r.collided for r in rows), table([r for r in rows if r.collided])
    unsafe = [r for r in rows if not r.safe]
    assert not unsafe, table(unsafe)
    stop_bound, rest_bound = reaction_bound(speed)
    for r in rows:
        if r.rest_s is not None:
            assert r.rest_s <= rest_bound, r
        if r.stop_command_s is not None:
            assert 0.0 < r.stop_command_s <= stop_bound, r
