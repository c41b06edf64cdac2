"""The sim as a service: steps physics in (scaled) real time, publishes
clock, scan and ground truth, obeys drive/out, and answers control queries
(pause, resume, reset, obstacles)."""
from __future__ import annotations

import argparse
import hashlib
import math
import struct
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from runtime import keys
from runtime.bus import Node, ServiceFailed
from runtime.params import CarParams, LidarParams, LockstepParams, SimParams, load, whole_steps
from runtime.sim_time import TIME_EPS
from schemas import (
    Clock,
    DriveCommand,
    LaserScan,
    LoopAck,
    Obstacle,
    ObstacleId,
    OccupancyMap,
    Odometry,
    PlacedObstacle,
    Pose2D,
    SimControlReply,
    SimStatus,
    VehicleState,
)
from services.sim.courses import COURSES
from services.sim.geometry import Pose
from services.sim.lockstep import LoopBarrier
from services.sim.maps import load_map, occupancy_message
from services.sim.run_end import RunEnd
from services.sim.simulator import Simulator

DESCRIPTION = "Racecar simulator: publishes scan, clock and sim/state; drives on drive/out."
STATUS_PERIOD_S = 0.5  # wall seconds between sim/status messages
LOCKSTEP_FAILED = 3  # the exit code of a lockstep run the loop stopped answering


@dataclass(frozen=True)
class SimConfig:
    car: CarParams
    lidar: LidarParams
    sim: SimParams
    map_name: str
    simulator: Simulator  # built here so a bad map, start pose or obstacle fails before the bus opens
    paused: bool
    occupancy: OccupancyMap  # the map as `sim/map` serves it, drawn once
    lockstep: LockstepParams
    end: RunEnd = RunEnd()
    appearing: tuple[tuple[float, float, float, float], ...] = ()  # (x, y, radius, gap): in at the bumper's gap


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--map", help=f"builtin:NAME ({', '.join(COURSES)}) "
                                      "or a ROS map_server YAML file (default from sim.yaml)")
    parser.add_argument("--start", default="right",
                        help="named start pose of a built-in course, or X,Y,YAW of the rear axle "
                             "(default %(default)s)")
    parser.add_argument("--obstacle", action="append", default=[], metavar="X,Y,R",
                        help="add a round obstacle (a cone) of radius R; repeatable")
    parser.add_argument("--appearing-obstacle", action="append", default=[], metavar="X,Y,R,GAP",
                        help="a cone that appears (someone steps in) once the front bumper is GAP m from it; "
                             "repeatable")
    parser.add_argument("--no-course-obstacles", action="store_true",
                        help="leave out the obstacles a built-in course comes with")
    parser.add_argument("--time-scale", type=float, help="sim seconds per wall second (default from sim.yaml)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the LiDAR noise (default %(default)s)")
    parser.add_argument("--paused", action="store_true", help="start paused; resume with a query on sim/resume")
    parser.add_argument("--car-params", help="car parameter file (default: packaged car.yaml)")
    parser.add_argument("--lidar-params", help="LiDAR parameter file (default: packaged lidar.yaml)")
    parser.add_argument("--sim-params", help="sim parameter file (default: packaged sim.yaml)")
    parser.add_argument("--clock", choices=("realtime", "lockstep"),
                        help="realtime: step on the wall clock at the time scale; lockstep: wait for the control "
                             "loop's answer to every scan, then run as fast as it can (default from sim.yaml)")
    parser.add_argument("--lockstep-params", help="lockstep parameter file (default: packaged lockstep.yaml)")
    parser.add_argument("--end-time", type=float, metavar="S", help="pause at this sim time (a run's time limit)")
    parser.add_argument("--end-zone", metavar="X,Y,R", help="pause once the car is within R m of X,Y")
    parser.add_argument("--end-on-collision", action="store_true", help="pause once the car collides")
    parser.add_argument("--end-at-rest", type=float, metavar="S",
                        help="pause once the car has been at rest this long after it moved")


def parse_floats(text: str, count: int, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        raise ValueError(f"{what} must be {count} comma-separated numbers, got {text!r}")
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what} must be finite, got {text!r}")
    return values


def configure(args: argparse.Namespace) -> SimConfig:
    sim = load(SimParams, args.sim_params, {"map": args.map, "time_scale": args.time_scale, "clock": args.clock})
    loaded = load_map(sim.map, Path.cwd())
    if args.start in loaded.starts:
        start = loaded.starts[args.start]
    elif "," in args.start:
        start = Pose(*parse_floats(args.start, 3, "--start"))
    else:
        named = f" ({', '.join(loaded.starts)})" if loaded.starts else " (a map file has none: give X,Y,YAW)"
        raise ValueError(f"--start {args.start!r}: not X,Y,YAW nor a named start of {loaded.name}{named}")
    world = loaded.world()
    if args.no_course_obstacles:
        for obstacle_id, *_ in world.obstacle_items():
            world.remove_obstacle(obstacle_id)
    for obstacle in args.obstacle:
        world.add_obstacle(*parse_floats(obstacle, 3, "--obstacle"))
    car, lidar = load(CarParams, args.car_params), load(LidarParams, args.lidar_params)
    for name, value in (("--end-time", args.end_time), ("--end-at-rest", args.end_at_rest)):
        if value is not None and not value > 0:
            raise ValueError(f"{name} must be a positive number of seconds, got {value}")
    zone = parse_floats(args.end_zone, 3, "--end-zone") if args.end_zone else None
    if zone is not None and not zone[2] > 0:
        raise ValueError(f"--end-zone: the radius must be positive, got {zone[2]}")
    end = RunEnd(args.end_time, zone, args.end_on_collision, args.end_at_rest)
    appearing = tuple(parse_floats(text, 4, "--appearing-obstacle") for text in args.appearing_obstacle)
    for x, y, radius, gap in appearing:
        if not (radius > 0 and gap >= 0):
            raise ValueError(f"--appearing-obstacle {x:g},{y:g},{radius:g},{gap:g}: the radius must be positive "
                             f"and the gap not negative")
    simulator = Simulator(world, car, lidar, start, args.seed)
    simulator.check_start(start)
    return SimConfig(car, lidar, sim, loaded.name, simulator, args.paused,
                     occupancy_message(loaded.name, loaded.static, sim.map_view_resolution),
                     load(LockstepParams, args.lockstep_params), end, appearing)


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
        self.lockstep = config.sim.clock == "lockstep"
        # Late-command accounting: the stamp of the last scan, and whether a
        # drive command answering it (stamped at or after it) has arrived.
        self.awaiting: float | None = None
        self.answered = True
        self.scans = 0
        # (due, stamp, measured ranges): the LiDAR's latency; a sweeping LiDAR's ranges (None here) are
        # cast once its sweep is over, each beam from the pose of its own time.
        self.pending_scans: deque[tuple[float, float, np.ndarray | None]] = deque()
        self.late_commands = 0
        self.run_sim_s = 0.0  # sim and wall time spent running (not paused): the real-time factor
        self.run_wall_s = 0.0
        self.next_status = 0.0
        self._mit: tuple[float | None, float | None] = (None, None)  # MIT test measure of the last scan
        self.states = 0
        self.trajectory = hashlib.sha256()  # over every state published while running
        self.end_reason: str | None = None
        self.lockstep_error: str | None = None
        self.barrier = LoopBarrier(config.lockstep.services)
        self.awaiting_loop = False  # in a barrier: wake the loop once the control loop is quiet
        self.appearing = list(config.appearing)  # cones still to step in
        self.scan_pub = node.publisher(keys.SCAN, LaserScan)
        self.clock_pub = node.publisher(keys.CLOCK, Clock)
        self.state_pub = node.publisher(keys.SIM_STATE, VehicleState)
        self.odom_pub = node.publisher(keys.ODOM, Odometry)
        self.status_pub = node.publisher(keys.SIM_STATUS, SimStatus)
        node.stop_loop_acks()  # the sim reads the loop's accounts; it owes none
        node.lockstep = self.lockstep  # then nothing it sends may be lost to a full queue
        node.subscribe(keys.DRIVE_OUT, DriveCommand, self.on_drive, depth=4)
        if self.lockstep:
            node.subscribe(keys.LOOP_ACK.format(service="*"), LoopAck, self.barrier.on_ack, depth=64)
            node.on_handled = self.check_loop
            node.announce_lockstep()  # the loop's nodes start accounting
        node.queryable(keys.SIM_PAUSE, None, lambda: self.set_paused(True), self.refuse)
        node.queryable(keys.SIM_RESUME, None, lambda: self.set_paused(False), self.refuse)
        node.queryable(keys.SIM_RESET, Pose2D, self.reset, self.refuse)
        node.queryable(keys.SIM_OBSTACLE_ADD, Obstacle, self.add_obstacle, self.refuse)
        node.queryable(keys.SIM_OBSTACLE_REMOVE, ObstacleId, self.remove_obstacle, self.refuse)
        node.queryable(keys.SIM_MAP, None, lambda: config.occupancy, self.refuse)

    @property
    def time_scale(self) -> float:
        """As Clock and SimStatus carry it: 0 in lockstep (as fast as the loop answers)."""
        return 0.0 if self.lockstep else self.config.sim.time_scale

    # ---------------------------------------------------------- inputs
    def on_drive(self, command: DriveCommand) -> None:
        if not self.sim.set_command(command.speed, command.steering_angle, command.stamp):
            age = self.sim.time - command.stamp
            kind = f"{keys.DRIVE_OUT}.stale"
            self.node.counters.add(kind)
            self.node.warn(kind, f"ignored a drive command {age:.3f} s old (the watchdog's timeout is "
                                 f"{self.config.car.command_timeout:g} s)")
            return
        if self.awaiting is not None and command.stamp >= self.awaiting:
            self.answered = True

    def reply(self, message: str, ok: bool = True, obstacle_id: int | None = None) -> SimControlReply:
        return SimControlReply(ok=ok, message=message, stamp=self.sim.time, paused=self.paused,
                               obstacle_id=obstacle_id)

    def refuse(self, reason: str) -> SimControlReply:
        return self.reply(reason, ok=False)

    def set_paused(self, paused: bool) -> SimControlReply:
        changed = paused != self.paused
        self.paused = paused
        self._anchor()
        self.publish_state()
        verb = "paused" if paused else "running"
        return self.reply(verb if changed else f"already {verb}")

    def reset(self, pose: Pose2D) -> SimControlReply:
        self.sim.reset(Pose(pose.x, pose.y, pose.yaw))  # ValueError (overlap) -> refused
        self.publish_state()
        return self.reply(f"car placed at ({pose.x:g}, {pose.y:g}, {pose.yaw:g})")

    def add_obstacle(self, obstacle: Obstacle) -> SimControlReply:
        obstacle_id = self.sim.world.add_obstacle(obstacle.x, obstacle.y, obstacle.radius)
        return self.reply(f"obstacle {obstacle_id} added", obstacle_id=obstacle_id)

    def remove_obstacle(self, request: ObstacleId) -> SimControlReply:
        self.sim.world.remove_obstacle(request.id)  # KeyError (no such id) -> refused
        return self.reply(f"obstacle {request.id} removed", obstacle_id=request.id)

    # ------------------------------------------------------------ loop
    def _anchor(self) -> None:
        self.anchor_wall, self.anchor_step = time.monotonic(), self.step_count

    def run(self) -> None:
        self.publish_state()
        self.node.announce()
        self.node.log.info("map %s, start %s, %s, %s clock", self.config.map_name, self.sim.truth.pose,
                           "paused" if self.paused else "running", self.config.sim.clock)
        # The schedule starts here, not before the first state: its ray casts load numba's compiled caster
        # (0.2 s), which the first steps would otherwise rush to make up, reading no commands meanwhile.
        self._anchor()
        accounted = False
        while self.node.running:
            self.publish_status()
            if self.paused:
                self.node.spin_once(0.05)
                continue
            if self.lockstep and not accounted:
                self.await_accounts()
                accounted = True
                continue  # paused meanwhile, perhaps
            started = time.monotonic()
            if self.lockstep:
                self.step_lockstep()
            else:
                self.step_realtime()
            self.run_sim_s += self.config.sim.physics_dt
            self.run_wall_s += time.monotonic() - started

    def step_realtime(self) -> None:
        """One physics step, then input until the step's wall deadline at the time scale."""
        dt, scale = self.config.sim.physics_dt, self.config.sim.time_scale
        if not self.advance():
            return
        if self.step_count % self.steps_per_clock == 0:
            self.clock_pub.put(Clock(stamp=self.sim.time, time_scale=scale))
        self.publish_due_scans()
        if self.step_count % self.steps_per_scan == 0:
            self.take_scan()
        due = self.anchor_wall + (self.step_count - self.anchor_step) * dt / scale
        if time.monotonic() - due > self.config.sim.max_lag:
            self.node.counters.add("overruns")
            self._anchor()
        self.node.spin_until(due)

    def step_lockstep(self) -> None:
        """One physics step; where a scan goes out, the clock of that instant before it, then wait
        until the control loop has consumed all it set off (services/sim/lockstep.py). Input is
        read only there, so every command lands at the sim time of the scan it answers."""
        started = time.perf_counter_ns()
        if not self.advance():
            return
        stepped = time.perf_counter_ns()
        scan_instant = self.step_count % self.steps_per_scan == 0
        goes_out = self.scan_due() or (scan_instant and self.config.lidar.latency <= TIME_EPS)
        if goes_out:  # the clock first: the mux and safety see the instant before its scan's answers
            self.clock_pub.put(Clock(stamp=self.sim.time, time_scale=self.time_scale))
        self.publish_due_scans()
        if scan_instant:
            self.take_scan()
        # Where lockstep's wall time goes (benchmarks.lockstep_rate): physics, sensing and sending,
        # then waiting for the loop (await_loop).
        self.node.counters.add_all(("lockstep.physics_ns", stepped - started),
                                   ("lockstep.sensing_ns", time.perf_counter_ns() - stepped))
        if goes_out:
            self.await_loop()

    def advance(self) -> bool:
        """One physics step; False if the run is over there (then paused, its last state sent)."""
        self.step_count += 1
        self.sim.step(self.config.sim.physics_dt)
        if self.appearing:
            self.drop_in_obstacles()
        reason = self.config.end.reason(self.sim.time, self.sim.truth)
        if reason is None:
            return True
        self.end_reason = reason
        self.node.log.info("run over at %.3f s: %s; paused", self.sim.time, reason)
        self.publish_state(hashed=True)  # the run's last state, still running: the state the end is judged on
        self.paused = True
        self.next_status = 0.0  # say so at once
        return False

    def drop_in_obstacles(self) -> None:
        """Cones that step in once the front bumper is their gap away, at the physics step it happens
        (not when a watcher notices: the same step at any load, or clock)."""
        pose, front = self.sim.truth.pose, self.config.car.rear_axle_to_front
        bx, by = pose.x + front * math.cos(pose.yaw), pose.y + front * math.sin(pose.yaw)
        for cone in list(self.appearing):
            x, y, radius, gap = cone
            ahead = math.hypot(x - bx, y - by) - radius
            if ahead <= gap:
                obstacle_id = self.sim.world.add_obstacle(x, y, radius)
                self.appearing.remove(cone)
                self.node.log.info("obstacle %d stepped in at (%g, %g), %.2f m ahead of the bumper", obstacle_id,
                                   x, y, ahead)

    def scan_due(self) -> bool:
        return bool(self.pending_scans) and self.pending_scans[0][0] <= self.sim.time + TIME_EPS

    def check_loop(self) -> None:
        """After each item the node handled: in a barrier, wake the loop once the control loop is quiet."""
        if self.awaiting_loop and self.barrier.shortfall(*self.node.loop_counts()) is None:
            self.node.wake()

    def await_accounts(self) -> None:
        """Before the first lockstep step: an account from every service of the loop, so the barrier
        knows where each one's counting starts."""
        deadline = time.monotonic() + self.config.lockstep.start_timeout
        while self.node.running and self.barrier.absent():
            if time.monotonic() >= deadline:
                self.fail(f"lockstep: no account from {', '.join(self.barrier.absent())} within "
                          f"{self.config.lockstep.start_timeout:g} s of the start (is it running, on this bus?)")
            self.node.spin_once(0.05)
        self.barrier.begin(*self.node.loop_counts())

    def await_loop(self) -> None:
        timeout = self.config.lockstep.answer_timeout
        started = time.perf_counter_ns()
        deadline = time.monotonic() + timeout
        self.awaiting_loop = True
        try:
            while self.node.running:
                shortfall = self.barrier.shortfall(*self.node.loop_counts())
                if shortfall is None:
                    self.barrier.begin(*self.node.loop_counts())
                    self.answered = True  # the loop has said all it will about this scan: nothing is late
                    # Where lockstep's wall time goes: waiting for the loop, against the sim's own steps.
                    self.node.counters.add_all(("lockstep.barriers", 1),
                                               ("lockstep.wait_ns", time.perf_counter_ns() - started))
                    return
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    self.fail(f"lockstep: the scan stamped {self.awaiting:.3f} s got no full answer within "
                              f"{timeout:g} s: {shortfall}")
                self.node.spin_once(min(remaining, 0.05))
        finally:
            self.awaiting_loop = False

    def fail(self, message: str) -> None:
        """Give up a lockstep run: say why on sim/status and in the log, and exit non-zero."""
        self.lockstep_error = message
        self.paused = True
        self.next_status = 0.0
        self.publish_status()
        raise ServiceFailed(LOCKSTEP_FAILED, message)

    def take_scan(self) -> None:
        """The LiDAR's scan of this instant, with the ground truth and odometry of the instant sent
        before it (whoever pairs them by stamp has them first), out once its latency is over (at once
        with none). A scan due now went out before: its answers start while this one is cast."""
        self.scans += 1
        lidar = self.config.lidar
        true_ranges = self.sim.lidar.true_ranges(self.sim.world, self.sim.truth.pose)
        self._mit = self.sim.lidar.mit_mean_abs_y(true_ranges)  # the ground truth's measure: of this instant
        measured = None if lidar.sweep else self.sim.lidar.measure(true_ranges)
        self.publish_state(hashed=True)
        t = self.sim.truth
        self.odom_pub.put(Odometry(stamp=self.sim.time, speed=t.speed, steering_angle=t.steering))
        due = self.sim.time + max(lidar.latency, lidar.sweep_duration)  # not before its last beam is taken
        self.pending_scans.append((due, self.sim.time, measured))
        self.publish_due_scans()

    def laser_scan(self, stamp: float, ranges: np.ndarray) -> LaserScan:
        lidar = self.config.lidar
        return LaserScan(
            stamp=stamp, frame_id="laser", angle_min=lidar.angle_min,
            angle_max=lidar.angle_min + lidar.angle_increment * (lidar.beams - 1),
            angle_increment=lidar.angle_increment, time_increment=lidar.time_increment,
            scan_time=1.0 / lidar.rate_hz, range_min=lidar.range_min, range_max=lidar.range_max,
            ranges=ranges.tolist())

    def publish_due_scans(self) -> None:
        """Scans reach the bus `latency` after they were taken, stamped when they were taken."""
        while self.scan_due():
            # A command is late if the previous scan, once out, got none by the time this one is out.
            if self.awaiting is not None and not self.answered:
                self.late_commands += 1
            _, stamp, ranges = self.pending_scans.popleft()
            if ranges is None:  # a sweep: its beams as the head took them, the car moving meanwhile
                ranges = self.sim.lidar.measure(self.sim.swept_ranges(stamp))
            self.awaiting, self.answered = stamp, False
            self.scan_pub.put(self.laser_scan(stamp, ranges))

    def publish_state(self, hashed: bool = False) -> None:
        """The ground truth now; `hashed`: a state of the run itself (each scan's, and the last),
        counted into its trajectory hash; not one sent on a query (pause, reset), whose wall time
        is anyone's."""
        t = self.sim.truth
        left, right = self.sim.wall_distances(self.config.sim.truth_fan_beams)
        mit_left, mit_right = self._mit
        self.states += 1
        if hashed:
            self.trajectory.update(struct.pack("<7d?", self.sim.time, t.pose.x, t.pose.y, t.pose.yaw, t.speed,
                                               t.steering, t.distance, t.collided))
        self.state_pub.put(VehicleState(
            stamp=self.sim.time, x=t.pose.x, y=t.pose.y, yaw=t.pose.yaw, speed=t.speed, steering_angle=t.steering,
            collided=t.collided, collision_point=t.collision_point, distance_driven=t.distance,
            wall_distance_left=left, wall_distance_right=right, obstacle_clearance=self.sim.take_min_clearance(),
            mit_mean_abs_y_left=mit_left, mit_mean_abs_y_right=mit_right, paused=self.paused,
            watchdog=self.sim.watchdog.engaged, slip_angle=t.slip_angle, yaw_rate=t.yaw_rate,
            lateral_acceleration=t.lateral_acceleration, sliding=t.sliding))

    def publish_status(self) -> None:
        now = time.monotonic()
        if now < self.next_status:
            return
        self.next_status = now + STATUS_PERIOD_S
        rest = self.sim.truth.came_to_rest
        self.status_pub.put(SimStatus(
            stamp=self.sim.time, map=self.config.map_name, paused=self.paused,
            time_scale=self.time_scale, clock=self.config.sim.clock, states=self.states,
            trajectory_hash=self.trajectory.hexdigest(), lockstep_error=self.lockstep_error,
            end_reason=self.end_reason,
            realtime_factor=(self.run_sim_s / self.run_wall_s) if self.run_wall_s > 0 else None,
            scans=self.scans, late_commands=self.late_commands, overruns=self.node.counters["overruns"],
            watchdog_stops=self.sim.watchdog.trips, watchdog_engaged=self.sim.watchdog.engaged,
            watchdog_tripped_at=self.sim.watchdog.tripped_at,
            came_to_rest_at=rest[0] if rest else None, distance_at_rest=rest[1] if rest else None,
            recent_rests=list(self.sim.truth.rests),
            obstacles=[PlacedObstacle(id=i, x=x, y=y, radius=r) for i, x, y, r in self.sim.world.obstacle_items()]))


def run(node: Node, config: SimConfig) -> None:
    SimService(node, config).run()
