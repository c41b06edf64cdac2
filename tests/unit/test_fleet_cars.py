"""The sim's fleet flags (services/sim/fleet_cars.py): `--fleet-car NAME:X,Y,YAW[:CAR]`, each refused
with a message naming the flag and what is wrong; and the sim's configuration of a fleet."""
from __future__ import annotations

import argparse

import pytest
import yaml

from runtime.params import CarParams, LidarParams, load
from services.sim import node as sim_node
from services.sim.courses import COURSES
from services.sim.fleet_cars import fleet_of, parse_fleet_car

CAR, LIDAR = load(CarParams), load(LidarParams)


def loop_world():
    return COURSES["loop"]().world()


def test_a_car_is_named_placed_and_carries_the_default_car_unless_given_one(tmp_path):
    spec = parse_fleet_car("car1:2,1,0.5", CAR, LIDAR)
    assert (spec.name, spec.start.x, spec.start.y, spec.start.yaw, spec.car) == ("car1", 2.0, 1.0, 0.5, CAR)
    own = tmp_path / "slow.yaml"
    own.write_text(yaml.safe_dump({"max_speed": 2.0}))
    assert parse_fleet_car(f"car2:6,1,0:{own}", CAR, LIDAR).car.max_speed == 2.0


@pytest.mark.parametrize("text, message", [
    ("car1", "NAME:X,Y,YAW"),
    ("car/1:2,1,0", "must be 1-32 letters"),
    ("car1:2,1", "three finite numbers"),
    ("car1:2,nan,0", "three finite numbers"),
    ("car1:2,1,0:/no/such/car.yaml", "car1:2,1,0:/no/such/car.yaml"),
])
def test_a_bad_flag_is_refused_naming_it(text, message):
    with pytest.raises(ValueError, match=message.replace("/", ".")):
        parse_fleet_car(text, CAR, LIDAR)


def test_cars_that_overlap_share_a_name_or_start_in_a_wall_are_refused():
    with pytest.raises(ValueError, match="overlap"):
        fleet_of(["car1:2,1,0", "car2:2.3,1,0"], loop_world(), CAR, LIDAR, 0)
    with pytest.raises(ValueError, match="distinct names"):
        fleet_of(["car1:2,1,0", "car1:6,1,0"], loop_world(), CAR, LIDAR, 0)
    with pytest.raises(ValueError, match="car2"):
        fleet_of(["car1:2,1,0", "car2:6,0.05,0"], loop_world(), CAR, LIDAR, 0)


def configured(*argv: str):
    parser = argparse.ArgumentParser()
    sim_node.add_arguments(parser)
    return sim_node.configure(parser.parse_args(["--map", "builtin:loop", *argv]))


def test_the_sim_configures_a_fleet_and_refuses_one_car_flags_with_it():
    config = configured("--fleet-car", "car2:6,1,0", "--fleet-car", "car1:2,1,0")
    assert sorted(config.fleet.cars) == ["car1", "car2"]
    assert config.simulator is config.fleet.cars["car1"]  # the world's clock: the first car by name
    with pytest.raises(ValueError, match="not for a fleet"):
        configured("--fleet-car", "car1:2,1,0", "--end-zone", "5,1,1")
    assert configured().fleet is None
