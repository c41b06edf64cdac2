"""A fleet through real processes: one router, one sim with both cars in its world, and each car's
own perception, wall follower, safety and mux under its namespace. Judged on the sim's ground truth:
the faster car catches up with the slower one on the same wall and never touches it, each car's mux
hears only its own follower, and the run is the same to the bit every time."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from racecar.evaluation.observer import Observer
from racecar.evaluation.runner import Clocking
from racecar.fleet.runner import RunningFleet, fleet_stacks, run_fleet
from racecar.fleet.scenario import load_fleet
from racecar.security.credentials import init
from racecar.stack.launch import free_port
from runtime import keys
from runtime.access import OPERATOR, CredentialsError
from runtime.bus import BusConfig
from schemas import ParamsReply

ROOT = Path(__file__).resolve().parents[2]
UP_TIMEOUT_S = 120.0
OPEN_TIMEOUT_S = 10.0
QUERY_TIMEOUT_S = 3.0  # a refused query gets no reply: this is how long refusal takes to show
GET = keys.PARAMS_GET.format(service="wall_follower")


def test_two_cars_share_a_wall_and_the_faster_one_never_touches_the_slower(tmp_path):
    loaded = load_fleet(ROOT / "scenarios" / "fleet_loop_catch_up.yaml")
    record = run_fleet(loaded, log_dir=tmp_path / "logs")
    m = record.metrics
    print(f"\n{m}")
    car1, car2 = m["cars"]["car1"], m["cars"]["car2"]
    assert m["contacts"] == [] and not car1["collided"] and not car2["collided"]
    assert m["end_reason"] == "time limit" and m["clock"] == "lockstep"
    # car1 caught up: closer than where they started (4 m between rear axles, 3.45 m between bumpers) ...
    assert 0.0 < m["closest_approach_m"]["car1/car2"] < 2.0
    # ... and was held off by its own follower's speed plan (the slower car is in the free travel it brakes
    # on), not by the emergency stop: neither safety controller had to act.
    assert car1["safety_stops"] == 0 and car2["safety_stops"] == 0
    assert car1["distance_m"] > 25.0 and car2["distance_m"] > 25.0  # both went round, neither stuck
    assert car1["mean_abs_error_m"] < 0.05 and car2["mean_abs_error_m"] < 0.05
    assert car1["trajectory_hash"] != car2["trajectory_hash"]
    for name in ("car1", "car2"):
        assert record.metrics["cars"][name]["late_commands"] == 0
        health = record.health[name]
        sent = health["wall_follower"].counters[f"{keys.DRIVE_NAV}.sent"]
        consumed = sum(health["mux"].counters.get(f"{keys.DRIVE_NAV}.{fate}", 0)
                       for fate in ("handled", "invalid", "dropped"))
        assert sent > 0 and consumed == sent, (name, sent, consumed)  # its own follower's, not the other car's


def test_racecar_up_cars_drives_them_one_behind_the_other_and_stops_them_all(tmp_path):
    """`racecar up --cars 2` in real time (the wall clock: its figures are the machine's), headless."""
    result = subprocess.run([sys.executable, "-m", "racecar.cli", "up", "--cars", "2", "--sim-duration", "4",
                             "--port", str(free_port()), "--log-dir", str(tmp_path / "logs")],
                            capture_output=True, text=True, timeout=UP_TIMEOUT_S, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    print(f"\n{summary}")
    assert sorted(summary["cars"]) == ["car1", "car2"] and summary["contacts"] == 0
    for car in summary["cars"].values():
        assert car["sim_time_s"] >= 4.0 and car["distance_m"] > 2.0 and not car["collided"]
    assert summary["closest_approach_m"]["car1/car2"] > 2.0  # the same speed: they keep their distance
    for log in ("router.log", "sim.log", "car1/mux.log", "car2/perception.log"):  # one sim, each car its stack
        assert (tmp_path / "logs" / log).stat().st_size > 0, log


def test_racecar_up_refuses_one_cars_flags_with_a_fleet():
    result = subprocess.run([sys.executable, "-m", "racecar.cli", "up", "--cars", "2", "--map", "builtin:loop"],
                            capture_output=True, text=True, timeout=UP_TIMEOUT_S, cwd=ROOT)
    assert result.returncode == 2 and "--map: one car's" in result.stderr


def test_with_a_fleets_credentials_each_cars_roles_act_under_its_name_only(tmp_path):
    """`racecar credentials init DIR --fleet car1,car2`: the fleet drives with every process signed in, and
    car1's operator may set car1's parameters but is refused car2's; the fleet's operator may set both."""
    credentials = tmp_path / "credentials"
    init(credentials, cars=("car1", "car2"))
    loaded = load_fleet(ROOT / "scenarios" / "fleet_loop_head_on.yaml")
    stacks = fleet_stacks(loaded, Clocking(lockstep=False), tmp_path / "logs", end=False,
                          credentials=str(credentials))
    fleet = RunningFleet(loaded, stacks, "test")
    try:
        fleet.start()
        car2 = fleet.cars["car2"]
        car2.wait_for(lambda: car2.states and car2.states[-1].speed > 0.5, UP_TIMEOUT_S, "car2 driving")
        endpoint = stacks[0].spec.endpoint

        def asks(own: Path, namespace: str) -> bool:
            with Observer(BusConfig(connect=(endpoint,), namespace=namespace, credentials=str(own), role=OPERATOR,
                                   open_timeout_s=OPEN_TIMEOUT_S), name="test_operator") as mon:
                try:
                    return mon.query(GET, None, ParamsReply, QUERY_TIMEOUT_S).ok
                except TimeoutError:
                    return False

        assert asks(credentials / "car1", "car1") and not asks(credentials / "car1", "car2")
        assert asks(credentials, "car1") and asks(credentials, "car2")  # the fleet's operator: every car
    finally:
        assert fleet.stop() == {}


def test_a_fleet_is_refused_credentials_without_its_cars(tmp_path):
    init(tmp_path / "one_car")
    with pytest.raises(CredentialsError, match="no credentials for car1, car2"):
        fleet_stacks(load_fleet(ROOT / "scenarios" / "fleet_loop_head_on.yaml"), Clocking(), tmp_path / "logs",
                     credentials=str(tmp_path / "one_car"))
