"""The wall follower as a service: perception/wall in, drive/nav_0 out."""
from __future__ import annotations

import argparse
from dataclasses import dataclass

from racecar import keys
from racecar.bus import Node
from racecar.params import CarParams, WallFollowerParams, load
from schemas import DriveCommand, WallEstimate
from services.wall_follower.controller import SeedPD

DESCRIPTION = "Wall follower: steers along a wall from perception/wall, publishes drive/nav_0."


@dataclass(frozen=True)
class FollowerConfig:
    params: WallFollowerParams
    car: CarParams


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--side", type=int, choices=(-1, 1), help="+1 follow the left wall, -1 the right")
    parser.add_argument("--velocity", type=float, help="m/s")
    parser.add_argument("--desired-distance", type=float, help="m from the wall")
    parser.add_argument("--params", help="gains file (default: packaged wall_follower.yaml)")
    parser.add_argument("--car-params", help="car parameter file (default: packaged car.yaml)")


def configure(args: argparse.Namespace) -> FollowerConfig:
    overrides = {"side": args.side, "velocity": args.velocity, "desired_distance": args.desired_distance}
    return FollowerConfig(load(WallFollowerParams, args.params, overrides), load(CarParams, args.car_params))


def run(node: Node, config: FollowerConfig) -> None:
    controller = SeedPD(config.params, config.car.max_steering_angle)
    drive_pub = node.publisher(keys.DRIVE_NAV, DriveCommand)

    def on_wall(estimate: WallEstimate) -> None:
        steer = controller.update(estimate.stamp, estimate.wall(config.params.side))
        drive_pub.put(DriveCommand(stamp=estimate.stamp, speed=steer.speed, steering_angle=steer.steering_angle,
                                   source="nav_0"))

    node.subscribe(keys.WALL, WallEstimate, on_wall)
    node.announce()
    node.spin()
