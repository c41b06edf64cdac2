"""A stop in a turn brakes along the path the safety judged: the seed's PD on the slipping
(single-track) car at 3.5 m/s on the U-course is stopped by the predictive safety several times in
its corners and never hits a wall (with the stop straightening the wheels it did, at 12.95 s)."""
from __future__ import annotations

from racecar.evaluation.runner import Clocking, run_scenario
from racecar.evaluation.scenario import load_scenario

SCENARIO = """map: builtin:u_course
start: {x: 1.5, y: 1.0, yaw: 0.0}
follower: {controller: seed, side: -1, velocity: 3.5, desired_distance: 1.0}
end: {x: 2.5, y: 5.0, radius: 1.0}
time_limit: 30
"""


def test_the_slipping_car_stopped_in_its_corners_never_hits_the_wall(tmp_path):
    (tmp_path / "scenario.yaml").write_text(SCENARIO)
    (tmp_path / "single_track.yaml").write_text("model: single_track\n")
    run = run_scenario(load_scenario(tmp_path / "scenario.yaml"), Clocking(lockstep=True), log_dir=tmp_path / "logs",
                       car_params=tmp_path / "single_track.yaml")
    stops = [s for s in run.mux if s.active == "safety" and s.output is not None]
    assert run.metrics["safety_stops"] >= 2 and stops
    assert not run.metrics["collided"] and run.metrics["reached_end"], run.metrics
    # Every stop the mux passed on held a steering, not straight wheels, somewhere in the turns.
    assert any(abs(s.output.steering_angle) > 0.05 for s in stops)
