"""The stack's pure cores in one process, in lockstep: sim -> perception ->
wall follower -> sim, no bus, no mux. Deterministic and as fast as the CPU,
for tuning and for closed-loop unit tests of the controllers. It is not the
system: the experiments and integration tests run the real processes."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.params import CarParams, LidarParams, PerceptionParams, SimParams, WallFollowerParams, load, whole_steps
from schemas import FollowerMode, Odometry, VehicleState
from services.perception.estimate import Perception
from services.sim.geometry import Pose
from services.sim.simulator import Simulator
from services.sim.world import World
from services.wall_follower.followers import make_follower


@dataclass
class LoopResult:
    states: list[VehicleState]
    modes: list[FollowerMode]


def run_loop(world: World, start: Pose, follower: WallFollowerParams, duration: float,
             end: tuple[float, float, float] | None = None, car: CarParams | None = None, seed: int = 0,
             on_scan=None, lidar: LidarParams | None = None) -> LoopResult:
    car = car or load(CarParams)
    lidar = lidar or load(LidarParams)
    sim_params, perception = load(SimParams), load(PerceptionParams)
    sim = Simulator(world, car, lidar, start, seed)
    controller = make_follower(follower, car)
    perceiver = Perception(perception, car, sim.lidar.beam_angles)
    dt = sim_params.physics_dt
    per_scan = whole_steps(1.0 / lidar.rate_hz, dt, "LiDAR period")
    states, modes, step = [], [], 0
    while sim.time < duration and not sim.truth.collided:
        sim.step(dt)
        step += 1
        if step % per_scan and not sim.truth.collided:  # a crash is recorded at once
            continue
        ranges = sim.scan()
        ranges = np.where(np.isfinite(ranges), ranges, np.nan)
        odometry = Odometry(stamp=sim.time, speed=sim.truth.speed, steering_angle=sim.truth.steering)
        wall = perceiver.update(sim.time, ranges, odometry)
        plan = controller.update(wall)
        sim.set_command(plan.speed, plan.steering_angle)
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
    return LoopResult(states, modes)
