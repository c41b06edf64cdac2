"""The pursuit's speed plan. The cruise speed (`velocity`) is a ceiling; under it, the lateral
acceleration limits on the arc steered and on a corner's arc ahead, and the braking limit: the
fastest speed whose stop, as the predictive safety controller judges it at the next scan, still
fits in the free travel perception sweeps for the steering commanded (runtime/stopping.py,
runtime/swept.py: the safety controller's own model and sweep). So nav never asks for a speed
that safety would refuse, and the command falls along a braking curve gentler than the brakes'
limit, which the speed loop can follow."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.params import CarParams, PursuitParams
from runtime.stopping import StoppingModel, fastest_within
from schemas import PathClearance, SpeedLimit


@dataclass(frozen=True)
class SpeedPlan:
    """The speed to command and the limit that set it."""

    speed: float
    limit: SpeedLimit

    def capped(self, speed: float, limit: SpeedLimit) -> SpeedPlan:
        """This plan, or `speed` under `limit` if it is slower."""
        return SpeedPlan(speed, limit) if speed < self.speed else self


def clearance_for(path_clearance: list[PathClearance], steering: float, band: float) -> float:
    """The free travel for `steering` and any within `band` of it (the lane it follows may move by the
    next scan): the least of the swept commands in that band and the nearest either side of it."""
    steerings = np.array([c.steering for c in path_clearance])
    distances = np.array([c.distance for c in path_clearance])
    low = max(0, int(np.searchsorted(steerings, steering - band, side="right")) - 1)
    high = min(len(steerings) - 1, int(np.searchsorted(steerings, steering + band, side="left")))
    return float(distances[low:high + 1].min())


class BrakingLimit:
    """The fastest command whose stop fits the free travel ahead, for the safety controller's
    stopping model (`stopping`) and the follower's own braking curve."""

    def __init__(self, car: CarParams, stopping: StoppingModel) -> None:
        self.car, self.stopping = car, stopping

    def needed(self, speed: float, measured: float, tuning: PursuitParams) -> float:
        """m of free travel a command of `speed` needs now, the car at `measured`: the safety controller's
        envelope at the next scan (at the speed the car can have slowed to by then, or the command if
        higher) and the scan's travel; or the stop along the follower's gentler braking curve
        (planning_deceleration, after the same delays); whichever is longer, plus what the car drives
        from the scan's stamp until the scan reaches the follower (scan_latency), plus clearance_margin."""
        car, model = self.car, self.stopping
        period = model.scan_period
        next_speed = max(speed, measured - car.max_deceleration * max(0.0, period - car.command_delay))
        envelope = model.envelope(next_speed, speed) + next_speed * period
        delays = car.command_delay + model.latency + period
        gentle = speed * delays + speed * speed / (2.0 * tuning.planning_deceleration) + model.margin
        travelled = measured * tuning.scan_latency  # since the scan's stamp, before the command is out
        return max(envelope, gentle) + travelled + tuning.clearance_margin

    def steerable(self, path_clearance: list[PathClearance], steering: float, measured: float,
                  tuning: PursuitParams) -> float:
        """`steering`, if the car can still brake for its sweep (from `measured`, slowed at the brakes'
        limit over a scan); else the nearest swept command it can brake for, within max_steering_aside
        (a lane that jumps at speed is joined no faster than the braking limit allows); else `steering`
        itself, and the safety controller's business."""
        period = self.stopping.scan_period
        slowest = max(0.0, measured - self.car.max_deceleration * period)
        needed = self.needed(slowest, measured, tuning)
        if clearance_for(path_clearance, steering, tuning.steering_band) >= needed:
            return steering
        able = [c.steering for c in path_clearance
                if c.distance >= needed and abs(c.steering - steering) <= tuning.max_steering_aside]
        return min(able, key=lambda s: abs(s - steering)) if able else steering

    def fastest(self, clearance: float, measured: float, ceiling: float, tuning: PursuitParams) -> float:
        """The fastest command up to `ceiling` whose stop fits `clearance` m; 0 if none does."""
        return fastest_within(clearance, lambda v: self.needed(v, measured, tuning), ceiling)
