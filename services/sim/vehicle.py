"""The car's motion: actuators (command delay, acceleration, braking and
steering-rate limits, as the VESC and servo impose them) and the kinematic
bicycle model at the rear axle.

Within one physics step the steering is held and the speed changes linearly,
so the path over the step is exactly a circular arc of length (v0 + v1)/2 * dt
and curvature tan(steering)/wheelbase: `advance_arc` integrates it exactly."""
from __future__ import annotations

import math
from collections import deque

from runtime.params import CarParams
from services.sim.geometry import Pose

STRAIGHT_EPS = 1e-9  # |curvature| below this: drive straight (avoids R = inf)


def wrap_angle(angle: float) -> float:
    """The same angle in (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def advance_arc(pose: Pose, distance: float, curvature: float) -> Pose:
    if abs(curvature) < STRAIGHT_EPS:
        return Pose(pose.x + distance * math.cos(pose.yaw), pose.y + distance * math.sin(pose.yaw),
                    wrap_angle(pose.yaw))
    yaw = pose.yaw + distance * curvature
    radius = 1.0 / curvature
    return Pose(pose.x + radius * (math.sin(yaw) - math.sin(pose.yaw)),
                pose.y - radius * (math.cos(yaw) - math.cos(pose.yaw)), wrap_angle(yaw))


def _toward(value: float, target: float, max_change: float) -> float:
    return target if abs(target - value) <= max_change else value + math.copysign(max_change, target - value)


class Actuators:
    """Turns commands into the speed and steering the wheels actually have."""

    def __init__(self, car: CarParams) -> None:
        self.car = car
        self.speed = 0.0
        self.steering = 0.0
        self.target = (0.0, 0.0)  # the command in effect (after the delay)
        self.last_command = (0.0, 0.0)  # the latest command received, clamped
        self._pending: deque[tuple[float, float, float]] = deque()  # (effective_at, speed, steering)

    def command(self, now: float, speed: float, steering: float) -> None:
        """A command received at sim time `now` takes effect `command_delay` later, clamped to the limits."""
        speed, steering = self.car.within_limits(speed, steering)
        self.last_command = (speed, steering)
        self._pending.append((now + self.car.command_delay, speed, steering))

    def brake(self) -> None:
        """Brake to rest at the braking limit from now on, steering held (the
        watchdog's stop: no pending command is obeyed)."""
        self._pending.clear()
        self.target = (0.0, self.target[1])
        self.last_command = (0.0, self.target[1])

    def stop_now(self) -> None:
        self.speed, self.steering, self.target, self.last_command = 0.0, 0.0, (0.0, 0.0), (0.0, 0.0)
        self._pending.clear()

    def step(self, now: float, dt: float) -> tuple[float, float, float]:
        """Advance the actuators over [now, now + dt]; returns (distance, steering, end speed)."""
        while self._pending and self._pending[0][0] <= now + 1e-12:
            self.target = self._pending.popleft()[1:]
        c = self.car
        target_speed, target_steering = self.target
        self.steering = _toward(self.steering, target_steering, c.max_steering_rate * dt)
        v0 = self.speed
        # Speeding up (|v| grows, same direction) is limited by max_acceleration,
        # anything that reduces |v| or reverses by max_deceleration. The speed
        # ramps at the limit until it reaches the target, then holds: the
        # distance below is the exact integral of that profile.
        accelerating = target_speed * v0 >= 0 and abs(target_speed) > abs(v0)
        limit = c.max_acceleration if accelerating else c.max_deceleration
        ramp = min(dt, abs(target_speed - v0) / limit)
        v1 = _toward(v0, target_speed, limit * ramp)
        self.speed = v1
        return (v0 + v1) / 2 * ramp + v1 * (dt - ramp), self.steering, v1
