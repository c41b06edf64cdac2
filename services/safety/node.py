"""The safety controller as a service: scan in (never perception's output,
so a perception fault cannot blind it), stops on drive/safety."""
from __future__ import annotations

import argparse

from racecar import keys
from racecar.bus import Node
from racecar.params import SafetyParams, load
from schemas import DriveCommand, LaserScan, SafetyStatus
from services.safety.policy import threshold_stop

DESCRIPTION = "Safety controller: publishes a stop on drive/safety while an obstacle is too close ahead."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--threshold", type=float, help="stop distance T from the LiDAR, m")
    parser.add_argument("--params", help="safety parameter file (default: packaged safety.yaml)")


def configure(args: argparse.Namespace) -> SafetyParams:
    return load(SafetyParams, args.params, {"threshold": args.threshold})


def run(node: Node, params: SafetyParams) -> None:
    stop_pub = node.publisher(keys.DRIVE_SAFETY, DriveCommand)
    status_pub = node.publisher(keys.SAFETY_STATUS, SafetyStatus)

    def on_scan(scan: LaserScan) -> None:
        verdict = threshold_stop(scan.angles(), scan.ranges_array(), params)
        if verdict.engaged:
            stop_pub.put(DriveCommand(stamp=scan.stamp, speed=0.0, steering_angle=0.0, source="safety"))
        status_pub.put(SafetyStatus(stamp=scan.stamp, engaged=verdict.engaged, reason=verdict.reason,
                                    min_range=verdict.min_range, threshold=params.threshold))

    node.subscribe(keys.SCAN, LaserScan, on_scan)
    node.announce()
    node.spin()
