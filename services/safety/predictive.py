"""The predictive safety controller (the seed's future work: a velocity-
dependent threshold and collision prediction): it stops the car when its
footprint, swept along its path, would touch a LiDAR return nearer than the
car needs to stop (the model, the hold: docs/services/safety.md)."""
from __future__ import annotations

import math

import numpy as np

from runtime.params import CarParams, PredictiveParams, SafetyParams
from runtime.scan_geometry import BeamFan, deskew
from runtime.stopping import StoppingModel
from runtime.swept import swept_contact
from services.safety.assessment import Assessment, Motion
from services.safety.beams import PerBeams
from services.safety.moving import MovingReturns


def ittc(angles: np.ndarray, ranges: np.ndarray, speed: float, cos: np.ndarray | None = None) -> float | None:
    """min over beams of r / max(-r_dot, 0), with r_dot = -v cos(angle) for a static world;
    `cos`: the angles' cosines, if known already."""
    closing = speed * (np.cos(angles) if cos is None else cos)
    valid = ~np.isnan(ranges) & (closing > 1e-6)
    if not valid.any():
        return None
    return float((ranges[valid] / closing[valid]).min())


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
        self.stopping = StoppingModel.of(tuning, car, scan_period)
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
        v_effect = self.stopping.speed_at_effect(v, requested_speed)
        if self.moving is not None:  # another car: where it can be until it has stopped, not where it is
            our_stop_time = car.command_delay + p.latency + self.scan_period + car.braking_time(v_effect)
            velocity = self.moving.velocities(stamp, points, speed, curvature)
            points = self.moving.reach(points, velocity, our_stop_time)
        needed = self.stopping.envelope(v, requested_speed)
        release_needed = self.stopping.distance(max(requested_speed, v_effect)) + p.release_margin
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
