"""The sim's fleet flags: `--fleet-car NAME:X,Y,YAW[:CAR]`, once per car, put several cars in one
world (services/sim/fleet.py), each on the bus under its name (`NAME/scan`, `NAME/drive/out`, ...),
where its stack's `--namespace NAME` puts its own keys. CAR is a car parameter file (as --car-params
takes); without it, the sim's own car (--car-params)."""
from __future__ import annotations

import argparse
import math
import re

from runtime.params import CarParams, LidarParams, ParamError, load
from schemas.messages import CAR_NAME_PATTERN
from services.sim.fleet import CarSpec, Fleet
from services.sim.geometry import Pose
from services.sim.world import World


def add_fleet_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --fleet-car NAME:X,Y,YAW[:CAR], once per car."""
    parser.add_argument("--fleet-car", action="append", default=[], metavar="NAME:X,Y,YAW[:CAR]",
                        help="a car of a fleet, its keys under NAME/ (its stack's --namespace), starting at X,Y,YAW "
                             "(rear axle), CAR a car parameter file (default: --car-params); repeatable, "
                             "instead of --start")


def parse_fleet_car(text: str, default_car: CarParams, lidar: LidarParams) -> CarSpec:
    """One --fleet-car value as a CarSpec, CAR's car parameter file or else `default_car`; ValueError saying what is
    wrong."""
    parts = text.split(":", 2)
    if len(parts) < 2:
        raise ValueError(f"--fleet-car {text!r}: NAME:X,Y,YAW[:CAR]")
    name, pose = parts[0], parts[1]
    if not re.fullmatch(CAR_NAME_PATTERN, name):
        raise ValueError(f"--fleet-car {text!r}: the name {name!r} must be 1-32 letters, digits, _ or - "
                         "(it is a key segment)")
    try:
        values = tuple(float(v) for v in pose.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"--fleet-car {text!r}: the start must be X,Y,YAW, three finite numbers")
    car = default_car
    if len(parts) == 3:
        try:
            car = load(CarParams, parts[2])
        except ParamError as exc:
            raise ValueError(f"--fleet-car {text!r}: {exc}") from None
    return CarSpec(name, car, lidar, Pose(*values))


def fleet_of(texts: list[str], world: World, default_car: CarParams, lidar: LidarParams, seed: int) -> Fleet:
    """The fleet the flags name, each car at a start clear of walls, obstacles and the other cars and in
    sight of a wall; ValueError naming the car otherwise."""
    specs = [parse_fleet_car(text, default_car, lidar) for text in texts]
    fleet = Fleet(world, specs, seed)  # distinct names, no two cars overlapping
    for spec in specs:
        try:
            fleet.cars[spec.name].check_start(spec.start)
        except ValueError as exc:
            raise ValueError(f"--fleet-car {spec.name}: {exc}") from None
    return fleet
