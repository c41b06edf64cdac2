"""The one interface every wall follower implements: it takes perception's
wall estimate and returns a `Plan`. The controller is chosen once, by
`controller` in wall_follower.yaml (`make_follower`), for the node and the
in-process closed loop alike."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from runtime.params import WallFollowerParams
from schemas import FollowerStatus, WallEstimate


@dataclass(frozen=True)
class Plan:
    """What a wall follower decided for one scan."""

    speed: float
    steering_angle: float
    error: float | None  # desired minus estimated distance to the followed wall; None when it is not seen
    estimated_distance: float | None  # the controller's own estimate of that distance, m
    mode: str  # "seed"; or pursuit's "follow", "corner", "wrap", "dead_end", "centre", "other_wall",
    # "blind"; the supervisor's "turn_round", "trapped"
    target: tuple[float, float] | None = None  # pursuit: look-ahead point in the predicted rear-axle frame
    curvature: float = 0.0  # of the arc steered, 1/m
    path: tuple[tuple[float, float], ...] | None = None  # pursuit: the planned path, rear-axle frame, for views

    def status(self, params: WallFollowerParams, stamp: float) -> FollowerStatus:
        """The plan as the follower reports it on wall_follower/status."""
        return FollowerStatus(stamp=stamp, controller=params.controller, side=params.side,
                              desired_distance=params.desired_distance, estimated_distance=self.estimated_distance,
                              speed=self.speed, steering_angle=self.steering_angle, mode=self.mode,
                              path=list(self.path) if self.path is not None else None)


class WallFollower(Protocol):
    params: WallFollowerParams  # may be replaced between scans (same controller and tuning)

    def update(self, estimate: WallEstimate) -> Plan: ...
