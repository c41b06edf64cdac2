"""The fleet scenario files of scenarios/ through real processes (racecar/fleet/runner.py: one router,
one sim with every car in its world, each car's four services under its name), in lockstep, judged on
the sim's ground truth: in every one no car touches another or a wall, every pair keeps at least
`REST_GAP_M` between them (where a stop was needed, the cars are at rest with that much room), and
each car does what its scenario is about (drives its laps within one car's wall error, passes, yields)."""
from __future__ import annotations

from pathlib import Path

import pytest

from racecar.fleet.runner import run_fleet
from racecar.fleet.scenario import load_fleet

ROOT = Path(__file__).resolve().parents[2]
REST_GAP_M = 0.2  # the issue's bound on the room left between two cars, as Table 2's for a cone
# Each car's mean |e| on corridor samples (racecar/evaluation/metrics.py corridor_errors, as the buildings suite
# measures one car): within one car's target at 1-2 m/s, from the buildings experiment's issue.
CORRIDOR_ERROR_M = 0.08


def drove_on(m: dict, loaded) -> None:
    """No car stuck: each covered at least half of what its speed would take it in the run."""
    for c in loaded.cars:
        assert m["cars"][c.name]["distance_m"] >= 0.5 * c.follower.velocity * loaded.scenario.time_limit, c.name


def laps(m: dict, loaded) -> None:
    """Laps: nobody stuck, each car within one car's corridor error."""
    drove_on(m, loaded)
    for name, car in m["cars"].items():
        assert car["corridor_mean_abs_error_m"] <= CORRIDOR_ERROR_M, name


def stopped_short(m: dict, _loaded) -> None:
    """Head-on: both were stopped by their safety controllers (the gap is checked for every scenario)."""
    for name, car in m["cars"].items():
        assert car["safety_stops"] >= 1, name


def passed(m: dict, _loaded) -> None:
    """Overtaking: car1 ends ahead of car2 (it started 4 m behind), without a stop for a car that was
    beside its path, not in it."""
    car1, car2 = m["cars"]["car1"], m["cars"]["car2"]
    assert car1["distance_m"] > car2["distance_m"] + 4.0
    assert car1["safety_stops"] == 0


def yielded(m: dict, _loaded) -> None:
    """The pull-out: car1 held back for car2 coming out ahead of it, then both drove on past the junction."""
    car1, car2 = m["cars"]["car1"], m["cars"]["car2"]
    assert car1["safety_stops"] >= 1
    assert car1["distance_m"] > 12.0 and car2["distance_m"] > 8.0  # car1 from x = 2 m, car2 6 m from the corner


SCENARIOS = {
    "fleet_loop_four.yaml": laps,
    "fleet_levine_pair.yaml": laps,
    "fleet_levine_four.yaml": laps,
    "fleet_loop_head_on.yaml": stopped_short,
    "fleet_loop_head_on_slow.yaml": stopped_short,
    "fleet_loop_head_on_unequal.yaml": stopped_short,
    "fleet_loop_overtake.yaml": passed,
    "fleet_loop_overtake_fast.yaml": passed,
    "fleet_junction_pull_out.yaml": yielded,
}


@pytest.mark.parametrize("name", SCENARIOS)
def test_fleet_scenario(name, tmp_path):
    loaded = load_fleet(ROOT / "scenarios" / name)
    record = run_fleet(loaded, log_dir=tmp_path / "logs")
    m = record.metrics
    print(f"\n{name}: {m}")
    assert m["clock"] == "lockstep" and m["end_reason"] == "time limit"
    assert m["contacts"] == [] and not any(car["collided"] for car in m["cars"].values())
    assert len(m["closest_approach_m"]) == len(loaded.cars) * (len(loaded.cars) - 1) // 2  # every pair
    assert min(m["closest_approach_m"].values()) >= REST_GAP_M, m["closest_approach_m"]
    SCENARIOS[name](m, loaded)


def test_every_fleet_file_of_scenarios_is_judged_here_or_in_test_fleet_runs():
    files = {p.name for p in (ROOT / "scenarios").glob("fleet_*.yaml")}
    assert files == set(SCENARIOS) | {"fleet_loop_catch_up.yaml"}
