"""Fleet scenario files (racecar/fleet/scenario.py): several cars, each named (its namespace), with
its car, start and follower, checked whole with an error that names the file, the car and the
field; the cars put in their world, where no start may overlap a wall or another car."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from racecar.evaluation.scenario import ScenarioError
from racecar.fleet.scenario import fleet_world, load_fleet
from runtime.params import CarParams, load, load_car

TWO_CARS = """map: builtin:u_course
time_limit: 30
cars:
  - name: car1
    start: {x: 1.5, y: 1.0, yaw: 0.0}
    follower: {side: -1, velocity: 2.0, desired_distance: 1.0}
  - name: car2
    car: f1tenth
    start: {x: 4.5, y: 1.0, yaw: 0.0}
    follower: {side: -1, velocity: 1.5}
"""


def written(tmp_path, text: str):
    path = tmp_path / "fleet.yaml"
    path.write_text(text)
    return path


def test_two_cars_load_with_their_own_cars_and_followers_and_see_each_other(tmp_path):
    loaded = load_fleet(written(tmp_path, TWO_CARS))
    assert [c.name for c in loaded.cars] == ["car1", "car2"]
    assert loaded.cars[0].car == load(CarParams)
    assert loaded.cars[1].car.wheelbase == load_car("f1tenth").car.wheelbase
    assert loaded.cars[0].follower.velocity == 2.0 and loaded.cars[1].follower.velocity == 1.5
    fleet = fleet_world(loaded)
    first = fleet.cars["car1"]
    ahead = first.lidar.true_ranges(first.world, first.truth.pose)[first.lidar.params.beams // 2]
    gap = 4.5 - loaded.cars[1].car.rear_axle_to_back - (1.5 + first.car.lidar_x)  # to car2's rear bumper
    assert ahead == pytest.approx(gap, abs=1e-9)


@pytest.mark.parametrize("change, message", [
    (("name: car2", "name: car1"), "given twice: ['car1']"),
    (("name: car2", "name: car/2"), "cars.1.name"),
    (("car: f1tenth", "car: no_such_car"), "cars[1] (car2).car"),
    (("velocity: 1.5", "velocity: -1.5"), "cars[1] (car2).follower: velocity=-1.5 m/s is negative"),
    (("velocity: 1.5", "velocity: 9.0"), "velocity=9 m/s is above the car limit"),
    (("x: 4.5", "x: 1.7"), "cars car1 and car2 overlap at the start"),
    (("y: 1.0, yaw: 0.0}\n    follower: {side: -1, velocity: 1.5}", "y: -0.1, yaw: 0.0}\n    follower: {side: -1}"),
     "car car2: pose (4.5, -0.1, 0) overlaps the map"),
    (("map: builtin:u_course", "map: nowhere.yaml"), "map:"),
    (("map: builtin:u_course", "map: builtin:no_such_course"), "unknown course"),
    (("time_limit: 30", "time_limit: .nan"), "time_limit"),
])
def test_a_bad_file_is_refused_naming_the_file_the_car_and_the_field(tmp_path, change, message):
    text = TWO_CARS.replace(*change)
    assert text != TWO_CARS
    with pytest.raises(ScenarioError) as refused:
        fleet_world(load_fleet(written(tmp_path, text)))
    assert "fleet.yaml" in str(refused.value) and message in str(refused.value), str(refused.value)


def test_no_cars_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match="cars"):
        load_fleet(written(tmp_path, "map: builtin:u_course\ntime_limit: 30\ncars: []\n"))


def test_obstacles_replace_the_course_s_own_and_the_cars_share_them(tmp_path):
    text = TWO_CARS.replace("cars:", "obstacles: [{x: 8.0, y: 1.0, radius: 0.15}]\ncars:")
    fleet = fleet_world(load_fleet(written(tmp_path, text)))
    assert fleet.world.obstacles.tolist() == [[8.0, 1.0, 0.15]]
    second = fleet.cars["car2"]
    ahead = second.lidar.true_ranges(second.world, second.truth.pose)[second.lidar.params.beams // 2]
    assert ahead == pytest.approx(8.0 - 0.15 - (4.5 + second.car.lidar_x), abs=1e-9)
    assert math.isfinite(ahead)


def test_every_fleet_file_of_scenarios_loads_and_its_cars_start_clear():
    files = sorted((Path(__file__).resolve().parents[2] / "scenarios").glob("fleet_*.yaml"))
    assert len(files) >= 9
    for path in files:
        loaded = load_fleet(path)
        fleet_world(loaded)  # no start on a wall or on another car
        smaller = loaded.first(1, time_limit=3.0)
        assert [c.name for c in smaller.cars] == [loaded.cars[0].name] == [c.name for c in smaller.scenario.cars]
        assert smaller.scenario.time_limit == 3.0 and len(loaded.cars) >= 2, path.name
