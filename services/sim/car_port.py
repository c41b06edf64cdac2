"""One simulated car's side of the bus: the keys it publishes and obeys under its prefix (none for
the one car of a stack, `car1/` for a car of a fleet), its scans in flight, its late-command
accounting, its trajectory hash and its lockstep barrier. The sim node (services/sim/node.py)
steps the world and drives one port per car."""
from __future__ import annotations

import hashlib
import struct
from collections import deque
from typing import Callable

import numpy as np

from runtime import keys
from runtime.bus import CONTROL_PRIORITY, Node
from runtime.params import LockstepParams
from runtime.sim_time import TIME_EPS
from schemas import (
    Clock,
    DriveCommand,
    LaserScan,
    LoopAck,
    Odometry,
    PlacedObstacle,
    SimStatus,
    VehicleState,
)
from services.sim.lockstep import LoopBarrier, Shortfall
from services.sim.simulator import Simulator


class CarPort:
    """One simulated car's side of the bus: its keys under `prefix`, its scans in flight (the LiDAR's latency), its
    late-command count, its trajectory hash and, in lockstep, its barrier."""

    def __init__(self, node: Node, prefix: str, sim: Simulator, lockstep: LockstepParams | None,
                 truth_fan_beams: int) -> None:
        self.node, self.prefix, self.sim = node, prefix, sim
        self.car, self.lidar, self.truth_fan_beams = sim.car, sim.lidar.params, truth_fan_beams
        # Late-command accounting: the stamp of the last scan, and whether a
        # drive command answering it (stamped at or after it) has arrived.
        self.awaiting: float | None = None
        self.answered = True
        self.scans = 0
        # (due, stamp, measured ranges): the LiDAR's latency; a sweeping LiDAR's ranges (None here) are
        # cast once its sweep is over, each beam from the pose of its own time.
        self.pending_scans: deque[tuple[float, float, np.ndarray | None]] = deque()
        self.late_commands = 0
        self._mit: tuple[float | None, float | None] = (None, None)  # MIT test measure of the last scan
        self.states = 0
        self.trajectory = hashlib.sha256()  # over every state published while running
        self.barrier = LoopBarrier(lockstep.services) if lockstep is not None else None
        self.scan_pub = self.publisher(keys.SCAN, LaserScan)
        self.clock_pub = self.publisher(keys.CLOCK, Clock)
        self.state_pub = self.publisher(keys.SIM_STATE, VehicleState)
        self.odom_pub = self.publisher(keys.ODOM, Odometry)
        self.status_pub = self.publisher(keys.SIM_STATUS, SimStatus)
        node.subscribe(self.key(keys.DRIVE_OUT), DriveCommand, self.on_drive, depth=4)
        if self.barrier is not None:
            node.subscribe(self.key(keys.LOOP_ACK.format(service="*")), LoopAck, self.barrier.on_ack, depth=64)

    def key(self, relative: str) -> str:
        """`relative` under this car's prefix."""
        return self.prefix + relative

    def publisher(self, relative: str, model: type):
        """The node's publisher of this car's `relative` key, at the control loop's priority where it is one."""
        return self.node.publisher(self.key(relative), model,
                                   priority=CONTROL_PRIORITY if relative in keys.CONTROL_LOOP else None)

    def queryable(self, relative: str, request: type | None, handler: Callable, refuse: Callable) -> None:
        """Answer queries on this car's `relative` key (Node.queryable)."""
        self.node.queryable(self.key(relative), request, handler, refuse)

    # ---------------------------------------------------------- inputs
    def on_drive(self, command: DriveCommand) -> None:
        """Obey a command from drive/out; one that would move the car but is older than the watchdog's timeout is
        ignored and counted. One stamped at or after the last scan answers it."""
        if not self.sim.set_command(command.speed, command.steering_angle, command.stamp):
            age = self.sim.time - command.stamp
            kind = f"{self.key(keys.DRIVE_OUT)}.stale"
            self.node.counters.add(kind)
            self.node.warn(kind, f"ignored a drive command {age:.3f} s old (the watchdog's timeout is "
                                 f"{self.car.command_timeout:g} s)")
            return
        if self.awaiting is not None and command.stamp >= self.awaiting:
            self.answered = True

    # -------------------------------------------------------- lockstep
    def own_counts(self) -> tuple[dict[str, int], dict[str, int]]:
        """The sim's own (sent, consumed) on this car's keys, relative to its prefix, as its loop's
        services count theirs."""
        sent, consumed = self.node.loop_counts()
        if not self.prefix:
            return sent, consumed
        n = len(self.prefix)
        return ({k[n:]: v for k, v in sent.items() if k.startswith(self.prefix)},
                {k[n:]: v for k, v in consumed.items() if k.startswith(self.prefix)})

    @property
    def lockstep_barrier(self) -> LoopBarrier:
        """The car's barrier; only a lockstep sim's ports have one."""
        if self.barrier is None:
            raise RuntimeError("not a lockstep run: no barrier")
        return self.barrier

    def shortfall(self) -> Shortfall | None:
        """What this car's control loop has not yet consumed (its barrier, with the sim's own counts); None once it is
        quiet."""
        return self.lockstep_barrier.shortfall(*self.own_counts())

    def begin_barrier(self) -> None:
        """Start this car's next barrier from the accounts as they are now."""
        self.lockstep_barrier.begin(*self.own_counts())

    # ----------------------------------------------------------- scans
    def scan_due(self) -> bool:
        """Whether the oldest scan in flight is due out now."""
        return bool(self.pending_scans) and self.pending_scans[0][0] <= self.sim.time + TIME_EPS

    def take_scan(self, paused: bool) -> None:
        """The LiDAR's scan of this instant, with the ground truth and odometry of the instant sent
        before it (whoever pairs them by stamp has them first), out once its latency is over (at once
        with none). A scan due now went out before: its answers start while this one is cast."""
        self.scans += 1
        lidar = self.lidar
        true_ranges = self.sim.lidar.true_ranges(self.sim.world, self.sim.truth.pose)
        self._mit = self.sim.lidar.mit_mean_abs_y(true_ranges)  # the ground truth's measure: of this instant
        measured = None if lidar.sweep else self.sim.lidar.measure(true_ranges)
        self.publish_state(paused, hashed=True)
        t = self.sim.truth
        self.odom_pub.put(Odometry(stamp=self.sim.time, speed=t.speed, steering_angle=t.steering))
        due = self.sim.time + max(lidar.latency, lidar.sweep_duration)  # not before its last beam is taken
        self.pending_scans.append((due, self.sim.time, measured))
        self.publish_due_scans()

    def laser_scan(self, stamp: float, ranges: np.ndarray) -> LaserScan:
        """The LaserScan of `ranges` taken at `stamp`, with this car's LiDAR geometry."""
        lidar = self.lidar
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

    # ----------------------------------------------------------- truth
    def publish_state(self, paused: bool, hashed: bool = False) -> None:
        """The ground truth now; `hashed`: a state of the run itself (each scan's, and the last),
        counted into its trajectory hash; not one sent on a query (pause, reset), whose wall time
        is anyone's."""
        t = self.sim.truth
        left, right = self.sim.wall_distances(self.truth_fan_beams)
        mit_left, mit_right = self._mit
        self.states += 1
        if hashed:
            self.trajectory.update(struct.pack("<7d?", self.sim.time, t.pose.x, t.pose.y, t.pose.yaw, t.speed,
                                               t.steering, t.distance, t.collided))
        self.state_pub.put(VehicleState(
            stamp=self.sim.time, x=t.pose.x, y=t.pose.y, yaw=t.pose.yaw, speed=t.speed, steering_angle=t.steering,
            collided=t.collided, collision_point=t.collision_point, distance_driven=t.distance,
            wall_distance_left=left, wall_distance_right=right, obstacle_clearance=self.sim.take_min_clearance(),
            mit_mean_abs_y_left=mit_left, mit_mean_abs_y_right=mit_right, paused=paused,
            watchdog=self.sim.watchdog.engaged, slip_angle=t.slip_angle, yaw_rate=t.yaw_rate,
            lateral_acceleration=t.lateral_acceleration, sliding=t.sliding))

    def publish_status(self, shared: dict) -> None:
        """This car's SimStatus: `shared` holds the world's fields (map, clock, pause, end, rate)."""
        rest = self.sim.truth.came_to_rest
        watchdog = self.sim.watchdog
        self.status_pub.put(SimStatus(
            **shared, stamp=self.sim.time, states=self.states, trajectory_hash=self.trajectory.hexdigest(),
            scans=self.scans, late_commands=self.late_commands, watchdog_stops=watchdog.trips,
            watchdog_engaged=watchdog.engaged, watchdog_tripped_at=watchdog.tripped_at,
            came_to_rest_at=rest[0] if rest else None, distance_at_rest=rest[1] if rest else None,
            recent_rests=list(self.sim.truth.rests),
            obstacles=[PlacedObstacle(id=i, x=x, y=y, radius=r) for i, x, y, r in self.sim.world.obstacle_items()]))
