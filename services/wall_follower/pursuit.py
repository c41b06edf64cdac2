"""The new wall follower: pure pursuit of the path that runs `desired_distance`
off the walls, planned from the robust wall fits, with the command delay
compensated and the speed adapted to the curvature and the free distance.
Why it beats the seed's PD: docs/services/wall-follower.md."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime.frames import arc_pose, rotate
from runtime.lines import forward_direction, forward_end, line_angle
from runtime.params import CarParams, LidarParams, PursuitParams, WallFollowerParams, load
from runtime.stopping import StoppingModel
from schemas import FollowerMode, LineFeature, SpeedLimit, WallEstimate
from services.wall_follower import path_kernels
from services.wall_follower.plan import Plan, PlannedPath
from services.wall_follower.speed_plan import BrakingLimit, SpeedPlan, clearance_for

Vec = np.ndarray


@dataclass(frozen=True)
class Turn:
    """An arc in the planned path, in the rear-axle frame: a concave corner's
    fillet or the wrap round a wall's end."""

    start: Vec
    centre: Vec
    end: Vec
    direction_after: Vec
    radius: float


def _unit(v: Vec) -> Vec:
    return v / np.hypot(v[0], v[1])


def offset_line(wall: LineFeature, offset: float, lidar_x: float) -> tuple[Vec, Vec]:
    """The line `offset` metres off `wall` on the car's side, as (point, forward direction),
    in the rear-axle frame."""
    n = np.array(wall.normal)
    point = n * (wall.distance - offset) + np.array([lidar_x, 0.0])
    return point, forward_direction(*wall.normal)[0]


def intersect(p: Vec, d: Vec, q: Vec, e: Vec) -> Vec | None:
    """Intersection of the lines p + s d and q + t e (None if parallel)."""
    den = d[0] * e[1] - d[1] * e[0]
    if abs(den) < 1e-9:
        return None
    s = ((q[0] - p[0]) * e[1] - (q[1] - p[1]) * e[0]) / den
    return p + s * d


def spans_path(front: LineFeature, point: Vec, direction: Vec, margin: float) -> bool:
    """Whether the wall `front` (laser frame) reaches across the path line
    point + s * direction (laser frame), within `margin` of its inlier extent."""
    n = np.array(front.normal)
    t = np.array([-n[1], n[0]])
    den = direction @ n
    if abs(den) < 1e-9:
        return False
    crossing = point + direction * ((front.distance - point @ n) / den)
    along = crossing @ t
    return front.along_min - margin <= along <= front.along_max + margin


def predict(v: float, steering: float, wheelbase: float, horizon: float) -> tuple[Vec, float]:
    """Rear-axle position and heading after `horizon` s at constant speed and steering."""
    x, y, yaw = arc_pose(math.tan(steering) / wheelbase, v * horizon)
    return np.array([x, y]), yaw


@dataclass(frozen=True)
class Bridge:
    """The followed wall's line held across an opening the car passes by (a
    doorway, a recess), in the rear-axle frame, and how much longer to hold it."""

    normal: Vec
    distance: float
    remaining: float

    def moved(self, speed: float, steering: float, wheelbase: float, dt: float) -> Bridge:
        """The line in the car's frame after driving `dt` s at `speed` and `steering`."""
        origin, yaw = predict(speed, steering, wheelbase, dt)
        n = np.array(rotate(self.normal[0], self.normal[1], -yaw))
        return Bridge(n, self.distance - float(self.normal @ origin), self.remaining - abs(speed) * dt)

    def feature(self, lidar_x: float) -> LineFeature:
        """The held line as a wall fit in the laser frame."""
        return LineFeature(normal=(float(self.normal[0]), float(self.normal[1])),
                           distance=self.distance - float(self.normal[0]) * lidar_x, angle=line_angle(*self.normal),
                           inliers=0, along_min=-self.remaining, along_max=self.remaining, rms_residual=0.0)


class Pursuit:
    """Pure pursuit of the lane `desired_distance` off the followed wall's robust fit (centred in a
    corridor too narrow for it, held against the other wall while ours is lost), rounding concave
    corners and the ends of walls with openings to turn into, the line held across those it passes
    by; it plans from the pose predicted over the command delay and its own latency, and caps the
    speed by the path's curvature, the braking before a corner's arc and the free distance ahead."""

    def __init__(self, params: WallFollowerParams, car: CarParams) -> None:
        self.params = params
        self.car = car
        self.last = (0.0, 0.0)  # the last command (speed, steering), for the delay prediction
        self.lane_to_other: float | None = None  # distance kept to the other wall, when ours was last seen
        self.bridge: Bridge | None = None
        self.wrap_offset: float | None = None  # the lane's offset while wrapping round a wall's end
        self.wrap_lost_at: float | None = None  # stamp of the first scan that lost the wrap being driven
        self.last_stamp: float | None = None
        # The safety controller's stopping model, from its own file (safety.yaml's `predictive` section)
        # and the LiDAR's scan period (lidar.yaml; the realistic profile's rate is the same).
        self.braking = BrakingLimit(car, StoppingModel.packaged(car, 1.0 / load(LidarParams).rate_hz))

    @property
    def tuning(self) -> PursuitParams:
        """wall_follower.yaml's `pursuit` section."""
        return self.params.section("pursuit", PursuitParams)

    def update(self, estimate: WallEstimate) -> Plan:
        """This scan's plan: the wall and lane to follow, the turn ahead if any (a wrap, a corner; none
        into a dead end), the path from the pose the command will take effect at, and its look-ahead
        point to steer to; with no wall seen, straight ahead at no more than `blind_speed`."""
        p, k, car = self.params, self.tuning, self.car
        side = p.side
        ours, other = self._held(estimate), estimate.robust(-side)
        offset, mode, wall = p.desired_distance, FollowerMode.FOLLOW, ours
        if ours is not None and other is not None:
            width = ours.distance + other.distance
            self.lane_to_other = other.distance
            parallel = abs(ours.angle - other.angle) < k.parallel_tolerance
            if parallel and width < 2 * p.desired_distance:  # too narrow to keep the distance: centre
                offset, mode = width / 2, FollowerMode.CENTRE
        elif ours is None and other is not None and self.lane_to_other is not None:
            wall, offset, mode = other, self.lane_to_other, FollowerMode.OTHER_WALL
        if wall is None:
            speed = self._speed(0.0, 0.0, estimate, blind=True)
            self.last = (speed.speed, 0.0)
            return Plan(speed.speed, 0.0, None, None, FollowerMode.BLIND, speed_limit=speed.limit)

        point, direction = offset_line(wall, offset, car.lidar_x)
        corner = None
        if wall is ours:
            if self.wrap_offset is not None:
                # A wrap keeps the lane it began in: past the wall's end the other wall seen is the
                # one across the junction, no longer a side of the corridor to centre in.
                offset = min(offset, self.wrap_offset)
            corner = self._wrap(wall, offset)
        if corner is not None:
            self.wrap_lost_at = None
        elif self.wrap_offset is not None:
            # A wrap lost for a few scans (its opening judged shallow, the wall ahead a dead end, from
            # those scans' fits) goes on along the arc it was on for wrap_hold: the flicker would swing
            # the steering across, into the safety controller's sweep.
            if self.wrap_lost_at is None or estimate.stamp < self.wrap_lost_at:
                self.wrap_lost_at = estimate.stamp
            if estimate.stamp - self.wrap_lost_at < k.wrap_hold:
                return self._held_wrap(estimate, ours)
            self.wrap_lost_at = None
        self.wrap_offset = offset if corner is not None else None
        if corner is not None:
            self.bridge = None  # the wall ends here after all: past its end, its line is no wall to hold
            mode = FollowerMode.WRAP  # the followed wall ends: round its end, before any wall ahead (left-hand rule)
        front = estimate.front
        turn = -side if wall is ours else side  # a concave corner turns away from the followed wall
        if corner is None and front is not None and front.distance < k.corner_range:
            corner = self._corner(point, direction, front, offset, turn)
            opens = wall.opening is not None and wall.opening.start < front.distance  # our side may open first
            if corner is not None and not opens and self._closed(front, other if wall is ours else ours, turn):
                corner, mode = None, FollowerMode.DEAD_END  # the turn runs into the other wall: brake, then turn round
            elif corner is not None and mode == FollowerMode.FOLLOW:
                mode = FollowerMode.CORNER

        # Plan from where the car will be when this command takes effect.
        v0, steering0 = self.last
        origin, yaw = predict(v0, steering0, car.wheelbase, car.command_delay + k.processing_latency)
        path = self._sample_path(point, direction, corner, origin, yaw)
        lookahead = max(k.lookahead_min, k.lookahead_time * abs(v0 if v0 else p.velocity))
        target = path[path_kernels.lookahead_index(path, lookahead)]
        curvature = 2.0 * target[1] / float(target @ target)
        steering = float(np.clip(math.atan(curvature * car.wheelbase), -car.max_steering_angle,
                                 car.max_steering_angle))
        if k.obstacle_braking and estimate.path_clearance and estimate.odometry is not None:
            steering = self._reachable(steering, estimate.odometry.steering_angle)
            steering = self.braking.steerable(estimate.path_clearance, steering, estimate.odometry.speed, k)
        speed = self._speed(curvature, steering, estimate, corner, origin)
        error = p.desired_distance - ours.distance if ours is not None else None
        self.last = (speed.speed, steering)
        return Plan(speed.speed, steering, error, ours.distance if ours is not None else None, mode,
                    (float(target[0]), float(target[1])), curvature,
                    PlannedPath(path, (float(origin[0]), float(origin[1])), yaw, k.path_step), speed.limit)

    def _reachable(self, steering: float, measured: float) -> float:
        """`steering`, held to what the servo can reach from the `measured` steering before the next
        command (its rate over a scan, the scan's latency and the command delay): the car steers no
        differently within that time, and the sweep the safety controller judges, which turns toward
        the command for as long as it takes, is of the arc the car can be on, not of one scan's jump
        (a plan flickering between two lanes, a mode for a scan)."""
        car, k = self.car, self.tuning
        reach = car.max_steering_rate * (self.braking.stopping.scan_period + k.scan_latency + car.command_delay)
        return float(np.clip(steering, measured - reach, measured + reach))

    def _held_wrap(self, estimate: WallEstimate, ours: LineFeature | None) -> Plan:
        """The last steering again, at the speed the plan allows on its arc."""
        steering = self.last[1]
        curvature = math.tan(steering) / self.car.wheelbase
        speed = self._speed(curvature, steering, estimate)
        self.last = (speed.speed, steering)
        error = self.params.desired_distance - ours.distance if ours is not None else None
        return Plan(speed.speed, steering, error, ours.distance if ours is not None else None, FollowerMode.WRAP,
                    curvature=curvature, speed_limit=speed.limit)

    def _closed(self, front: LineFeature, beyond: LineFeature | None, turn: int) -> bool:
        """Whether the wall on the side the corner turns to runs on up to the
        wall ahead: then the corner is a dead end, not a turn."""
        if beyond is None or (beyond.normal[1] > 0) != (turn > 0):
            return False
        return forward_end(*beyond.normal, beyond.along_min, beyond.along_max) >= front.distance - \
            self.tuning.dead_end_margin

    def _held(self, estimate: WallEstimate) -> LineFeature | None:
        """The followed wall: the fit, or the line held across an opening the car
        does not turn into, while the fit jumps to what lies behind the line."""
        k, car = self.tuning, self.car
        ours = estimate.robust(self.params.side)
        odometry, last_stamp = estimate.odometry, self.last_stamp
        self.last_stamp = estimate.stamp
        if self.bridge is not None:
            if odometry is None or last_stamp is None or estimate.stamp < last_stamp:
                self.bridge = None
            else:
                self.bridge = self.bridge.moved(odometry.speed, odometry.steering_angle, car.wheelbase,
                                                estimate.stamp - last_stamp)
                if self.bridge.remaining <= 0:
                    self.bridge = None
        if ours is not None and ours.opening is not None and self._passed_by(ours) and odometry is not None:
            n = np.array(ours.normal)
            self.bridge = Bridge(n, ours.distance + float(n[0]) * car.lidar_x,
                                 ours.opening.start + ours.opening.width + car.length)
            return ours
        if self.bridge is None:
            return ours
        held = self.bridge.feature(car.lidar_x)
        if ours is not None and ours.distance <= held.distance + k.bridge_tolerance:
            return ours  # the wall is back, or something nearer (a taper, a wall ahead) is: that is the wall now
        return held

    def _passed_by(self, wall: LineFeature) -> bool:
        """Whether the wall ends beside the car at an opening too narrow or too
        shallow to turn into (decided there, where the beams see into it)."""
        opening = wall.opening
        return opening is not None and opening.start <= self.tuning.lookahead_min and not self._enterable(wall)

    def _enterable(self, wall: LineFeature) -> bool:
        """Whether the opening past the wall's end is wide enough to turn into and
        deep enough, or may be: from further back the beams through a gap of
        width w, starting s ahead of a wall d away, see at most d w / s behind
        its line, so a side corridor looks shallow until the car is near; depth
        that fills most of that view is not yet known to end."""
        k, opening = self.tuning, wall.opening
        if opening is None or opening.width < k.min_opening_width:
            return False
        if opening.depth >= k.min_opening_depth:
            return True
        visible = wall.distance * opening.width / opening.start if opening.start > 0 else math.inf
        return opening.depth >= k.opening_view_fraction * visible

    def _corner(self, point: Vec, direction: Vec, front: LineFeature, offset: float, turn: int) -> Turn | None:
        """The fillet of a concave corner, in the rear-axle frame; None if the
        wall ahead does not cross the path ahead."""
        k = self.tuning
        if front.along_max - front.along_min < k.min_wall_length:
            return None  # a cone or a post, not a wall to turn along: the safety controller's business
        if not spans_path(front, point - np.array([self.car.lidar_x, 0.0]), direction, k.span_margin):
            return None  # e.g. the far side of an alcove or a doorway: not across our path
        f_point, f_dir = offset_line(front, offset - k.apex_shift, self.car.lidar_x)
        if f_dir @ np.array([0.0, float(turn)]) < 0:
            f_dir = -f_dir
        # Both lines moved apex_shift toward the corner, so the arc cuts in less.
        n_in = np.array([-direction[1], direction[0]]) * -turn  # toward the followed wall
        shifted = point + n_in * k.apex_shift
        vertex = intersect(shifted, direction, f_point, f_dir)
        if vertex is None or vertex[0] <= 0:
            return None
        cos_turn = float(np.clip(direction @ f_dir, -1.0, 1.0))
        half = math.acos(cos_turn) / 2  # half the turning angle
        if half < 1e-3:
            return None
        back = k.fillet_radius * math.tan(half)  # tangent length from the vertex
        start, end = vertex - direction * back, vertex + f_dir * back
        centre = start + np.array([-direction[1], direction[0]]) * turn * k.fillet_radius
        return Turn(start, centre, end, f_dir, k.fillet_radius)

    def _wrap(self, wall: LineFeature, offset: float) -> Turn | None:
        """The quarter turn round the forward end of the followed wall, from the
        lane beside it onto the lane `offset` off the wall's far side, when an
        opening the car can turn into starts there; else None."""
        k, opening = self.tuning, wall.opening
        if opening is None or not self._enterable(wall):
            return None
        n = np.array(wall.normal)
        t, _ = forward_direction(*wall.normal)
        end = n * wall.distance + t * opening.start + np.array([self.car.lidar_x, 0.0])
        if end[0] > k.wrap_range:
            return None
        # Centred on the wall's end the arc's radius is the lane's offset, tighter than the car
        # can steer in a narrow corridor; a wider arc tangent to both lanes has its centre moved
        # back and into the wall, and starts before the end.
        radius = max(offset, k.wrap_radius_factor * self.car.wheelbase / math.tan(self.car.max_steering_angle))
        centre = end + (radius - offset) * (n - t)
        return Turn(centre - n * radius, centre, centre + t * radius, n, radius)

    def _sample_path(self, point: Vec, direction: Vec, corner: Turn | None, origin: Vec, yaw: float) -> Vec:
        """The path as points every `path_step` m from the car's foot point, in the predicted frame:
        along the offset line; or, round a turn, along it, then over the last apex_blend metres a
        straight ramp to the arc's start (apex_shift toward the followed wall, so the path has no
        jump), round the arc and on along the line after it."""
        k = self.tuning
        foot = point - ((point - origin) @ direction) * direction
        start, centre, end, after, radius = ((corner.start, corner.centre, corner.end, corner.direction_after,
                                              corner.radius) if corner is not None else (foot, foot, foot, direction,
                                                                                         0.0))
        return path_kernels.sample_path(
            float(foot[0]), float(foot[1]), float(direction[0]), float(direction[1]), corner is not None,
            float(start[0]), float(start[1]), float(centre[0]), float(centre[1]), float(end[0]), float(end[1]),
            float(after[0]), float(after[1]), float(radius), float(origin[0]), float(origin[1]), yaw, k.path_step,
            k.path_length, k.apex_blend)

    def _speed(self, curvature: float, steering: float, estimate: WallEstimate, corner: Turn | None = None,
               origin: Vec | None = None, blind: bool = False) -> SpeedPlan:
        """The speed plan (speed_plan.py): the cruise speed as the ceiling (blind_speed with no wall
        seen), the curvature limits raised to min_speed at most, and the braking limit, which nothing
        raises."""
        p, k = self.params, self.tuning
        plan = SpeedPlan(p.velocity, SpeedLimit.CRUISE)
        if blind:
            plan = plan.capped(k.blind_speed, SpeedLimit.BLIND)
        if abs(curvature) > 1e-6:
            plan = plan.capped(math.sqrt(k.max_lateral_acceleration / abs(curvature)), SpeedLimit.CURVATURE)
        if corner is not None and origin is not None:
            # Brake in time for the corner's arc: v^2 <= v_arc^2 + 2 a d.
            v_arc = math.sqrt(k.max_lateral_acceleration * corner.radius)
            distance = max(0.0, float(np.hypot(*(corner.start - origin))))
            plan = plan.capped(math.sqrt(v_arc * v_arc + 2.0 * k.planning_deceleration * distance), SpeedLimit.CORNER)
        floor = min(k.min_speed, p.velocity)
        if plan.speed < floor:
            plan = SpeedPlan(floor, SpeedLimit.MINIMUM)
        if k.obstacle_braking:
            plan = plan.capped(self._braking(steering, estimate, plan.speed), SpeedLimit.BRAKING)
        return plan

    def _braking(self, steering: float, estimate: WallEstimate, ceiling: float) -> float:
        """The fastest speed up to `ceiling` that stops in the free travel ahead: perception's sweep for
        `steering` (speed_plan.py) or, in an estimate without it, the car-wide lane straight ahead."""
        k, car = self.tuning, self.car
        measured = estimate.odometry.speed if estimate.odometry is not None else self.last[0]
        if estimate.path_clearance:
            free = clearance_for(estimate.path_clearance, steering, k.steering_band)
            return self.braking.fastest(free, measured, ceiling, k)
        if estimate.free_ahead is None:
            return ceiling
        room = estimate.free_ahead - (car.rear_axle_to_front - car.lidar_x) - k.stop_margin
        return math.sqrt(2.0 * k.planning_deceleration * room) if room > 0 else 0.0
