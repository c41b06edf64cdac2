"""When a run is over, judged by the sim itself on its own ground truth, at the step it happens
(pure): the time limit, the end zone reached, a collision, or the car at rest for a while after it
moved. The sim pauses there, so a run ends at the same sim time however late anyone watching is."""
from __future__ import annotations

from dataclasses import dataclass

from runtime.sim_time import TIME_EPS
from services.sim.simulator import Truth


@dataclass(frozen=True)
class RunEnd:
    """When a run is over: a time limit (sim s), an end zone (x, y, radius, m) reached, a collision, or the car at rest
    for a while after it moved; None (or False) leaves that reason out."""

    time_limit: float | None = None  # sim s
    zone: tuple[float, float, float] | None = None  # (x, y, radius) of the end zone, m
    on_collision: bool = False
    at_rest_for: float | None = None  # sim s at rest, after having moved

    def reason(self, time: float, truth: Truth) -> str | None:
        """Why the run ends at `time`, or None while it goes on."""
        if self.on_collision and truth.collided:
            return "collided"
        if self.zone is not None:
            x, y, r = self.zone
            if (truth.pose.x - x) ** 2 + (truth.pose.y - y) ** 2 <= r * r:
                return "reached the end zone"
        if self.at_rest_for is not None and truth.speed == 0.0 and truth.distance > 0.0:
            rest = truth.came_to_rest
            if rest is not None and time - rest[0] >= self.at_rest_for - TIME_EPS:
                return f"at rest for {self.at_rest_for:g} s"
        if self.time_limit is not None and time >= self.time_limit - TIME_EPS:
            return "time limit"
        return None
