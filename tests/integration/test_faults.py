"""Three cases of the fault matrix (tests/faults has all of them), one per
safety layer: the car's watchdog (the mux killed), the mux's lock (the safety
controller frozen), and the router lost and restarted."""
from __future__ import annotations

from racecar.evaluation.faults import Case, reaction_bound, run_matrix, table
from racecar.stack.launch import SERVICES

SPEED = 2.0


def test_watchdog_lock_and_router_loss_each_bring_the_car_to_rest_and_it_drives_on(tmp_path):
    selected = [Case("mux", "kill", 3.0, SPEED), Case("safety", "stop", 3.0, SPEED), Case("router", "kill", 3.0, SPEED)]
    rows = run_matrix(SPEED, selected, tmp_path)
    print(f"\n{table(rows)}")
    stop_bound, rest_bound = reaction_bound(SPEED)
    for r in rows:
        assert r.safe and not r.collided, r
        assert r.rest_s is not None and r.rest_s <= rest_bound, r
        assert r.stop_command_s is not None and r.stop_command_s <= stop_bound, r
        assert r.drive_on_s is not None and r.drive_on_s <= 2.0, r
    lock = next(r for r in rows if r.case.startswith("stop-safety"))
    assert lock.stop_command_s <= 0.1 + 0.05  # the lock's 0.1 s, not the 0.2 s input timeout
    # Every service noticed the 3 s router outage once, and its return once.
    for service in SERVICES:
        log = (tmp_path / f"{service}.log").read_text()
        assert log.count("lost the router") == 1 and log.count("router back") == 1, service
