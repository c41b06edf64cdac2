"""Perception as a service: scan in, perception/wall out."""
from __future__ import annotations

import argparse
from dataclasses import dataclass, replace

from runtime import keys
from runtime.bus import Node
from runtime.param_server import ParamServer
from runtime.params import CarParams, PerceptionParams, load
from runtime.stamped import StampHistory
from schemas import Odometry, ScanFrame, WallEstimate, decode_scan_frame
from services.perception.estimate import ScanPerception, warm_up

DESCRIPTION = "Perception: fits the left and right walls to each scan, publishes perception/wall."


@dataclass(frozen=True)
class PerceptionConfig:
    """Perception's configuration: its parameters (perception.yaml) and the car's (car.yaml), for the local map."""

    params: PerceptionParams
    car: CarParams


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Perception's own flags: --params, --car-params."""
    parser.add_argument("--params", help="perception parameter file (default: packaged perception.yaml)")
    parser.add_argument("--car-params", help="car parameter file (default: packaged car.yaml)")


def configure(args: argparse.Namespace) -> PerceptionConfig:
    """perception.yaml and car.yaml, validated before the bus is touched."""
    return PerceptionConfig(load(PerceptionParams, args.params), load(CarParams, args.car_params))


class PerceptionService:
    """The perception node: pairs each scan with the odometry of its instant and publishes its WallEstimate on
    perception/wall; its parameters change at run time (perception/params/set)."""

    def __init__(self, node: Node, config: PerceptionConfig) -> None:
        self.config = config
        warm_up(config.params, config.car)
        self.wall_pub = node.publisher(keys.WALL, WallEstimate)
        self.perception = ScanPerception(config.params, config.car)
        self.odometry: StampHistory[Odometry] = StampHistory()
        node.subscribe(keys.ODOM, Odometry, self.on_odometry)
        node.subscribe_decoded(keys.SCAN, decode_scan_frame, self.on_scan)  # no list of ranges: ScanFrame
        ParamServer(node, lambda: self.config.params, self.retune)

    def retune(self, params: PerceptionParams) -> None:
        """New parameters from the next scan on; the fits and the local map start over with them."""
        self.perception = ScanPerception(params, self.config.car)
        self.config = replace(self.config, params=params)

    def on_odometry(self, odometry: Odometry) -> None:
        """Keep `odometry` by its stamp, for the scan of its instant."""
        self.odometry.add(odometry.stamp, odometry)

    def on_scan(self, scan: ScanFrame) -> None:
        # The odometry of the scan's instant, not the latest to arrive (runtime/stamped.py).
        """Publish the scan's WallEstimate, with the odometry at or before its stamp."""
        self.wall_pub.put(self.perception.on_scan(scan, self.odometry.at_or_before(scan.stamp)))


def run(node: Node, config: PerceptionConfig) -> None:
    """Serve as perception until shutdown."""
    PerceptionService(node, config)
    node.announce()
    node.spin()
