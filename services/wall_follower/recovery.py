"""Never stuck: a supervisor round any wall follower that notices when the
car makes no progress and gets it out by itself, reported as its own modes
(`FollowerMode.TURN_ROUND`, `FollowerMode.TRAPPED`; when it is stuck and what
the turn does: docs/services/wall-follower.md). Teleop holding the car is not
being stuck (`hold`)."""
from __future__ import annotations

import math
from collections import deque

from runtime.params import CarParams, RecoveryParams, WallFollowerParams
from runtime.sim_time import TIME_EPS
from schemas import ArcClearance, FollowerMode, WallEstimate
from services.wall_follower.plan import Plan, WallFollower


def arc(clearance: list[ArcClearance], curvature: float) -> ArcClearance:
    """The arc nearest `curvature`."""
    return min(clearance, key=lambda a: abs(a.curvature - curvature))


class Recovering:
    """A WallFollower that wraps another and takes over when the car is stuck."""

    def __init__(self, inner: WallFollower, params: RecoveryParams, car: CarParams) -> None:
        self.inner = inner
        self.recovery = params
        self.car = car
        self.odometer = 0.0  # m driven, either way
        self.progress: deque[tuple[float, float]] = deque()  # (stamp, odometer)
        self.last_stamp: float | None = None
        self.yaw = 0.0  # dead-reckoned heading, rad
        self.turn: _Turn | None = None
        self.held_until = -math.inf  # teleop holds the car until then

    @property
    def params(self) -> WallFollowerParams:
        """The wrapped follower's parameters; set, they are its new ones."""
        return self.inner.params

    @params.setter
    def params(self, value: WallFollowerParams) -> None:
        self.inner.params = value

    def hold(self, stamp: float) -> None:
        """Teleop is driving: progress is its business, and no turn is running."""
        self.held_until = stamp
        self.turn = None
        self.progress.clear()

    def update(self, estimate: WallEstimate) -> Plan:
        """The wrapped follower's plan, or, once the car is stuck, the turn's command in its place until
        the turn is done; held by teleop or asked to stand still, never a turn."""
        self._odometry(estimate)
        plan = self.inner.update(estimate)
        if estimate.stamp <= self.held_until:
            return plan
        if self.params.velocity == 0.0:  # asked to stand still (the operator parked it): that is no fault
            self.turn = None
            self.progress.clear()
            return plan
        if self.turn is None and self._stuck(estimate, plan):
            self.turn = _Turn(self.recovery, self.car, -self.params.side, self.yaw)
        if self.turn is None:
            return plan
        command = self.turn.step(estimate, self.yaw, self.odometer)
        if command is None:  # done: the follower drives again, from a clean slate of progress
            self.turn = None
            self.progress.clear()
            return plan
        speed, steering, mode = command
        return Plan(speed, steering, plan.error, plan.estimated_distance, mode)

    def _odometry(self, estimate: WallEstimate) -> None:
        odometry = estimate.odometry
        if self.last_stamp is not None and estimate.stamp < self.last_stamp:
            self.progress.clear()  # a new run
            self.turn = None
        elif self.last_stamp is not None and estimate.stamp - self.last_stamp > self.recovery.watch_gap + TIME_EPS:
            self.progress.clear()  # no estimates meanwhile: the car stood for want of eyes, not stuck
        if odometry is not None and self.last_stamp is not None and estimate.stamp > self.last_stamp:
            dt = estimate.stamp - self.last_stamp
            self.odometer += abs(odometry.speed) * dt
            self.yaw += odometry.speed * math.tan(odometry.steering_angle) / self.car.wheelbase * dt
        self.last_stamp = estimate.stamp
        self.progress.append((estimate.stamp, self.odometer))
        while self.progress and self.progress[0][0] < estimate.stamp - self.recovery.stuck_time:
            self.progress.popleft()

    def _stuck(self, estimate: WallEstimate, plan: Plan) -> bool:
        r = self.recovery
        if estimate.odometry is None:
            return False
        stopped = abs(estimate.odometry.speed) < r.stopped_speed
        if stopped and plan.speed <= 0.0 and estimate.clearance:
            if max(a.forward for a in estimate.clearance) < r.dead_end_clearance:
                return True
        first_stamp, first_odometer = self.progress[0]
        watched = estimate.stamp - first_stamp >= r.stuck_time - TIME_EPS
        return watched and self.odometer - first_odometer < r.progress_distance


class _Turn:
    """One multi-point turn in progress."""

    def __init__(self, params: RecoveryParams, car: CarParams, direction: int, yaw: float) -> None:
        self.params = params
        self.direction = direction  # +1 turn left, -1 right
        self.start_yaw = yaw
        self.wheelbase = car.wheelbase
        self.leg = +1  # +1 forward, -1 reverse
        self.leg_start: float | None = None
        self.legs = 0

    def step(self, estimate: WallEstimate, yaw: float, odometer: float) -> tuple[float, float, FollowerMode] | None:
        p = self.params
        clearance = estimate.clearance
        turned = (yaw - self.start_yaw) * self.direction
        if clearance is None:  # too fast for the map: slow down first
            return 0.0, 0.0, FollowerMode.TURN_ROUND
        if turned >= p.min_turn and arc(clearance, 0.0).forward >= p.escape_clearance:
            return None
        if self.legs >= p.max_legs:
            return None
        if self.leg_start is None:
            self.leg_start = odometer
        choice = self._arc(clearance, self.leg)
        if choice is None or odometer - self.leg_start >= p.leg_length:
            self.leg, self.leg_start, self.legs = -self.leg, odometer, self.legs + 1
            choice = self._arc(clearance, self.leg)
        if choice is None:  # neither leg turns the car this way: turn the other way, if that can move
            for leg in (self.leg, -self.leg):
                choice = self._arc(clearance, leg, -self.direction)
                if choice is not None:
                    self.direction, self.leg, self.start_yaw = -self.direction, leg, yaw
                    break
            else:
                return 0.0, 0.0, FollowerMode.TRAPPED
        return p.speed * self.leg, math.atan(choice.curvature * self.wheelbase), FollowerMode.TURN_ROUND

    def _arc(self, clearance: list[ArcClearance], leg: int, direction: int | None = None) -> ArcClearance | None:
        """The leg's arc: of those with room, the one that turns the car most the
        turn's way (a forward leg steers toward it, a reverse leg away from it),
        straight if none does; None if no arc has room."""
        p = self.params
        stop = p.stop_clearance if leg > 0 else p.reverse_stop_clearance
        room = [a for a in clearance if (a.forward if leg > 0 else a.reverse) > stop]
        direction = self.direction if direction is None else direction
        turning = [a for a in room if a.curvature * direction * leg >= 0.0]
        if not turning:
            return None
        usable = lambda a: min((a.forward if leg > 0 else a.reverse) - stop, p.leg_length)  # noqa: E731
        return max(turning, key=lambda a: abs(a.curvature) * usable(a))  # the most heading change this leg
