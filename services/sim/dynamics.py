"""The single-track model with slipping tires (pure): CommonRoad's vehicle_dynamics_st as f1tenth_gym
integrates it, each axle's lateral force held to the friction limit, so past mu g the car slides; the
kinematic bicycle at low speed. The model and its integration: docs/services/sim.md."""
from __future__ import annotations

import math
from dataclasses import dataclass

from runtime.params import SingleTrackParams
from services.sim.geometry import Pose

G = 9.81  # m/s^2, as CommonRoad and f1tenth_gym take gravity


@dataclass(frozen=True)
class BodyState:
    """The car at its centre of gravity."""

    x: float
    y: float
    yaw: float
    slip_angle: float = 0.0  # rad, beta
    yaw_rate: float = 0.0  # rad/s


@dataclass(frozen=True)
class Motion:
    """What a step ends with, besides the state: the lateral acceleration (m/s^2, left positive) and
    whether an axle was at its friction limit (sliding)."""

    lateral_acceleration: float
    sliding: bool


def kinematic_slip(p: SingleTrackParams, steering: float) -> float:
    """The slip angle at the centre of gravity of a car whose wheels do not slip."""
    return math.atan(math.tan(steering) * p.cog_to_rear_axle / (p.cog_to_front_axle + p.cog_to_rear_axle))


def is_kinematic(p: SingleTrackParams, speed: float) -> bool:
    """Whether the car moves as the kinematic bicycle at `speed` (m/s): below `kinematic_below`, reversing included."""
    return speed < p.kinematic_below  # reversing too: the recovery's slow legs


def axle_forces(p: SingleTrackParams, s: BodyState, speed: float, accel: float,
                steering: float) -> tuple[float, float, bool]:
    """Lateral force of the front and rear axle (N), linear in the slip angle up to mu times the axle's
    normal load (with the load moved rearward by accelerating), and whether either is at that limit."""
    wheelbase = p.cog_to_front_axle + p.cog_to_rear_axle
    load_front = p.mass * (G * p.cog_to_rear_axle - accel * p.cog_height) / wheelbase
    load_rear = p.mass * (G * p.cog_to_front_axle + accel * p.cog_height) / wheelbase
    alpha_front = steering - s.slip_angle - p.cog_to_front_axle * s.yaw_rate / speed
    alpha_rear = -s.slip_angle + p.cog_to_rear_axle * s.yaw_rate / speed
    front = p.friction * p.cornering_front * load_front * alpha_front
    rear = p.friction * p.cornering_rear * load_rear * alpha_rear
    limit_front, limit_rear = p.friction * max(load_front, 0.0), p.friction * max(load_rear, 0.0)
    sliding = abs(front) > limit_front or abs(rear) > limit_rear
    return (max(-limit_front, min(limit_front, front)), max(-limit_rear, min(limit_rear, rear)), sliding)


def derivatives(p: SingleTrackParams, s: BodyState, speed: float, accel: float,
                steering: float) -> tuple[float, float, float, float, float]:
    """d/dt of (x, y, yaw, slip angle, yaw rate) in the dynamic regime."""
    front, rear, _ = axle_forces(p, s, speed, accel, steering)
    heading = s.yaw + s.slip_angle
    return (speed * math.cos(heading), speed * math.sin(heading), s.yaw_rate,
            (front + rear) / (p.mass * speed) - s.yaw_rate,
            (p.cog_to_front_axle * front - p.cog_to_rear_axle * rear) / p.yaw_inertia)


def _moved(s: BodyState, k: tuple[float, ...], h: float) -> BodyState:
    return BodyState(s.x + h * k[0], s.y + h * k[1], s.yaw + h * k[2], s.slip_angle + h * k[3], s.yaw_rate + h * k[4])


def rk4(p: SingleTrackParams, s: BodyState, v0: float, v1: float, steering: float, dt: float) -> BodyState:
    """One classic Runge-Kutta step of the dynamic regime, the speed linear from v0 to v1."""
    accel = (v1 - v0) / dt
    mid = (v0 + v1) / 2
    k1 = derivatives(p, s, v0, accel, steering)
    k2 = derivatives(p, _moved(s, k1, dt / 2), mid, accel, steering)
    k3 = derivatives(p, _moved(s, k2, dt / 2), mid, accel, steering)
    k4 = derivatives(p, _moved(s, k3, dt), v1, accel, steering)
    k = tuple((a + 2 * b + 2 * c + d) / 6 for a, b, c, d in zip(k1, k2, k3, k4))
    return _moved(s, k, dt)


def kinematic_step(p: SingleTrackParams, s: BodyState, v0: float, v1: float, steering: float,
                   dt: float) -> BodyState:
    """The wheels rolling without slip: the centre of gravity on the circle the steering sets, exactly."""
    beta = kinematic_slip(p, steering)
    wheelbase = p.cog_to_front_axle + p.cog_to_rear_axle
    distance = (v0 + v1) / 2 * dt
    curvature = math.cos(beta) * math.tan(steering) / wheelbase  # of the centre of gravity's path
    turn = distance * curvature
    heading = s.yaw + beta
    if abs(turn) < 1e-12:
        x, y = s.x + distance * math.cos(heading), s.y + distance * math.sin(heading)
    else:
        x = s.x + (math.sin(heading + turn) - math.sin(heading)) / curvature
        y = s.y - (math.cos(heading + turn) - math.cos(heading)) / curvature
    return BodyState(x, y, s.yaw + turn, beta, v1 * curvature)


def step(p: SingleTrackParams, s: BodyState, v0: float, v1: float, steering: float,
         dt: float) -> tuple[BodyState, Motion]:
    """The body after `dt` with the steering held and the speed from v0 to v1."""
    if is_kinematic(p, min(v0, v1)):
        moved = kinematic_step(p, s, v0, v1, steering, dt)
        return moved, Motion(v1 * moved.yaw_rate, False)
    moved = rk4(p, s, v0, v1, steering, dt)
    accel = (v1 - v0) / dt
    front, rear, sliding = axle_forces(p, moved, v1, accel, steering)
    return moved, Motion((front + rear) / p.mass, sliding)


def rear_axle(p: SingleTrackParams, s: BodyState) -> Pose:
    """The pose the rest of the sim speaks of (the rear axle's, REP 103 base_link of the MIT car)."""
    return Pose(s.x - p.cog_to_rear_axle * math.cos(s.yaw), s.y - p.cog_to_rear_axle * math.sin(s.yaw),
                math.atan2(math.sin(s.yaw), math.cos(s.yaw)))


def at_rear_axle(p: SingleTrackParams, pose: Pose) -> BodyState:
    """The body at rest whose rear axle is at `pose`."""
    return BodyState(pose.x + p.cog_to_rear_axle * math.cos(pose.yaw),
                     pose.y + p.cog_to_rear_axle * math.sin(pose.yaw), pose.yaw)
