"""The safety controller as a service: reads `scan` itself (never
perception's output, so a perception fault cannot blind it), the car's `odom`
and the navigation's request on drive/nav_0 (as the seed's safety node does),
and publishes stops on drive/safety. With no scan for `stale_timeout` of sim
time it stops the car (fail-safe)."""
from __future__ import annotations

import argparse
from dataclasses import dataclass, replace

from runtime import keys
from runtime.bus import Node
from runtime.param_server import ParamServer
from runtime.params import CarParams, LidarParams, SafetyParams, load
from schemas import Clock, DriveCommand, Odometry, SafetyStatus, ScanFrame, decode_scan_frame
from services.safety.core import SafetyCore
from services.safety.policies import POLICIES

DESCRIPTION = "Safety controller: publishes a stop on drive/safety while the car could not stop in time."


@dataclass(frozen=True)
class SafetyConfig:
    """The safety controller's configuration: its parameters (safety.yaml), the car's (car.yaml) and the scan
    period, s (lidar.yaml's rate)."""

    params: SafetyParams
    car: CarParams
    scan_period: float


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The safety controller's own flags: the policy and the seed's threshold over the file's, and the files."""
    parser.add_argument("--controller", choices=POLICIES.names(),
                        help="the safety policy (default: safety.yaml's): predictive (ours), seed (threshold) or "
                             "another registered in services/safety/policies.py")
    parser.add_argument("--threshold", type=float,
                        help="the seed policy's stop distance T from the LiDAR, m (safety.yaml seed.threshold)")
    parser.add_argument("--params", help="safety parameter file (default: packaged safety.yaml)")
    parser.add_argument("--car-params", help="car parameter file (default: packaged car.yaml)")
    parser.add_argument("--lidar-params", help="LiDAR parameter file (default: packaged lidar.yaml)")


def configure(args: argparse.Namespace) -> SafetyConfig:
    """safety.yaml with the flags on top, car.yaml, and lidar.yaml's scan period, validated before the bus is
    touched."""
    seed = {"seed": {"threshold": args.threshold}} if args.threshold is not None else {}
    params = load(SafetyParams, args.params, {"controller": args.controller, **seed})
    return SafetyConfig(params, load(CarParams, args.car_params), 1.0 / load(LidarParams, args.lidar_params).rate_hz)


class SafetyService:
    """The safety node: scans, odometry and navigation's requests to the core; on each scan a stop on
    drive/safety while it is engaged, then the status on safety/status; the fail-safe's stop on the clock; its
    parameters change at run time (safety/params/set)."""

    def __init__(self, node: Node, config: SafetyConfig) -> None:
        self.config = config
        self.core = SafetyCore(config.params, config.car, config.scan_period)
        self.node = node
        self.engaged = False
        self.stop_pub = node.publisher(keys.DRIVE_SAFETY, DriveCommand)
        self.status_pub = node.publisher(keys.SAFETY_STATUS, SafetyStatus)
        node.subscribe_decoded(keys.SCAN, decode_scan_frame, self.on_scan)  # no list of ranges: ScanFrame
        node.subscribe(keys.ODOM, Odometry, self.core.on_odom)
        node.subscribe(keys.DRIVE_NAV, DriveCommand, self.core.on_nav)
        node.subscribe(keys.CLOCK, Clock, self.on_clock)
        ParamServer(node, lambda: self.core.params, self.retune)

    def retune(self, params: SafetyParams) -> None:
        """New parameters at run time: a fresh policy, judged from the next scan on."""
        self.config = replace(self.config, params=params)
        self.core.retune(params)

    def stop(self, stamp: float) -> None:
        """A stop on drive/safety, stamped `stamp`, holding the steering the verdict assumed."""
        self.stop_pub.put(DriveCommand(stamp=stamp, speed=0.0, steering_angle=self.core.stop_steering, source="safety"))

    def publish(self, status: SafetyStatus) -> None:
        """The status on safety/status, after a stop if it is engaged."""
        if status.engaged:
            self.stop(status.stamp)
        self.status_pub.put(status)

    def on_scan(self, scan: ScanFrame) -> None:
        """Judge the scan: the stop first if engaged, then the status; each engagement and release logged."""
        was_engaged = self.engaged
        verdict = self.core.assess(scan)
        if verdict.engaged:  # the stop first: the status is built and sent after it, not on its way
            self.stop(scan.stamp)
        self.status_pub.put(self.core.status(verdict, scan.stamp))
        self.engaged = verdict.engaged
        if verdict.engaged != was_engaged:  # each stop and release in the log, with why and when
            self.node.log.info("%s at %.3f s: %s", "engaged" if verdict.engaged else "released", scan.stamp,
                               verdict.reason)

    def on_clock(self, clock: Clock) -> None:
        """Sim time going back (a new sim) starts the core over; no scan for `stale_timeout`: the fail-safe's
        stop."""
        if self.core.jumped_back(clock.stamp):
            self.node.log.warning("sim time jumped back to %.3f s: a new sim, starting over", clock.stamp)
        stale = self.core.on_clock(clock.stamp)
        if stale is not None:
            self.publish(stale)


def run(node: Node, config: SafetyConfig) -> None:
    """Serve as the safety controller until shutdown."""
    SafetyService(node, config)
    node.announce()
    node.spin()
