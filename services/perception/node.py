"""Perception as a service: scan in, perception/wall out."""
from __future__ import annotations

import argparse

from runtime import keys
from runtime.bus import Node
from runtime.params import PerceptionParams, load
from schemas import LaserScan, WallEstimate
from services.perception.estimate import estimate

DESCRIPTION = "Perception: fits the left and right walls to each scan, publishes perception/wall."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", help="perception parameter file (default: packaged perception.yaml)")


def configure(args: argparse.Namespace) -> PerceptionParams:
    return load(PerceptionParams, args.params)


def run(node: Node, params: PerceptionParams) -> None:
    wall_pub = node.publisher(keys.WALL, WallEstimate)

    def on_scan(scan: LaserScan) -> None:
        wall_pub.put(estimate(scan.stamp, scan.angles(), scan.ranges_array(), params))

    node.subscribe(keys.SCAN, LaserScan, on_scan)
    node.announce()
    node.spin()
