"""How far the car needs to stop, one model for both controllers: the predictive safety controller
stops the car when less than `envelope` is free along its path (services/safety/predictive.py), and
the wall follower plans its speed so that, at the next scan, that much is still free
(services/wall_follower/speed_plan.py): nav never asks for a speed the safety controller would refuse."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from runtime.params import FILES, PARAM_DIR, CarParams, PredictiveParams, SafetyParams, read_mapping

SPEED_SEARCH_STEPS = 40  # bisections of [0, ceiling]: 4 m/s / 2^40, far below the VESC's 1/4614 m/s


@dataclass(frozen=True)
class StoppingModel:
    """The stop as the safety controller models it: decided on a scan, taking effect after the car's
    command delay and the safety controller's latency, then the speed loop's braking, with `margin` left."""

    car: CarParams
    latency: float  # s, scan to stop command reaching the car (safety.yaml predictive.latency)
    margin: float  # m, gap left at rest (safety.yaml predictive.margin)
    scan_period: float  # s between two scans: what the car drives before the next is judged

    @classmethod
    def of(cls, params: PredictiveParams, car: CarParams, scan_period: float) -> StoppingModel:
        """The model safety.yaml's `predictive` section sets."""
        return cls(car, params.latency, params.margin, scan_period)

    @classmethod
    def packaged(cls, car: CarParams, scan_period: float) -> StoppingModel:
        """The model of the packaged safety.yaml's `predictive` section, read by a process that is not
        the safety controller (its policies' registry, which checks `controller`, is not loaded there)."""
        section = read_mapping(PARAM_DIR / FILES[SafetyParams])["predictive"]
        return cls.of(PredictiveParams.model_validate(section), car, scan_period)

    def distance(self, speed: float) -> float:
        """d_stop, m: from a stop decided at `speed` to rest, and the margin."""
        return self.car.braking_distance(speed, self.car.command_delay + self.latency) + self.margin

    def speed_at_effect(self, speed: float, requested: float) -> float:
        """The speed when a stop decided now takes effect: it may still be rising toward the request."""
        car = self.car
        return speed + max(0.0, min(requested - speed, car.max_acceleration * (car.command_delay + self.latency)))

    def envelope(self, speed: float, requested: float) -> float:
        """m of path that must be free for the safety controller to let the car on: d_stop at the speed
        the stop would take effect at, plus a scan's travel."""
        v = self.speed_at_effect(speed, requested)
        return self.distance(v) + v * self.scan_period


def fastest_within(free: float, needed: Callable[[float], float], ceiling: float) -> float:
    """The fastest speed in [0, ceiling] whose `needed` distance (growing with speed) fits in `free`;
    0 if not even standing still fits."""
    if needed(ceiling) <= free:
        return ceiling
    if needed(0.0) > free:
        return 0.0
    low, high = 0.0, ceiling
    for _ in range(SPEED_SEARCH_STEPS):
        middle = (low + high) / 2
        low, high = (middle, high) if needed(middle) <= free else (low, middle)
    return low
