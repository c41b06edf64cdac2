"""Unit tests of the pure-pursuit wall follower (services/wall_follower/pursuit.py)
fed hand-built wall estimates.

Laser frame: x forward, y left; side +1 = left wall, -1 = right wall;
steering positive = left. A LineFeature is the line n.p = distance with n the
unit normal from the LiDAR toward the wall: the right wall at distance d has
normal (0, -1), a wall straight ahead has normal (1, 0) and along = y.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.params import CarParams, WallFollowerParams, load
from schemas import FollowerMode, LineFeature, SpeedLimit, WallEstimate
from services.wall_follower.pursuit import Pursuit, intersect, offset_line, predict, spans_path

WF = load(WallFollowerParams)
CAR = load(CarParams)
K = WF.pursuit
D = WF.desired_distance
HORIZON = CAR.command_delay + K.processing_latency


def line(nx: float, ny: float, distance: float, along_min: float = -3.0, along_max: float = 3.0) -> LineFeature:
    angle = math.atan2(nx, -ny)
    if angle > math.pi / 2:
        angle -= math.pi
    elif angle <= -math.pi / 2:
        angle += math.pi
    return LineFeature(normal=(nx, ny), distance=distance, angle=angle, inliers=300, along_min=along_min,
                       along_max=along_max, rms_residual=0.01)


def side_line(side: int, distance: float, angle: float = 0.0) -> LineFeature:
    """The wall on `side` at `distance`, its direction `angle` from the heading."""
    return line(side * -math.sin(angle), side * math.cos(angle), distance)


def right(distance: float = D, angle: float = 0.0) -> LineFeature:
    return side_line(-1, distance, angle)


def left(distance: float = D, angle: float = 0.0) -> LineFeature:
    return side_line(1, distance, angle)


def ahead(distance: float, along_min: float = -3.0, along_max: float = 3.0) -> LineFeature:
    return line(1.0, 0.0, distance, along_min, along_max)


def estimate(right_wall=None, left_wall=None, front=None, free_ahead=None) -> WallEstimate:
    return WallEstimate(stamp=0.0, right_robust=right_wall, left_robust=left_wall, front=front,
                        free_ahead=free_ahead)


def params(**changes) -> WallFollowerParams:
    return WallFollowerParams.model_validate({**WF.model_dump(), **changes})


def plan(est: WallEstimate, follower: WallFollowerParams = WF, last=None):
    pursuit = Pursuit(follower, CAR)
    if last is not None:
        pursuit.last = last
    return pursuit.update(est)


def followed(side: int, distance: float = D, angle: float = 0.0, **kw) -> WallEstimate:
    wall = side_line(side, distance, angle)
    return estimate(right_wall=wall, **kw) if side < 0 else estimate(left_wall=wall, **kw)


LEFT = params(side=1)


def follower_for(side: int) -> WallFollowerParams:
    return WF if side < 0 else LEFT


def test_packaged_defaults_are_what_these_tests_assume():
    assert WF.side == -1 and WF.controller == "pursuit"
    assert WF.velocity == 1.0 and D == 1.0


# ------------------------------------------------------------- straight wall


@pytest.mark.parametrize("side", [-1, 1])
def test_parallel_at_the_desired_distance_goes_straight(side):
    p = plan(followed(side), follower_for(side))
    assert p.mode == FollowerMode.FOLLOW
    assert p.steering_angle == pytest.approx(0.0, abs=1e-9)
    assert p.speed == pytest.approx(WF.velocity)
    assert p.error == pytest.approx(0.0, abs=1e-12)
    assert p.curvature == pytest.approx(0.0, abs=1e-9)
    assert p.target[1] == pytest.approx(0.0, abs=1e-9)
    assert p.target[0] >= K.lookahead_min


@pytest.mark.parametrize("distance", [1.05, 1.2, 1.5])
def test_too_far_from_the_right_wall_steers_right(distance):
    p = plan(followed(-1, distance))
    assert p.steering_angle < 0
    assert p.error == pytest.approx(D - distance)
    assert p.target[1] < 0


@pytest.mark.parametrize("distance", [0.95, 0.8, 0.5])
def test_too_close_to_the_right_wall_steers_left(distance):
    p = plan(followed(-1, distance))
    assert p.steering_angle > 0
    assert p.target[1] > 0


@pytest.mark.parametrize("distance", [0.5, 0.8, 0.95, 1.05, 1.2, 1.5])
def test_left_wall_is_the_mirror_of_the_right(distance):
    r = plan(followed(-1, distance))
    lft = plan(followed(1, distance), LEFT)
    assert lft.steering_angle == pytest.approx(-r.steering_angle, abs=1e-12)
    assert lft.speed == pytest.approx(r.speed)
    assert lft.target == pytest.approx((r.target[0], -r.target[1]), abs=1e-12)
    # Too far from a left wall steers left (toward it), too close steers right.
    assert math.copysign(1.0, lft.steering_angle) == (1.0 if distance > D else -1.0)


def test_steering_grows_with_the_error_and_saturates():
    small = plan(followed(-1, 1.03)).steering_angle
    larger = plan(followed(-1, 1.08)).steering_angle
    saturated = plan(followed(-1, 1.2)).steering_angle
    assert saturated < larger < small < 0
    assert saturated == pytest.approx(-CAR.max_steering_angle)
    # Farther off than the look-ahead the target is nearly abeam: the arc of
    # radius error/2 that reaches the path, still a firm turn toward it.
    far = plan(followed(-1, 3.0))
    assert far.steering_angle < -0.25
    assert far.curvature == pytest.approx(-1.0, abs=0.01)


@pytest.mark.parametrize("side", [-1, 1])
@pytest.mark.parametrize("heading", [0.1, 0.3])
def test_heading_toward_the_wall_steers_away(side, heading):
    """The car heading `heading` rad toward the wall on `side`: in the laser
    frame the wall's direction is rotated by -side*heading (a right wall seen
    at +heading comes closer ahead)."""
    wall_angle = -side * heading
    p = plan(followed(side, D, wall_angle), follower_for(side))
    assert p.mode == FollowerMode.FOLLOW
    assert -side * p.steering_angle > 0  # away from the wall
    away = plan(followed(side, D, -wall_angle), follower_for(side))  # heading away: steer back toward it
    assert side * away.steering_angle > 0


def test_heading_error_steers_more_when_larger():
    a = plan(followed(-1, D, 0.1)).steering_angle
    b = plan(followed(-1, D, 0.3)).steering_angle
    assert b > a > 0


# ------------------------------------------------------------------- corner


def corner_plan(side: int, distance: float, follower=None):
    span = (-1.5, 3.0) if side < 0 else (-3.0, 1.5)  # reaches the corner with the followed wall
    return plan(followed(side, front=ahead(distance, *span)), follower or follower_for(side))


@pytest.mark.parametrize("side", [-1, 1])
def test_front_wall_across_the_path_is_a_corner(side):
    p = corner_plan(side, 1.5)
    assert p.mode == FollowerMode.CORNER
    assert -side * p.steering_angle > 0.1  # turns away from the followed wall
    assert -side * p.target[1] > 0


@pytest.mark.parametrize("side", [-1, 1])
def test_corner_steers_more_the_closer_the_wall(side):
    distances = [1.0, 1.2, 1.4, 1.5, 1.6, 1.7]
    steering = [-side * corner_plan(side, c).steering_angle for c in distances]
    assert all(s > 0 for s in steering)
    assert all(a >= b - 1e-12 for a, b in zip(steering, steering[1:]))  # non-increasing with the distance
    assert steering[0] == pytest.approx(CAR.max_steering_angle)
    assert steering[3] > steering[5]


def test_far_corner_is_planned_but_not_yet_steered():
    p = corner_plan(-1, 4.0)
    assert p.mode == FollowerMode.CORNER
    assert p.steering_angle == pytest.approx(0.0, abs=1e-9)


def test_front_wall_beyond_corner_range_is_ignored():
    p = corner_plan(-1, K.corner_range + 0.5)
    assert p.mode == FollowerMode.FOLLOW


@pytest.mark.parametrize("side", [-1, 1])
def test_corner_entry_swings_wide_only_gently(side):
    """By design the corner arc is moved apex_shift toward the followed wall (a
    wide entry cuts the corner less), reached by a ramp, not a jump: at most a
    brief steer of 0.2 rad toward the followed wall before the turn (what a
    0.56 m look-ahead needs to take the 0.09 m ramp), never the full lock."""
    for c in np.arange(1.5, 2.35, 0.05):
        p = corner_plan(side, float(c))
        assert p.mode == FollowerMode.CORNER
        assert -side * p.steering_angle >= -0.2, f"front wall at {c:.2f} m"


@pytest.mark.parametrize("side", [-1, 1])
def test_corner_path_is_continuous(side):
    pursuit = Pursuit(follower_for(side), CAR)
    span = (-1.5, 3.0) if side < 0 else (-3.0, 1.5)
    point, direction = offset_line(side_line(side, D), D, CAR.lidar_x)
    corner = pursuit._corner(point, direction, ahead(2.0, *span), D, -side)
    assert corner is not None
    path = pursuit._sample_path(point, direction, corner, np.zeros(2), 0.0)
    steps = np.hypot(*np.diff(path, axis=0).T)
    assert steps.max() <= 1.5 * K.path_step


def test_corner_slows_for_the_arc_at_high_speed():
    """At 3 m/s the corner caps the speed (v^2 <= v_arc^2 + 2 a d), tighter the closer the wall."""
    fast = params(velocity=3.0)
    v_arc = math.sqrt(K.max_lateral_acceleration * K.fillet_radius)
    speeds = {c: corner_plan(-1, c, fast).speed for c in (1.6, 2.0, 5.0)}
    assert speeds[5.0] == pytest.approx(3.0)
    assert speeds[1.6] < speeds[2.0] < 3.0
    assert speeds[1.6] >= min(v_arc, K.min_speed) - 1e-9
    # The cap of the arc starting d ahead: start = vertex - back along the path.
    c = 2.0
    start_x = c + CAR.lidar_x - (D - K.apex_shift) - K.fillet_radius * math.tan(math.pi / 4)
    d = math.hypot(start_x, K.apex_shift)
    assert speeds[c] <= math.sqrt(v_arc**2 + 2 * K.planning_deceleration * d) + 1e-9


@pytest.mark.parametrize("side", [-1, 1])
def test_front_wall_not_spanning_the_path_is_ignored(side):
    """The far wall of an alcove behind the followed wall: its extent lies entirely beyond the followed wall."""
    beyond = (-3.0, -1.5) if side < 0 else (1.5, 3.0)
    p = plan(followed(side, front=ahead(2.5, *beyond)), follower_for(side))
    assert p.mode == FollowerMode.FOLLOW
    assert p.steering_angle == pytest.approx(0.0, abs=1e-9)
    spanning = plan(followed(side, front=ahead(2.5, *((-1.5, 3.0) if side < 0 else (-3.0, 1.5)))),
                    follower_for(side))
    assert spanning.mode == FollowerMode.CORNER  # the same wall reaching across the path is a corner


# ---------------------------------------------------------------- spans_path


def test_spans_path_geometry():
    origin, forward = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    margin = K.span_margin
    assert spans_path(ahead(2.5, -1.5, 3.0), origin, forward, margin)
    assert not spans_path(ahead(2.5, -3.0, -1.5), origin, forward, margin)
    assert not spans_path(ahead(2.5, 1.0, 3.0), origin, forward, margin)
    # The margin is inclusive: extent ending exactly `margin` short of the path still counts.
    assert spans_path(ahead(2.5, -3.0, -margin), origin, forward, margin)
    assert not spans_path(ahead(2.5, -3.0, -margin - 0.01), origin, forward, margin)
    assert spans_path(ahead(2.5, margin, 3.0), origin, forward, margin)
    assert not spans_path(ahead(2.5, margin + 0.01, 3.0), origin, forward, margin)


def test_spans_path_parallel_path_never_spans():
    assert not spans_path(ahead(2.5, -10.0, 10.0), np.array([0.0, 0.0]), np.array([0.0, 1.0]), 0.3)


def test_spans_path_with_an_offset_and_tilted_path():
    """The path y = 0.5 + x tan(0.3) crosses the wall x = 2.5 at y = 0.5 + 2.5 tan(0.3) = 1.273."""
    point, direction = np.array([0.0, 0.5]), np.array([math.cos(0.3), math.sin(0.3)])
    y = 0.5 + 2.5 * math.tan(0.3)
    assert spans_path(ahead(2.5, y - 0.1, y + 0.1), point, direction, 0.0)
    assert not spans_path(ahead(2.5, y + 0.05, y + 1.0), point, direction, 0.0)
    assert spans_path(ahead(2.5, y + 0.05, y + 1.0), point, direction, 0.06)
    assert not spans_path(ahead(2.5, -1.0, 0.9), point, direction, 0.3)


def test_offset_line_and_intersect():
    point, direction = offset_line(right(1.2), 1.0, CAR.lidar_x)
    assert point == pytest.approx([CAR.lidar_x, -0.2])
    assert direction == pytest.approx([1.0, 0.0])
    p, d = offset_line(ahead(2.0), 1.0, CAR.lidar_x)
    assert p == pytest.approx([CAR.lidar_x + 1.0, 0.0])
    assert d[0] >= 0 and abs(d[1]) == pytest.approx(1.0)
    assert intersect(point, direction, p, d) == pytest.approx([CAR.lidar_x + 1.0, -0.2])
    assert intersect(point, direction, point + 1.0, direction) is None


# ----------------------------------------------------------------- predict


def integrate(v: float, steering: float, wheelbase: float, horizon: float, steps: int = 20000):
    """The kinematic bicycle model by RK4, independent of predict()'s closed form."""
    k = math.tan(steering) / wheelbase

    def f(s):
        return np.array([v * math.cos(s[2]), v * math.sin(s[2]), v * k])

    s, h = np.zeros(3), horizon / steps
    for _ in range(steps):
        a = f(s)
        b = f(s + h / 2 * a)
        c = f(s + h / 2 * b)
        e = f(s + h * c)
        s = s + h / 6 * (a + 2 * b + 2 * c + e)
    return s


@pytest.mark.parametrize("v,steering,horizon", [(1.0, 0.3, 0.03), (2.0, -0.2, 0.5), (3.0, 0.34, 1.0),
                                                 (1.5, 1e-4, 0.2), (-1.0, 0.2, 0.4)])
def test_predict_matches_the_arc(v, steering, horizon):
    position, yaw = predict(v, steering, CAR.wheelbase, horizon)
    x, y, theta = integrate(v, steering, CAR.wheelbase, horizon, steps=2000)
    assert position == pytest.approx([x, y], abs=1e-9)
    assert yaw == pytest.approx(theta, abs=1e-9)
    k = math.tan(steering) / CAR.wheelbase
    assert yaw == pytest.approx(v * horizon * k)
    # On the circle of radius 1/k round (0, 1/k).
    assert math.hypot(position[0], position[1] - 1 / k) == pytest.approx(abs(1 / k), rel=1e-9)


def test_predict_straight_and_at_rest():
    position, yaw = predict(2.0, 0.0, CAR.wheelbase, 0.25)
    assert position == pytest.approx([0.5, 0.0]) and yaw == 0.0
    position, yaw = predict(0.0, 0.3, CAR.wheelbase, 0.25)
    assert position == pytest.approx([0.0, 0.0]) and yaw == 0.0


# ------------------------------------------------------ delay compensation


@pytest.mark.parametrize("steering0", [0.3, -0.3, 0.15])
def test_a_turning_previous_command_changes_the_plan(steering0):
    straight = plan(followed(-1), last=(1.0, 0.0))
    turning = plan(followed(-1), last=(1.0, steering0))
    assert straight.steering_angle == pytest.approx(0.0, abs=1e-9)
    # The car will have turned by the time the command lands: steer back against it.
    assert turning.steering_angle * steering0 < 0
    assert turning.target != pytest.approx(straight.target)


@pytest.mark.parametrize("v0,steering0,distance", [(1.0, 0.3, 1.0), (2.0, -0.2, 1.2), (1.0, 0.0, 0.8),
                                                   (3.0, 0.34, 0.9)])
def test_target_is_on_the_path_seen_from_the_predicted_pose(v0, steering0, distance):
    """The target is given in the frame of the rear axle predicted over
    command_delay + processing_latency: mapped back to the current frame it
    lies on the path (the line `desired` off the wall), at least the look-ahead away."""
    p = plan(followed(-1, distance), last=(v0, steering0))
    origin, yaw = predict(v0, steering0, CAR.wheelbase, HORIZON)
    c, s = math.cos(yaw), math.sin(yaw)
    tx, ty = p.target
    current = origin + np.array([c * tx - s * ty, s * tx + c * ty])
    assert current[1] == pytest.approx(D - distance, abs=1e-9)  # the path y = -(distance - D)
    lookahead = max(K.lookahead_min, K.lookahead_time * v0)
    assert math.hypot(tx, ty) >= lookahead - 1e-9
    assert math.hypot(tx, ty) <= lookahead + K.path_step + 1e-9
    if steering0:
        # Without the prediction the same target would be off the path.
        assert ty != pytest.approx(D - distance, abs=1e-4)


def test_the_prediction_horizon_is_delay_plus_latency():
    """Only the horizon's sum matters: moving time from the car's delay to the processing latency changes nothing;
    a longer horizon steers back harder."""
    base = plan(followed(-1), last=(1.0, 0.3)).steering_angle
    car2 = CAR.model_copy(update={"command_delay": 0.0})
    tuning2 = K.model_copy(update={"processing_latency": HORIZON})
    pursuit = Pursuit(WF.model_copy(update={"pursuit": tuning2}), car2)
    pursuit.last = (1.0, 0.3)
    assert pursuit.update(followed(-1)).steering_angle == pytest.approx(base, abs=1e-12)
    longer = Pursuit(WF.model_copy(update={"pursuit": K.model_copy(update={"processing_latency": 0.2})}), CAR)
    longer.last = (1.0, 0.3)
    assert longer.update(followed(-1)).steering_angle < base < 0


def test_update_remembers_the_command():
    pursuit = Pursuit(WF, CAR)
    p = pursuit.update(followed(-1, 1.2))
    assert pursuit.last == (p.speed, p.steering_angle)


def test_stationary_previous_command_needs_no_compensation():
    assert plan(followed(-1), last=(0.0, 0.3)).steering_angle == pytest.approx(0.0, abs=1e-9)


# --------------------------------------------------------------- speed cap


def room(free_ahead: float) -> float:
    return free_ahead - (CAR.rear_axle_to_front - CAR.lidar_x) - K.stop_margin


@pytest.mark.parametrize("free_ahead", [0.1, 0.3, 0.45])
def test_wall_right_ahead_stops(free_ahead):
    assert room(free_ahead) <= 0
    p = plan(followed(-1, free_ahead=free_ahead), params(velocity=2.0))
    assert p.speed == 0.0


@pytest.mark.parametrize("free_ahead", [0.7, 0.8, 1.0])
def test_moderate_free_distance_caps_the_speed(free_ahead):
    p = plan(followed(-1, free_ahead=free_ahead), params(velocity=2.0))
    expected = math.sqrt(2 * K.planning_deceleration * room(free_ahead))
    assert expected < 2.0
    assert p.speed < 2.0
    assert p.speed == pytest.approx(max(expected, K.min_speed), rel=1e-9)


def test_the_braking_limit_is_not_raised_to_min_speed():
    """min_speed floors the curve limits only: a speed that would not stop in the room ahead is the
    safety controller's to refuse, so the follower never asks for it."""
    free_ahead = room(0.0) * -1 + 0.01  # 1 cm of room
    p = plan(followed(-1, free_ahead=free_ahead), params(velocity=2.0))
    assert p.speed == pytest.approx(math.sqrt(2 * K.planning_deceleration * 0.01))
    assert p.speed < K.min_speed
    assert p.speed_limit == SpeedLimit.BRAKING


def test_ample_free_distance_does_not_cap():
    assert plan(followed(-1, free_ahead=5.0), params(velocity=2.0)).speed == pytest.approx(2.0)
    assert plan(followed(-1, free_ahead=None), params(velocity=2.0)).speed == pytest.approx(2.0)


def test_curvature_caps_the_speed():
    """A hard correction at 4 m/s: v <= sqrt(a_lat / |curvature|)."""
    p = plan(followed(-1, 0.7), params(velocity=4.0))
    assert abs(p.curvature) > 0
    assert p.speed == pytest.approx(min(4.0, math.sqrt(K.max_lateral_acceleration / abs(p.curvature))))
    assert p.speed < 4.0


# ------------------------------------------------------------- two walls


def test_narrow_corridor_centres():
    p = plan(estimate(right(0.7), left(0.7)))
    assert p.mode == FollowerMode.CENTRE
    assert p.steering_angle == pytest.approx(0.0, abs=1e-9)
    assert p.error == pytest.approx(D - 0.7)


def test_narrow_corridor_off_centre_steers_to_the_middle():
    toward_left = plan(estimate(right(0.5), left(0.9)))
    assert toward_left.mode == FollowerMode.CENTRE
    assert toward_left.steering_angle > 0
    toward_right = plan(estimate(right(0.9), left(0.5)))
    assert toward_right.mode == FollowerMode.CENTRE and toward_right.steering_angle < 0
    # A left follower centres the same way.
    assert plan(estimate(right(0.5), left(0.9)), LEFT).steering_angle > 0


def test_wide_corridor_follows_the_wall():
    p = plan(estimate(right(1.0), left(1.5)))
    assert p.mode == FollowerMode.FOLLOW
    assert p.steering_angle == pytest.approx(0.0, abs=1e-9)


def test_narrow_but_not_parallel_walls_are_not_a_corridor():
    p = plan(estimate(right(0.7), left(0.7, 2 * K.parallel_tolerance)))
    assert p.mode == FollowerMode.FOLLOW


def test_lost_wall_holds_the_lane_against_the_other_wall():
    pursuit = Pursuit(WF, CAR)
    assert pursuit.update(estimate(right(1.0), left(1.5))).mode == FollowerMode.FOLLOW
    held = pursuit.update(estimate(left_wall=left(1.5)))
    assert held.mode == FollowerMode.OTHER_WALL
    assert held.error is None
    assert held.steering_angle == pytest.approx(0.0, abs=1e-9)
    drifted = pursuit.update(estimate(left_wall=left(1.3)))  # 0.2 m too close to the other wall
    assert drifted.mode == FollowerMode.OTHER_WALL
    assert drifted.steering_angle < 0
    back = pursuit.update(estimate(right(1.0), left(1.5)))
    assert back.mode == FollowerMode.FOLLOW


def test_lost_wall_without_history_is_blind():
    p = plan(estimate(left_wall=left(1.5)))
    assert p.mode == FollowerMode.BLIND
    assert p.steering_angle == 0.0


@pytest.mark.parametrize("velocity", [0.5, 1.0, 2.0, 3.0])
def test_no_walls_is_blind(velocity):
    p = plan(estimate(), params(velocity=velocity))
    assert p.mode == FollowerMode.BLIND
    assert p.target is None
    assert p.steering_angle == 0.0
    assert p.error is None
    assert p.speed <= K.blind_speed + 1e-12
    assert p.speed == pytest.approx(min(velocity, K.blind_speed))


def test_blind_with_a_wall_right_ahead_stops():
    assert plan(estimate(free_ahead=0.3), params(velocity=2.0)).speed == 0.0


def test_the_reported_path_is_in_the_rear_axle_frame_of_the_scan_not_the_predicted_one():
    follower = Pursuit(WF, CAR)
    follower.last = (2.0, 0.3)  # turning hard: the predicted frame is well off the scan's
    plan = follower.update(estimate(right(D + 0.3)))
    path = np.array(plan.path)
    assert len(path) >= 10
    np.testing.assert_allclose(path[:, 1], -0.3, atol=1e-3)  # D off the wall at y = -(D + 0.3)
    np.testing.assert_allclose(np.diff(path[:, 0]), 0.25, atol=1e-3)
    assert plan.status(WF, 0.0).path == [tuple(p) for p in plan.path]
