"""The sim as a service: steps physics in (scaled) real time, publishes
clock, scan and ground truth, obeys drive/out, and answers control queries
(pause, resume, reset, obstacles)."""
from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

from runtime import keys
from runtime.bus import Node, ServiceFailed
from runtime.params import CarParams, LidarParams, LockstepParams, SimParams, load, whole_steps
from runtime.sim_time import TIME_EPS
from schemas import (
    CarContact,
    CarPair,
    Clock,
    FleetStatus,
    Obstacle,
    ObstacleId,
    OccupancyMap,
    Pose2D,
    SimControlReply,
)
from services.sim.car_port import CarPort
from services.sim.courses import COURSES
from services.sim.fleet import Fleet
from services.sim.fleet_cars import add_fleet_arguments, fleet_of
from services.sim.geometry import Pose
from services.sim.lockstep import Shortfall
from services.sim.maps import LoadedMap, load_map, occupancy_message
from services.sim.run_end import RunEnd
from services.sim.simulator import Simulator

DESCRIPTION = "Racecar simulator: publishes scan, clock and sim/state; drives on drive/out."
STATUS_PERIOD_S = 0.5  # wall seconds between sim/status messages
LOCKSTEP_FAILED = 3  # the exit code of a lockstep run the loop stopped answering


@dataclass(frozen=True)
class SimConfig:
    """The sim's configuration, validated before the bus opens: car, LiDAR and sim parameters, the map, the simulator
    built on it, the lockstep parameters, the run's end and its appearing cones, and a fleet if any."""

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
    fleet: Fleet | None = None  # several cars in the world (--fleet-car): `simulator` is the first's, by name


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The sim's own flags: map, start, obstacles, time scale, seed, parameter files, clock, the run's end, and a
    fleet's cars."""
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
    add_fleet_arguments(parser)


def parse_floats(text: str, count: int, what: str) -> tuple[float, ...]:
    """`count` comma-separated finite numbers from `text`; ValueError naming `what` otherwise."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        raise ValueError(f"{what} must be {count} comma-separated numbers, got {text!r}")
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what} must be finite, got {text!r}")
    return values


def start_pose(spec: str, loaded: LoadedMap) -> Pose:
    """--start: a named start of the map, or X,Y,YAW."""
    if spec in loaded.starts:
        return loaded.starts[spec]
    if "," in spec:
        return Pose(*parse_floats(spec, 3, "--start"))
    named = f" ({', '.join(loaded.starts)})" if loaded.starts else " (a map file has none: give X,Y,YAW)"
    raise ValueError(f"--start {spec!r}: not X,Y,YAW nor a named start of {loaded.name}{named}")


def configure(args: argparse.Namespace) -> SimConfig:
    """The sim's world, car (or fleet) and run from the flags and parameter files; ValueError or ParamError naming what
    is wrong, before the bus opens."""
    sim = load(SimParams, args.sim_params, {"map": args.map, "time_scale": args.time_scale, "clock": args.clock})
    loaded = load_map(sim.map, Path.cwd())
    start = None if args.fleet_car else start_pose(args.start, loaded)  # a fleet's cars carry their own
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
    zone: tuple[float, float, float] | None = None
    if args.end_zone:
        x, y, radius = parse_floats(args.end_zone, 3, "--end-zone")
        zone = (x, y, radius)
    if zone is not None and not zone[2] > 0:
        raise ValueError(f"--end-zone: the radius must be positive, got {zone[2]}")
    end = RunEnd(args.end_time, zone, args.end_on_collision, args.end_at_rest)
    parsed = [parse_floats(text, 4, "--appearing-obstacle") for text in args.appearing_obstacle]
    appearing = tuple((x, y, radius, gap) for x, y, radius, gap in parsed)
    for x, y, radius, gap in appearing:
        if not (radius > 0 and gap >= 0):
            raise ValueError(f"--appearing-obstacle {x:g},{y:g},{radius:g},{gap:g}: the radius must be positive "
                             f"and the gap not negative")
    fleet = fleet_of(args.fleet_car, world, car, lidar, args.seed) if args.fleet_car else None
    if fleet is not None:
        if appearing or zone is not None:
            raise ValueError("--appearing-obstacle and --end-zone are one car's: not for a fleet (--fleet-car)")
        simulator = fleet.cars[min(fleet.cars)]
    else:
        assert start is not None  # no fleet: the one car's start
        simulator = Simulator(world, car, lidar, start, args.seed)
        simulator.check_start(start)
    return SimConfig(car, lidar, sim, loaded.name, simulator, args.paused,
                     occupancy_message(loaded.name, loaded.static, sim.map_view_resolution),
                     load(LockstepParams, args.lockstep_params), end, appearing, fleet)


class SimService:
    """The sim node: steps the world in real time or lockstep, sends each car's clock, scans, odometry, ground truth and
    status, obeys drive/out, and answers the sim's queries."""

    def __init__(self, node: Node, config: SimConfig) -> None:
        self.node = node
        self.config = config
        self.sim = config.simulator  # the one car's, or a fleet's first (by name): the world's clock
        dt = config.sim.physics_dt
        self.steps_per_scan = whole_steps(1.0 / config.lidar.rate_hz, dt, "LiDAR period")
        self.steps_per_clock = whole_steps(config.sim.clock_period, dt, "clock_period")
        self.step_count = 0
        self.paused = config.paused
        self.lockstep = config.sim.clock == "lockstep"
        self.run_sim_s = 0.0  # sim and wall time spent running (not paused): the real-time factor
        self.run_wall_s = 0.0
        self.next_status = 0.0
        self.end_reason: str | None = None
        self.lockstep_error: str | None = None
        self.awaiting_loop = False  # in a barrier: wake the loop once the control loop is quiet
        self.appearing = list(config.appearing)  # cones still to step in
        self.car_end = replace(config.end, time_limit=None)  # a fleet car's own ends; the time limit is the world's
        node.stop_loop_acks()  # the sim reads the loop's accounts; it owes none
        node.lockstep = self.lockstep  # then nothing it sends may be lost to a full queue
        lockstep = config.lockstep if self.lockstep else None
        fan = config.sim.truth_fan_beams
        if config.fleet is None:  # one car: its keys are the stack's own
            self.ports = [CarPort(node, "", self.sim, lockstep, fan)]
        else:  # a fleet: each car's keys under its name, as its stack's --namespace puts them
            self.ports = [CarPort(node, f"{name}/", sim, lockstep, fan)
                          for name, sim in sorted(config.fleet.cars.items())]
            self.fleet_pub = node.publisher(keys.SIM_FLEET, FleetStatus)
        if self.lockstep:
            node.on_handled = self.check_loop
            for port in self.ports:  # the loop's nodes of every car start accounting
                node.announce_lockstep(port.prefix)
        # The world's controls under each car's name, so its stack's tools work as on a car of its own, and
        # a fleet's under none too (sim/pause pauses the world); a reset is one car's.
        for prefix in [p.prefix for p in self.ports] + ([""] if config.fleet is not None else []):
            world = partial(node.queryable, on_error=self.refuse)
            world(prefix + keys.SIM_PAUSE, None, lambda: self.set_paused(True))
            world(prefix + keys.SIM_RESUME, None, lambda: self.set_paused(False))
            world(prefix + keys.SIM_OBSTACLE_ADD, Obstacle, self.add_obstacle)
            world(prefix + keys.SIM_OBSTACLE_REMOVE, ObstacleId, self.remove_obstacle)
            world(prefix + keys.SIM_MAP, None, lambda: config.occupancy)
        for port in self.ports:
            port.queryable(keys.SIM_RESET, Pose2D, partial(self.reset, port), self.refuse)

    @property
    def time_scale(self) -> float:
        """As Clock and SimStatus carry it: 0 in lockstep (as fast as the loop answers)."""
        return 0.0 if self.lockstep else self.config.sim.time_scale

    # ---------------------------------------------------------- inputs
    def reply(self, message: str, ok: bool = True, obstacle_id: int | None = None) -> SimControlReply:
        """A SimControlReply saying `message`, with the sim time and whether the sim is paused."""
        return SimControlReply(ok=ok, message=message, stamp=self.sim.time, paused=self.paused,
                               obstacle_id=obstacle_id)

    def refuse(self, reason: str) -> SimControlReply:
        """The reply to a refused query, saying why."""
        return self.reply(reason, ok=False)

    def set_paused(self, paused: bool) -> SimControlReply:
        """Pause or resume the world; every car's state goes out at once."""
        changed = paused != self.paused
        self.paused = paused
        self._anchor()
        self.publish_states()
        verb = "paused" if paused else "running"
        return self.reply(verb if changed else f"already {verb}")

    def reset(self, port: CarPort, pose: Pose2D) -> SimControlReply:
        """Place `port`'s car at rest at `pose`; a pose on a wall, an obstacle or (in a fleet) another car raises
        ValueError, so the query is refused."""
        place = Pose(pose.x, pose.y, pose.yaw)
        if self.config.fleet is None:
            self.sim.reset(place)  # ValueError (overlap) -> refused
        else:
            self.config.fleet.reset(port.prefix.rstrip("/"), place)  # not onto another car either
        port.publish_state(self.paused)
        return self.reply(f"car placed at ({pose.x:g}, {pose.y:g}, {pose.yaw:g})")

    def add_obstacle(self, obstacle: Obstacle) -> SimControlReply:
        """Add a round obstacle to the world; the reply carries its id."""
        obstacle_id = self.sim.world.add_obstacle(obstacle.x, obstacle.y, obstacle.radius)
        return self.reply(f"obstacle {obstacle_id} added", obstacle_id=obstacle_id)

    def remove_obstacle(self, request: ObstacleId) -> SimControlReply:
        """Remove obstacle `request.id`; a KeyError (no such id) is refused."""
        self.sim.world.remove_obstacle(request.id)  # KeyError (no such id) -> refused
        return self.reply(f"obstacle {request.id} removed", obstacle_id=request.id)

    # ------------------------------------------------------------ loop
    def _anchor(self) -> None:
        self.anchor_wall, self.anchor_step = time.monotonic(), self.step_count

    def run(self) -> None:
        """Announce, then step until shutdown: in real time or lockstep (after every loop service's first account), idle
        while paused."""
        self.publish_states()
        self.node.announce()
        for port in self.ports if self.config.fleet is not None else ():
            self.node.announce_as(port.prefix)  # each car's stack sees its sim (alive/sim under its name)
        self.node.log.info("map %s, %s, %s, %s clock", self.config.map_name,
                           ", ".join(f"{p.prefix or 'start '}{p.sim.truth.pose}" for p in self.ports),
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

    def put_clock(self) -> None:
        """Send every car the clock of this instant."""
        clock = Clock(stamp=self.sim.time, time_scale=self.time_scale)
        for port in self.ports:
            port.clock_pub.put(clock)

    def sense(self) -> bool:
        """Send the scans due now and take this instant's, if it is one; whether it was."""
        for port in self.ports:
            port.publish_due_scans()
        scan_instant = self.step_count % self.steps_per_scan == 0
        if scan_instant:
            for port in self.ports:
                port.take_scan(self.paused)
        return scan_instant

    def step_realtime(self) -> None:
        """One physics step, then input until the step's wall deadline at the time scale."""
        dt, scale = self.config.sim.physics_dt, self.config.sim.time_scale
        if not self.advance():
            return
        if self.step_count % self.steps_per_clock == 0:
            self.put_clock()
        self.sense()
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
        # Every car's LiDAR turns at one rate (configure checks it): their scans are due together.
        goes_out = self.ports[0].scan_due() or (scan_instant and self.config.lidar.latency <= TIME_EPS)
        if goes_out:  # the clock first: the mux and safety see the instant before its scan's answers
            self.put_clock()
        self.sense()
        # Where lockstep's wall time goes (benchmarks.lockstep_rate): physics, sensing and sending,
        # then waiting for the loop (await_loop).
        self.node.counters.add_all(("lockstep.physics_ns", stepped - started),
                                   ("lockstep.sensing_ns", time.perf_counter_ns() - stepped))
        if goes_out:
            self.await_loop()

    def advance(self) -> bool:
        """One physics step; False if the run is over there (then paused, its last state sent)."""
        self.step_count += 1
        dt = self.config.sim.physics_dt
        if self.config.fleet is None:
            self.sim.step(dt)
        else:
            self.config.fleet.step(dt)
        if self.appearing:
            self.drop_in_obstacles()
        reason = self.end_of_run()
        if reason is None:
            return True
        self.end_reason = reason
        self.node.log.info("run over at %.3f s: %s; paused", self.sim.time, reason)
        self.publish_states(hashed=True)  # the run's last state, still running: the state the end is judged on
        self.paused = True
        self.next_status = 0.0  # say so at once
        return False

    def end_of_run(self) -> str | None:
        """Why the run ends now: the one car's reason; a fleet's time limit, or its first car's reason,
        named (a collision, say)."""
        end = self.config.end
        if self.config.fleet is None:
            return end.reason(self.sim.time, self.sim.truth)
        if end.time_limit is not None and self.sim.time >= end.time_limit - TIME_EPS:
            return "time limit"
        for port in self.ports:
            reason = self.car_end.reason(port.sim.time, port.sim.truth)
            if reason is not None:
                return f"{port.prefix.rstrip('/')}: {reason}"
        return None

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

    def quiet(self) -> Shortfall | None:
        """None once every car's control loop is quiet; else the first car's shortfall."""
        for port in self.ports:
            shortfall = port.shortfall()
            if shortfall is not None:
                return shortfall
        return None

    def check_loop(self) -> None:
        """After each item the node handled: in a barrier, wake the loop once the control loop is quiet."""
        if self.awaiting_loop and self.quiet() is None:
            self.node.wake()

    def await_accounts(self) -> None:
        """Before the first lockstep step: an account from every service of the loop, so the barrier
        knows where each one's counting starts."""
        deadline = time.monotonic() + self.config.lockstep.start_timeout
        while self.node.running:
            absent = [port.prefix + name for port in self.ports for name in port.lockstep_barrier.absent()]
            if not absent:
                break
            if time.monotonic() >= deadline:
                self.fail(f"lockstep: no account from {', '.join(absent)} within "
                          f"{self.config.lockstep.start_timeout:g} s of the start (is it running, on this bus?)")
            self.node.spin_once(0.05)
        for port in self.ports:
            port.begin_barrier()

    def await_loop(self) -> None:
        """Handle input until every car's control loop has consumed what this scan set off, then start the next barrier;
        a loop that has not within `answer_timeout` s fails the run."""
        timeout = self.config.lockstep.answer_timeout
        started = time.perf_counter_ns()
        deadline = time.monotonic() + timeout
        self.awaiting_loop = True
        try:
            while self.node.running:
                shortfall = self.quiet()
                if shortfall is None:
                    for port in self.ports:
                        port.begin_barrier()
                        port.answered = True  # the loop has said all it will about this scan: nothing is late
                    # Where lockstep's wall time goes: waiting for the loop, against the sim's own steps.
                    self.node.counters.add_all(("lockstep.barriers", 1),
                                               ("lockstep.wait_ns", time.perf_counter_ns() - started))
                    return
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    late = next(p for p in self.ports if p.shortfall() is not None)
                    self.fail(f"lockstep: the scan stamped {late.awaiting:.3f} s got no full answer within "
                              f"{timeout:g} s: {late.prefix}{shortfall}")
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

    def publish_states(self, hashed: bool = False) -> None:
        """Every car's ground truth now (`hashed`: a state of the run, into its trajectory hash)."""
        for port in self.ports:
            port.publish_state(self.paused, hashed)

    def publish_status(self) -> None:
        """Every car's SimStatus (and a fleet's FleetStatus), at most once every STATUS_PERIOD_S of wall time."""
        now = time.monotonic()
        if now < self.next_status:
            return
        self.next_status = now + STATUS_PERIOD_S
        shared = dict(map=self.config.map_name, paused=self.paused, time_scale=self.time_scale,
                      clock=self.config.sim.clock, lockstep_error=self.lockstep_error, end_reason=self.end_reason,
                      realtime_factor=(self.run_sim_s / self.run_wall_s) if self.run_wall_s > 0 else None,
                      overruns=self.node.counters["overruns"])
        for port in self.ports:
            port.publish_status(shared)
        fleet = self.config.fleet
        if fleet is not None:
            self.fleet_pub.put(FleetStatus(
                stamp=self.sim.time, cars=sorted(fleet.cars),
                closest=[CarPair(cars=pair, gap=gap) for pair, gap in sorted(fleet.closest.items())],
                contacts=[CarContact(stamp=c.time, cars=c.cars, x=c.point[0], y=c.point[1]) for c in fleet.contacts]))


def run(node: Node, config: SimConfig) -> None:
    """Serve as the sim until shutdown."""
    SimService(node, config).run()
