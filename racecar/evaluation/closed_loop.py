"""The stack's pure cores in one process, in lockstep: sim -> perception ->
wall follower -> sim, no bus; with `safety`, the safety controller's core judges
each scan too and, when it engages, its stop replaces the follower's command
(the mux's order). A scan's command reaches the car the LiDAR's latency after the
scan's stamp, as in the stack. Deterministic and as fast as the CPU,
for tuning and for closed-loop unit tests of the controllers. It is not the
system: the experiments and integration tests run the real processes."""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from runtime.params import (
    CarParams,
    LidarParams,
    PerceptionParams,
    SafetyParams,
    SimParams,
    WallFollowerParams,
    load,
    whole_steps,
)
from schemas import FollowerMode, Odometry, VehicleState
from services.perception.estimate import Perception
from services.safety.assessment import Assessment, Motion
from services.safety.policies import make_policy
from services.sim.geometry import Pose
from services.sim.simulator import Simulator
from services.sim.world import World
from services.wall_follower.followers import make_follower

TIME_SLACK_S = 1e-9  # sim seconds: a command due at this step's time is due, whatever the rounding


@dataclass(frozen=True)
class SafetyStop:
    """The safety controller engaging: when, what it judged, and what the follower was doing."""

    stamp: float
    assessment: Assessment
    mode: FollowerMode
    speed: float  # m/s, the car's
    requested_speed: float  # m/s, the follower's last command


@dataclass
class LoopResult:
    states: list[VehicleState]
    modes: list[FollowerMode]
    safety_stops: list[SafetyStop] = field(default_factory=list)  # with `safety`: each time it engaged


def run_loop(world: World, start: Pose, follower: WallFollowerParams, duration: float,
             end: tuple[float, float, float] | None = None, car: CarParams | None = None, seed: int = 0,
             on_scan=None, lidar: LidarParams | None = None, safety: SafetyParams | None = None) -> LoopResult:
    car = car or load(CarParams)
    lidar = lidar or load(LidarParams)
    sim_params, perception = load(SimParams), load(PerceptionParams)
    sim = Simulator(world, car, lidar, start, seed)
    controller = make_follower(follower, car)
    perceiver = Perception(perception, car, sim.lidar.beam_angles)
    dt = sim_params.physics_dt
    per_scan = whole_steps(1.0 / lidar.rate_hz, dt, "LiDAR period")
    policy = make_policy(safety, car, 1.0 / lidar.rate_hz) if safety is not None else None
    states, modes, stops, step = [], [], [], 0
    requested, engaged = (0.0, None), False
    # A scan's commands reach the car the LiDAR's latency after its stamp (the stack's scan arrives then).
    pending: deque[tuple[float, tuple[float, float]]] = deque()
    while sim.time < duration and not sim.truth.collided:
        sim.step(dt)
        step += 1
        while pending and pending[0][0] <= sim.time + TIME_SLACK_S:
            sim.set_command(*pending.popleft()[1])
        if step % per_scan and not sim.truth.collided:  # a crash is recorded at once
            continue
        ranges = sim.scan()
        ranges = np.where(np.isfinite(ranges), ranges, np.nan)
        odometry = Odometry(stamp=sim.time, speed=sim.truth.speed, steering_angle=sim.truth.steering)
        wall = perceiver.update(sim.time, ranges, odometry, lidar.time_increment)
        plan = controller.update(wall)
        command = (plan.speed, plan.steering_angle)
        if policy is not None:  # judged on the request before this scan's, as the node is (core.py)
            moving = Motion(odometry.speed, odometry.steering_angle, requested[0], requested[1])
            verdict = policy.assess(sim.time, sim.lidar.beam_angles, ranges, moving, lidar.time_increment)
            if verdict.engaged and not engaged:
                stops.append(SafetyStop(sim.time, verdict, plan.mode, odometry.speed, requested[0]))
            engaged = verdict.engaged
            if engaged:
                held = requested[1] if requested[1] is not None else odometry.steering_angle
                command = (0.0, held)
        requested = (plan.speed, plan.steering_angle)
        if lidar.latency > 0.0:
            pending.append((sim.time + lidar.latency, command))
        else:
            sim.set_command(*command)
        t = sim.truth
        left, right = sim.wall_distances(sim_params.truth_fan_beams)
        state = VehicleState(stamp=sim.time, x=t.pose.x, y=t.pose.y, yaw=t.pose.yaw, speed=t.speed,
                             steering_angle=t.steering, collided=t.collided, distance_driven=t.distance,
                             wall_distance_left=left, wall_distance_right=right)
        states.append(state)
        modes.append(plan.mode)
        if on_scan is not None:
            on_scan(sim, state)
        if end is not None and (t.pose.x - end[0]) ** 2 + (t.pose.y - end[1]) ** 2 <= end[2] ** 2:
            break
    return LoopResult(states, modes, stops)
