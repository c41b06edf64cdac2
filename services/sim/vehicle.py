"""The car's motion: actuators as the VESC and the servo behave (the command
delay; the VESC's speed loop, a first-order lag held to the acceleration and
braking limits; the servo, which takes a new position once a PWM frame and
turns at its rate limit) and the kinematic bicycle model at the rear axle.

Within one physics step the steering is held, so the path over the step is a
circular arc of curvature tan(steering)/wheelbase whose length is the exact
integral of the speed loop's profile: `advance_arc` integrates it exactly."""
from __future__ import annotations

import math
from collections import deque

from runtime.params import CarParams
from services.sim.geometry import Pose

STRAIGHT_EPS = 1e-9  # |curvature| below this: drive straight (avoids R = inf)
FRAME_EPS = 1e-9  # a step that starts on a frame boundary is in that frame, whatever the float rounding


def wrap_angle(angle: float) -> float:
    """The same angle in (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def advance_arc(pose: Pose, distance: float, curvature: float) -> Pose:
    """`pose` after `distance` m (negative: backwards) along an arc of `curvature` (1/m), its yaw in (-pi, pi]."""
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
        self.servo_setpoint = 0.0  # the steering the servo was told at its last frame
        self._servo_frame: int | None = None  # the index of that frame (sim time * frame rate)

    def command(self, now: float, speed: float, steering: float) -> None:
        """A command received at sim time `now` takes effect `command_delay` later, clamped to the limits."""
        speed, steering = self.car.within_limits(speed, steering)
        self.last_command = (speed, steering)
        self._pending.append((now + self.car.command_delay, speed, steering))

    def brake(self) -> None:
        """Brake to rest through the speed loop from now on, steering held (the
        watchdog's stop: no pending command is obeyed)."""
        self._pending.clear()
        self.target = (0.0, self.target[1])
        self.last_command = (0.0, self.target[1])

    def stop_now(self) -> None:
        """Stop dead: speed, steering, the servo and every pending command cleared (a reset, a crash)."""
        self.speed, self.steering, self.target, self.last_command = 0.0, 0.0, (0.0, 0.0), (0.0, 0.0)
        self.servo_setpoint, self._servo_frame = 0.0, None
        self._pending.clear()

    def step(self, now: float, dt: float) -> tuple[float, float, float]:
        """Advance the actuators over [now, now + dt]; returns (distance, steering, end speed)."""
        while self._pending and self._pending[0][0] <= now + 1e-12:
            self.target = self._pending.popleft()[1:]
        c = self.car
        target_speed, target_steering = self.target
        # The servo reads its PWM pulse once a frame: a steering set between frames waits for the next.
        # Frames are counted from sim time 0 (a reset that moves time back starts them over).
        frame = math.floor(now * c.servo_frame_rate + FRAME_EPS)
        if frame != self._servo_frame:
            self._servo_frame, self.servo_setpoint = frame, target_steering
        self.steering = _toward(self.steering, self.servo_setpoint, c.max_steering_rate * dt)
        distance, self.speed = speed_loop(c, self.speed, target_speed, dt)
        return distance, self.steering, self.speed


def speed_loop(car: CarParams, v0: float, target: float, dt: float) -> tuple[float, float]:
    """The VESC's speed loop over one step from v0 toward `target`: (distance, end speed), integrated
    exactly. The loop asks gain * (target - v) of acceleration, held to the limit: speeding up (|v|
    grows, same direction) by max_acceleration, anything that reduces |v| or reverses by
    max_deceleration. So the speed ramps at the limit down to the knee, where the demand falls
    under it, then decays exponentially; within one ERPM of the target it is there."""
    accelerating = target * v0 >= 0 and abs(target) > abs(v0)
    limit, gain = ((car.max_acceleration, car.accelerating_gain) if accelerating
                   else (car.max_deceleration, car.braking_gain))
    error = target - v0
    if abs(error) <= car.speed_resolution:
        return target * dt, target
    distance, knee = 0.0, limit / gain  # |error| below the knee: the loop is not at its limit
    if abs(error) > knee:
        ramp = min(dt, (abs(error) - knee) / limit)
        v1 = v0 + math.copysign(limit * ramp, error)
        distance, dt, v0 = (v0 + v1) / 2 * ramp, dt - ramp, v1
        error = target - v0
        if dt <= 0.0:
            return distance, v0
    decay = math.exp(-gain * dt)
    v1 = target - error * decay
    distance += target * dt - error * (1.0 - decay) / gain
    return distance, (target if abs(target - v1) <= car.speed_resolution else v1)
