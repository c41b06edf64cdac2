"""The safety controller per message, without the bus: the node (node.py) and the
offline replay (`racecar replay --compare`) run this same code. A status for each
scan and, once the clock runs on without scans for `stale_timeout`, the
fail-safe's stop; a clock that jumps back is a new sim, and everything starts over."""
from __future__ import annotations

from runtime.params import CarParams, SafetyParams
from runtime.scan_geometry import ScanAngles
from runtime.sim_time import SimTime
from runtime.stamped import StampHistory
from schemas import DriveCommand, Odometry, SafetyStatus, ScanHeader
from services.safety.assessment import Assessment, motion
from services.safety.policies import make_policy


class SafetyCore:
    """The safety controller, per message: each scan judged by the policy with the odometry of its
    instant and navigation's last request before it; the fail-safe's stop once the clock runs on
    `stale_timeout` past the last scan; a clock that jumps back (a new sim) starts it over."""

    def __init__(self, params: SafetyParams, car: CarParams, scan_period: float) -> None:
        self.params, self.car, self.scan_period = params, car, scan_period
        self.time = SimTime()
        self.angles = ScanAngles()
        self.start_over()

    def start_over(self) -> None:
        """A fresh policy, and nothing kept of the sim before: no odometry, no requests, no last scan."""
        self.policy = make_policy(self.params, self.car, self.scan_period)
        # By stamp (runtime/stamped.py): a scan is judged with the odometry of its instant (the policy
        # models the latency from there) and the navigation's last request before it, whatever order
        # they arrived in.
        self.odom: StampHistory[Odometry] = StampHistory()
        self.requests: StampHistory[DriveCommand] = StampHistory()
        self.last_scan: float | None = None
        self.stop_steering = 0.0  # rad, the steering of the stop command (assess)

    def retune(self, params: SafetyParams) -> None:
        """New parameters at run time: a fresh policy, judged from the next scan on."""
        self.params = params
        self.policy = make_policy(params, self.car, self.scan_period)

    def on_odom(self, odom: Odometry) -> None:
        """Keep the car's odometry, by its stamp."""
        self.odom.add(odom.stamp, odom)

    def on_nav(self, command: DriveCommand) -> None:
        """Keep navigation's request (drive/nav_0), by its stamp."""
        self.requests.add(command.stamp, command)

    def assess(self, scan: ScanHeader) -> Assessment:
        """The verdict on this scan; `engaged`: stop the car (the node sends the stop before it
        builds the status: `status`)."""
        self.last_scan = scan.stamp
        request = self.requests.before(scan.stamp)
        speed, steering = (request.speed, request.steering_angle) if request is not None else (0.0, None)
        moving = motion(self.odom.at_or_before(scan.stamp), speed, steering)
        # A stop holds the steering the prediction assumed (the one already on its way to the servo): a stop
        # that straightened the wheels in a turn would brake along another path than the one judged clear.
        self.stop_steering = moving.requested_steering if moving.requested_steering is not None else moving.steering
        return self.policy.assess(scan.stamp, self.angles.of(scan), scan.ranges_array(), moving, scan.time_increment)

    def status(self, verdict: Assessment, stamp: float) -> SafetyStatus:
        """The verdict as the status on safety/status, at `stamp`."""
        return verdict.status(stamp, self.params.controller)

    def on_scan(self, scan: ScanHeader) -> SafetyStatus:
        """The verdict on this scan as its status; `engaged`: stop the car."""
        return self.status(self.assess(scan), scan.stamp)

    def jumped_back(self, stamp: float) -> bool:
        """Whether sim time went back (a new sim): then the core has started over."""
        if self.time.update(stamp):
            self.start_over()
            return True
        return False

    def on_clock(self, stamp: float) -> SafetyStatus | None:
        """The fail-safe's stop while no scan has come for `stale_timeout`, else None."""
        if self.last_scan is None or stamp - self.last_scan <= self.params.stale_timeout:
            return None
        self.policy.stale(stamp)  # stays engaged until a scan shows the path clear
        return SafetyStatus(stamp=stamp, controller=self.params.controller, engaged=True,
                            reason=f"no scan for {stamp - self.last_scan:.2f} s: stopping (fail-safe)")
