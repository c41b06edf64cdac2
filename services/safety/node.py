"""The safety controller as a service: reads `scan` itself (never
perception's output, so a perception fault cannot blind it), the car's `odom`
and the navigation's request on drive/nav_0 (as the seed's safety node does),
and publishes stops on drive/safety. With no scan for `stale_timeout` of sim
time it stops the car (fail-safe)."""
from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
from typing import get_args

from runtime import keys
from runtime.bus import Node
from runtime.param_server import ParamServer
from runtime.params import CarParams, LidarParams, SafetyParams, load
from runtime.sim_time import SimTime
from schemas import Clock, DriveCommand, LaserScan, Odometry, SafetyStatus
from services.safety.assessment import motion
from services.safety.policies import make_policy

CONTROLLERS = get_args(SafetyParams.model_fields["controller"].annotation)
DESCRIPTION = "Safety controller: publishes a stop on drive/safety while the car could not stop in time."


@dataclass(frozen=True)
class SafetyConfig:
    params: SafetyParams
    car: CarParams
    scan_period: float


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--controller", choices=CONTROLLERS, help="predictive (ours) or seed (threshold)")
    parser.add_argument("--threshold", type=float, help="the seed controller's stop distance T from the LiDAR, m")
    parser.add_argument("--params", help="safety parameter file (default: packaged safety.yaml)")
    parser.add_argument("--car-params", help="car parameter file (default: packaged car.yaml)")
    parser.add_argument("--lidar-params", help="LiDAR parameter file (default: packaged lidar.yaml)")


def configure(args: argparse.Namespace) -> SafetyConfig:
    params = load(SafetyParams, args.params, {"controller": args.controller, "threshold": args.threshold})
    return SafetyConfig(params, load(CarParams, args.car_params), 1.0 / load(LidarParams, args.lidar_params).rate_hz)


class SafetyService:
    def __init__(self, node: Node, config: SafetyConfig) -> None:
        self.config = config
        self.params = config.params
        self.time = SimTime()
        self.start_over()
        self.node = node
        self.stop_pub = node.publisher(keys.DRIVE_SAFETY, DriveCommand)
        self.status_pub = node.publisher(keys.SAFETY_STATUS, SafetyStatus)
        node.subscribe(keys.SCAN, LaserScan, self.on_scan)
        node.subscribe(keys.ODOM, Odometry, self.on_odom)
        node.subscribe(keys.DRIVE_NAV, DriveCommand, self.on_nav)
        node.subscribe(keys.CLOCK, Clock, self.on_clock)
        ParamServer(node, lambda: self.params, self.retune)

    def retune(self, params: SafetyParams) -> None:
        """New parameters at run time: a fresh policy, judged from the next scan on."""
        self.config = replace(self.config, params=params)
        self.params = params
        self.policy = make_policy(params, self.config.car, self.config.scan_period)

    def start_over(self) -> None:
        self.policy = make_policy(self.config.params, self.config.car, self.config.scan_period)
        self.odom: Odometry | None = None
        self.requested_speed = 0.0
        self.requested_steering: float | None = None
        self.last_scan: float | None = None

    def on_odom(self, odom: Odometry) -> None:
        self.odom = odom

    def on_nav(self, command: DriveCommand) -> None:
        self.requested_speed, self.requested_steering = command.speed, command.steering_angle

    def stop(self, stamp: float) -> None:
        self.stop_pub.put(DriveCommand(stamp=stamp, speed=0.0, steering_angle=0.0, source="safety"))

    def on_scan(self, scan: LaserScan) -> None:
        self.last_scan = scan.stamp
        moving = motion(self.odom, self.requested_speed, self.requested_steering)
        verdict = self.policy.assess(scan.stamp, scan.angles(), scan.ranges_array(), moving)
        if verdict.engaged:
            self.stop(scan.stamp)
        self.status_pub.put(verdict.status(scan.stamp, self.params.controller))

    def on_clock(self, clock: Clock) -> None:
        if self.time.update(clock.stamp):
            self.node.log.warning("sim time jumped back to %.3f s: a new sim, starting over", clock.stamp)
            self.start_over()
        if self.last_scan is None or clock.stamp - self.last_scan <= self.params.stale_timeout:
            return
        self.policy.stale(clock.stamp)  # stays engaged until a scan shows the path clear
        self.stop(clock.stamp)
        self.status_pub.put(SafetyStatus(
            stamp=clock.stamp, controller=self.params.controller, engaged=True,
            reason=f"no scan for {clock.stamp - self.last_scan:.2f} s: stopping (fail-safe)"))


def run(node: Node, config: SafetyConfig) -> None:
    SafetyService(node, config)
    node.announce()
    node.spin()
