"""Perception as a service: scan in, perception/wall out."""
from __future__ import annotations

import argparse
from dataclasses import dataclass

from runtime import keys
from runtime.bus import Node
from runtime.params import CarParams, PerceptionParams, load
from schemas import LaserScan, Odometry, WallEstimate
from services.perception.estimate import Perception

DESCRIPTION = "Perception: fits the left and right walls to each scan, publishes perception/wall."


@dataclass(frozen=True)
class PerceptionConfig:
    params: PerceptionParams
    car: CarParams


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", help="perception parameter file (default: packaged perception.yaml)")
    parser.add_argument("--car-params", help="car parameter file (default: packaged car.yaml)")


def configure(args: argparse.Namespace) -> PerceptionConfig:
    return PerceptionConfig(load(PerceptionParams, args.params), load(CarParams, args.car_params))


class PerceptionService:
    def __init__(self, node: Node, config: PerceptionConfig) -> None:
        self.config = config
        self.wall_pub = node.publisher(keys.WALL, WallEstimate)
        self.perception: Perception | None = None  # built on the first scan, which gives the beam angles
        self.odometry: Odometry | None = None
        node.subscribe(keys.ODOM, Odometry, self.on_odometry)
        node.subscribe(keys.SCAN, LaserScan, self.on_scan)

    def on_odometry(self, odometry: Odometry) -> None:
        self.odometry = odometry

    def on_scan(self, scan: LaserScan) -> None:
        angles = scan.angles()
        if self.perception is None or len(self.perception.local_map.angles) != len(angles):
            self.perception = Perception(self.config.params, self.config.car, angles)
        self.wall_pub.put(self.perception.update(scan.stamp, angles, scan.ranges_array(), self.odometry))


def run(node: Node, config: PerceptionConfig) -> None:
    PerceptionService(node, config)
    node.announce()
    node.spin()
