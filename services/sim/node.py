"""The sim as a service: steps physics in (scaled) real time, publishes
clock, scan and ground truth, obeys drive/out, answers pause and resume."""
from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

from racecar import keys
from racecar.bus import Node
from racecar.params import CarParams, LidarParams, SimParams, load, whole_steps
from schemas import Clock, DriveCommand, LaserScan, SimControlReply, VehicleState
from services.sim.courses import get_course
from services.sim.geometry import Pose
from services.sim.simulator import Simulator

DESCRIPTION = "Racecar simulator: publishes scan, clock and sim/state; drives on drive/out."


@dataclass(frozen=True)
class SimConfig:
    car: CarParams
    lidar: LidarParams
    sim: SimParams
    simulator: Simulator  # built here so a bad start pose or obstacle fails before the bus opens
    paused: bool


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--course", help="built-in course (default from sim.yaml)")
    parser.add_argument("--start", default="right",
                        help="named start pose of the course, or X,Y,YAW of the rear axle (default %(default)s)")
    parser.add_argument("--obstacle", action="append", default=[], metavar="X,Y,R",
                        help="add a round obstacle (a cone) of radius R; repeatable")
    parser.add_argument("--time-scale", type=float, help="sim seconds per wall second (default from sim.yaml)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the LiDAR noise (default %(default)s)")
    parser.add_argument("--paused", action="store_true", help="start paused; resume with a query on sim/resume")
    parser.add_argument("--car-params", help="car parameter file (default: packaged car.yaml)")
    parser.add_argument("--lidar-params", help="LiDAR parameter file (default: packaged lidar.yaml)")
    parser.add_argument("--sim-params", help="sim parameter file (default: packaged sim.yaml)")


def _floats(text: str, count: int, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        raise ValueError(f"{what} must be {count} comma-separated numbers, got {text!r}")
    return values


def configure(args: argparse.Namespace) -> SimConfig:
    sim = load(SimParams, args.sim_params, {"course": args.course, "time_scale": args.time_scale})
    course = get_course(sim.course)
    if args.start in course.starts:
        start = course.starts[args.start]
    elif "," in args.start:
        start = Pose(*_floats(args.start, 3, "--start"))
    else:
        raise ValueError(f"--start {args.start!r}: not X,Y,YAW nor a start of {course.name} "
                         f"({', '.join(course.starts)})")
    world = course.world()
    for obstacle in args.obstacle:
        world.add_obstacle(*_floats(obstacle, 3, "--obstacle"))
    car, lidar = load(CarParams, args.car_params), load(LidarParams, args.lidar_params)
    return SimConfig(car, lidar, sim, Simulator(world, car, lidar, start, args.seed), args.paused)


class SimService:
    def __init__(self, node: Node, config: SimConfig) -> None:
        self.node = node
        self.config = config
        self.sim = config.simulator
        dt = config.sim.physics_dt
        self.steps_per_scan = whole_steps(1.0 / config.lidar.rate_hz, dt, "LiDAR period")
        self.steps_per_clock = whole_steps(config.sim.clock_period, dt, "clock_period")
        self.step_count = 0
        self.paused = config.paused
        self.scan_pub = node.publisher(keys.SCAN, LaserScan)
        self.clock_pub = node.publisher(keys.CLOCK, Clock)
        self.state_pub = node.publisher(keys.SIM_STATE, VehicleState)
        node.subscribe(keys.DRIVE_OUT, DriveCommand, self.on_drive)
        node.queryable(keys.SIM_PAUSE, lambda _payload: self.set_paused(True))
        node.queryable(keys.SIM_RESUME, lambda _payload: self.set_paused(False))

    def on_drive(self, command: DriveCommand) -> None:
        self.sim.set_command(command.speed, command.steering_angle)

    def set_paused(self, paused: bool) -> SimControlReply:
        changed = paused != self.paused
        self.paused = paused
        self._anchor()
        self.publish_state()
        verb = "paused" if paused else "running"
        return SimControlReply(ok=True, message=verb if changed else f"already {verb}", stamp=self.sim.time,
                               paused=self.paused)

    def _anchor(self) -> None:
        self.anchor_wall, self.anchor_step = time.monotonic(), self.step_count

    def run(self) -> None:
        self._anchor()
        self.publish_state()
        self.node.announce()
        self.node.log.info("course %s, start %s, %s", self.config.sim.course, self.sim.truth.pose,
                           "paused" if self.paused else "running")
        dt, scale = self.config.sim.physics_dt, self.config.sim.time_scale
        while self.node.running:
            if self.paused:
                self.node.spin_once(0.05)
                continue
            self.step_count += 1
            self.sim.step(dt)
            if self.step_count % self.steps_per_clock == 0:
                self.clock_pub.put(Clock(stamp=self.sim.time, time_scale=scale))
            if self.step_count % self.steps_per_scan == 0:
                self.publish_scan()
                self.publish_state()
            due = self.anchor_wall + (self.step_count - self.anchor_step) * dt / scale
            if time.monotonic() - due > self.config.sim.max_lag:
                self.node.counters["overruns"] += 1
                self._anchor()
            self.node.spin_until(due)

    def publish_scan(self) -> None:
        lidar = self.config.lidar
        self.scan_pub.put(LaserScan(
            stamp=self.sim.time, frame_id="laser", angle_min=lidar.angle_min,
            angle_max=lidar.angle_min + lidar.angle_increment * (lidar.beams - 1),
            angle_increment=lidar.angle_increment, time_increment=0.0, scan_time=1.0 / lidar.rate_hz,
            range_min=lidar.range_min, range_max=lidar.range_max, ranges=self.sim.scan().tolist()))

    def publish_state(self) -> None:
        t = self.sim.truth
        left, right = self.sim.wall_distances(self.config.sim.truth_fan_beams)
        self.state_pub.put(VehicleState(
            stamp=self.sim.time, x=t.pose.x, y=t.pose.y, yaw=t.pose.yaw, speed=t.speed, steering_angle=t.steering,
            collided=t.collided, collision_point=t.collision_point, distance_driven=t.distance,
            wall_distance_left=left, wall_distance_right=right, paused=self.paused))


def run(node: Node, config: SimConfig) -> None:
    SimService(node, config).run()
