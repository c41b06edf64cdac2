"""The predictive safety controller (the seed's future work: a velocity-
dependent threshold and collision prediction): it stops the car when its
footprint, swept along its path, would touch a LiDAR return nearer than the
car needs to stop (the model, the hold: docs/services/safety.md)."""
from __future__ import annotations

import math

import numpy as np

from runtime.frames import to_frame
from runtime.params import CarParams, PredictiveParams, SafetyParams
from runtime.scan_geometry import BeamFan, deskew
from services.safety.assessment import Assessment, Motion
from services.safety.beams import PerBeams
from services.safety.moving import MovingReturns

FOOTPRINT_PAD_M = 0.0  # the footprint is the car's own: the margin is in d_stop
# Slack on the footprint's reach when points are pruned by the path's bounding box: far above the
# rounding of the frame change (about 1e-15 m), far below anything physical, so no point the
# footprint test would find inside is ever pruned.
PRUNE_SLACK_M = 1e-6


def stopping_distance(speed: float, car: CarParams, params: PredictiveParams) -> float:
    """d_stop, m: from a stop decided at `speed` to rest, over the command delay and latency, the speed
    loop's braking, and the margin."""
    return car.braking_distance(speed, car.command_delay + params.latency) + params.margin


def ittc(angles: np.ndarray, ranges: np.ndarray, speed: float, cos: np.ndarray | None = None) -> float | None:
    """min over beams of r / max(-r_dot, 0), with r_dot = -v cos(angle) for a static world;
    `cos`: the angles' cosines, if known already."""
    closing = speed * (np.cos(angles) if cos is None else cos)
    valid = ~np.isnan(ranges) & (closing > 1e-6)
    if not valid.any():
        return None
    return float((ranges[valid] / closing[valid]).min())


def swept_contact(points: np.ndarray, curvature: float, car: CarParams, max_distance: float,
                  step: float, target_curvature: float | None = None, speed: float = 0.0) -> float | None:
    """Arc length (rear axle) at which the footprint, driven forward, first
    touches one of `points` (rear-axle frame, x forward); None if not within
    `max_distance`. The path starts with `curvature` and, if
    `target_curvature` is given, the steering turns toward it at the servo's
    rate, as it will: the command is already on its way."""
    if len(points) == 0:
        return None
    back, front, half = -car.rear_axle_to_back, car.rear_axle_to_front, car.width / 2 + FOOTPRINT_PAD_M
    # Only points the sweep can reach: within max_distance plus the car's reach.
    reach = max_distance + math.hypot(front, half)
    near = points[np.hypot(points[:, 0], points[:, 1]) <= reach]
    if len(near) == 0:
        return None
    s = np.arange(0.0, max_distance + step, step)
    if target_curvature is None or speed <= 0.0:
        kappa = np.full_like(s, curvature)
    else:
        delta0, delta1 = math.atan(curvature * car.wheelbase), math.atan(target_curvature * car.wheelbase)
        turned = car.max_steering_rate * (s / speed)  # how far the servo can have turned by then
        delta = delta0 + np.clip(delta1 - delta0, -turned, turned)
        kappa = np.tan(delta) / car.wheelbase
    yaw = np.concatenate([[0.0], np.cumsum(kappa[:-1] * step)])
    px = np.concatenate([[0.0], np.cumsum(np.cos(yaw[:-1] + kappa[:-1] * step / 2) * step)])
    py = np.concatenate([[0.0], np.cumsum(np.sin(yaw[:-1] + kappa[:-1] * step / 2) * step)])
    # A point inside the footprint at a pose is no farther from that pose's rear axle than the
    # footprint's farthest corner, so no farther than that from the path's bounding box: only such
    # points are tested against every pose below (the walls beside a straight path are not), which
    # changes no result.
    corner = math.hypot(max(front, -back), half) + PRUNE_SLACK_M
    nx, ny = near[:, 0], near[:, 1]
    near = near[(nx >= px.min() - corner) & (nx <= px.max() + corner)
                & (ny >= py.min() - corner) & (ny <= py.max() + corner)]
    if len(near) == 0:
        return None
    # The points in the frame of every swept pose: (poses, points).
    bx, by = to_frame(near[:, 0][None, :], near[:, 1][None, :], px[:, None], py[:, None], yaw[:, None])
    inside = (bx >= back) & (bx <= front) & (np.abs(by) <= half)
    hit = np.flatnonzero(inside.any(axis=1))
    return float(s[hit[0]]) if len(hit) else None


class PredictiveSafety:
    """The predictive stop: it sweeps the car's footprint along its steering arc (turning toward the
    steering commanded) and stops the car when the first contact is nearer than d_stop at the speed a
    stop would take effect at, plus a scan's travel. The stop holds for `min_hold` and until the path
    is clear for d_stop at the requested speed (the car's, if faster) plus `release_margin`. With
    `track_moving`, another car counts wherever it can be until it has stopped. A reverse asked for
    while the car is not moving forward is let through."""

    def __init__(self, params: SafetyParams, car: CarParams, scan_period: float) -> None:
        self.params = tuning = params.section("predictive", PredictiveParams)  # safety.yaml's section `predictive`
        self.car = car
        self.scan_period = scan_period
        self.engaged_since: float | None = None
        self._trig = PerBeams(BeamFan)
        self.moving = MovingReturns(tuning, car, scan_period, params.stale_timeout) if tuning.track_moving else None

    @property
    def engaged(self) -> bool:
        """Whether it is stopping the car."""
        return self.engaged_since is not None

    def assess(self, stamp: float, angles: np.ndarray, ranges: np.ndarray, moving: Motion,
               time_increment: float = 0.0) -> Assessment:
        """`ranges` has NaN for invalid beams; beam i was taken `i * time_increment` after `stamp`."""
        p, car = self.params, self.car
        speed, steering = moving.speed, moving.steering
        requested_speed, requested_steering = moving.requested_speed, moving.requested_steering
        trig = self._trig.of(angles)
        valid = ~np.isnan(ranges)
        r = ranges[valid]
        curvature = math.tan(steering) / car.wheelbase
        x, y = r * trig.cos[valid] + car.lidar_x, r * trig.sin[valid]  # rear-axle frame
        if time_increment > 0.0 and speed != 0.0:  # a sweep: every point in the frame of the stamp
            x, y = deskew(x, y, np.flatnonzero(valid) * time_increment, speed, curvature)
        points = np.column_stack([x, y])
        v = max(speed, 0.0)  # forward motion; reversing is teleop's business
        # Speed when a stop issued now takes effect: it may still be rising toward the request.
        v_effect = v + max(0.0, min(requested_speed - v, car.max_acceleration * (car.command_delay + p.latency)))
        if self.moving is not None:  # another car: where it can be until it has stopped, not where it is
            our_stop_time = car.command_delay + p.latency + self.scan_period + car.braking_time(v_effect)
            velocity = self.moving.velocities(stamp, points, speed, curvature)
            points = self.moving.reach(points, velocity, our_stop_time)
        needed = stopping_distance(v_effect, car, p) + v_effect * self.scan_period
        release_needed = stopping_distance(max(requested_speed, v_effect), car, p) + p.release_margin
        horizon = max(needed, release_needed) + p.sweep_step
        target = math.tan(requested_steering) / car.wheelbase if requested_steering is not None else None
        distance = swept_contact(points, curvature, car, min(horizon, p.max_check_distance), p.sweep_step,
                                 target, v)
        measured = {"min_range": float(r.min()) if len(r) else None, "stop_distance": needed,
                    "path_distance": distance, "ittc": ittc(angles, ranges, v, trig.cos)}
        if requested_speed < 0.0 and speed <= 0.0:
            # Backing away from what is ahead: stopping it would hold the car against the obstacle for
            # good (the follower's multi-point turn backs only through space its local map saw free).
            self.engaged_since = None
            return Assessment(False, "reversing: the path ahead is not in the way", **measured)
        if self.engaged_since is not None:
            clear = (distance is None or distance > release_needed) and stamp - self.engaged_since >= p.min_hold
            if clear:
                self.engaged_since = None
                return Assessment(False, "path clear: released", **measured)
            return Assessment(True, _why(distance, release_needed, "holding"), **measured)
        if distance is not None and distance <= needed:
            self.engaged_since = stamp
            return Assessment(True, _why(distance, needed, "stop"), **measured)
        return Assessment(False, "clear", **measured)

    def stale(self, stamp: float) -> None:
        """No scans: engaged (fail-safe) from `stamp` until the path is seen clear again."""
        if self.engaged_since is None:
            self.engaged_since = stamp


def _why(distance: float | None, needed: float, verb: str) -> str:
    where = f"contact in {distance:.2f} m" if distance is not None else "path not yet clear"
    return f"{verb}: {where}, need {needed:.2f} m to stop"
