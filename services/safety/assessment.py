"""The one interface every safety policy implements: each scan, given the
car's motion, it returns an `Assessment` (stop or not, and why). The policy is
chosen once, by `controller` in safety.yaml (`services.safety.policies`)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from schemas import Odometry, SafetyStatus


@dataclass(frozen=True)
class Motion:
    """How the car moves and what navigation asks of it."""

    speed: float  # m/s, the car's (odometry)
    steering: float  # rad, the car's
    requested_speed: float  # what drive/nav_0 asks for
    requested_steering: float | None = None  # None: nothing asked yet


def motion(odom: Odometry | None, requested_speed: float, requested_steering: float | None) -> Motion:
    """The motion to judge: odometry once it has arrived; before that, the
    speed navigation asks for, wheels straight (the car cannot be faster)."""
    if odom is None:
        return Motion(requested_speed, 0.0, requested_speed, requested_steering)
    return Motion(odom.speed, odom.steering_angle, requested_speed, requested_steering)


@dataclass(frozen=True)
class Assessment:
    """A safety policy's verdict on one scan: stop the car or not, why, and the figures it was judged on."""

    engaged: bool
    reason: str
    min_range: float | None  # nearest valid return, m (the seed: in its front cone)
    threshold: float | None = None  # the seed's fixed threshold, m
    stop_distance: float | None = None  # predictive: distance needed to stop now, m
    path_distance: float | None = None  # predictive: arc length to the first contact (None: clear)
    ittc: float | None = None  # smallest iTTC over the beams (None: nothing closing)

    def status(self, stamp: float, controller: str) -> SafetyStatus:
        """The assessment as the safety controller reports it on safety/status."""
        return SafetyStatus(stamp=stamp, controller=controller, engaged=self.engaged, reason=self.reason,
                            min_range=self.min_range, threshold=self.threshold, stop_distance=self.stop_distance,
                            path_distance=self.path_distance, ittc=self.ittc)


class SafetyPolicy(Protocol):
    """What every safety policy is: built from the parameters, the car and the scan period, it judges
    each scan (`assess`) and is told when scans stop coming (`stale`)."""

    def assess(self, stamp: float, angles: np.ndarray, ranges: np.ndarray, moving: Motion,
               time_increment: float = 0.0) -> Assessment:
        """`ranges` has NaN for invalid beams; beam i was taken `i * time_increment` after `stamp`."""

    def stale(self, stamp: float) -> None:
        """No scans since a while: the node is stopping the car (fail-safe)."""
