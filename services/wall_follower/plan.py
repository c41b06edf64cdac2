"""The one interface every wall follower implements: it takes perception's
wall estimate and returns a `Plan`. The controller is chosen once, by
`controller` in wall_follower.yaml among the registered ones (followers.py,
`make_follower`), for the node and the in-process closed loop alike."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np

from runtime.frames import from_frame
from runtime.params import WallFollowerParams
from schemas import FollowerMode, FollowerStatus, SpeedLimit, WallEstimate

# The path as reported on wall_follower/status (for views, not for control): a point every 25 cm
# draws the 1 m fillet round a corner in 6 segments, and 6 m of path is 25 points, about 1 KB of JSON.
REPORTED_PATH_SPACING_M = 0.25
REPORTED_PATH_DECIMALS = 3  # mm: finer is noise on a drawing and only lengthens the JSON


@dataclass(frozen=True)
class PlannedPath:
    """The path a follower planned, as it planned it: points every `step` m in the rear-axle
    frame predicted at `origin`, `yaw` of the scan's. Turned into the reported path only when a
    status is sent, after the command."""

    points: np.ndarray
    origin: tuple[float, float]
    yaw: float
    step: float

    def reported(self) -> tuple[tuple[float, float], ...]:
        """The path in the rear-axle frame of the scan, thinned to a point every REPORTED_PATH_SPACING_M."""
        every = max(1, round(REPORTED_PATH_SPACING_M / self.step))
        x, y = from_frame(self.points[::every, 0], self.points[::every, 1], self.origin[0], self.origin[1],
                          self.yaw)
        return tuple(map(tuple, np.round(np.column_stack([x, y]), REPORTED_PATH_DECIMALS).tolist()))


@dataclass(frozen=True)
class Plan:
    """What a wall follower decided for one scan."""

    speed: float
    steering_angle: float
    error: float | None  # desired minus estimated distance to the followed wall; None when it is not seen
    estimated_distance: float | None  # the controller's own estimate of that distance, m
    mode: FollowerMode
    target: tuple[float, float] | None = None  # pursuit: look-ahead point in the predicted rear-axle frame
    curvature: float = 0.0  # of the arc steered, 1/m
    planned: PlannedPath | None = None  # pursuit's
    speed_limit: SpeedLimit | None = None  # pursuit's: which limit set `speed`

    @cached_property
    def path(self) -> tuple[tuple[float, float], ...] | None:
        """The planned path in the scan's rear-axle frame, for views."""
        return self.planned.reported() if self.planned is not None else None

    def status(self, params: WallFollowerParams, stamp: float) -> FollowerStatus:
        """The plan as the follower reports it on wall_follower/status."""
        return FollowerStatus(stamp=stamp, controller=params.controller, side=params.side,
                              desired_distance=params.desired_distance, estimated_distance=self.estimated_distance,
                              speed=self.speed, steering_angle=self.steering_angle, mode=self.mode,
                              speed_limit=self.speed_limit,
                              path=list(self.path) if self.path is not None else None)


class WallFollower(Protocol):
    """What every wall follower is: built from the parameters and the car, it turns each scan's wall
    estimate into a `Plan`."""

    params: WallFollowerParams  # may be replaced between scans (same controller and tuning)

    def update(self, estimate: WallEstimate) -> Plan:
        """The plan for this scan's estimate: the command, and what the follower made of the walls."""
