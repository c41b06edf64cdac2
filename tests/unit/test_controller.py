"""Unit tests of services/wall_follower/controller.py (the seed's PD law)."""
from __future__ import annotations

import pytest

from runtime.params import CarParams, WallFollowerParams, load
from schemas import WallEstimate, WallLine
from services.wall_follower.controller import SeedPD
from services.wall_follower.plan import Plan

BASE = load(WallFollowerParams)
CAR = load(CarParams)
MAX_STEER = CAR.max_steering_angle


class SeedOnOneWall(SeedPD):
    """The seed PD fed one fitted wall on its own side, as the cases below are stated."""

    def see(self, stamp: float, line: WallLine | None) -> Plan:
        side = "left" if self.params.side > 0 else "right"
        return self.update(WallEstimate(stamp=stamp, **{side: line}))


def wall(distance: float, slope: float = 0.0) -> WallLine:
    return WallLine(distance=distance, slope=slope, intercept=distance, angle=0.0, points=20, rms_residual=0.0)


def pd(side: int, kp: float = 1.0, kd: float = 0.0, ki: float = 0.0, **more) -> SeedOnOneWall:
    params = BASE.model_copy(update={"side": side, "kp": kp, "kd": kd, "ki": ki, "desired_distance": 1.0, **more})
    return SeedOnOneWall(params, CAR)


# ------------------------------------------------------------ proportional sign


def test_too_far_from_left_wall_steers_left():
    out = pd(+1).see(0.0, wall(1.2))
    assert out.steering_angle > 0
    assert out.steering_angle == pytest.approx(0.2)
    assert out.error == pytest.approx(-0.2)


def test_too_close_to_left_wall_steers_right():
    out = pd(+1).see(0.0, wall(0.8))
    assert out.steering_angle < 0
    assert out.steering_angle == pytest.approx(-0.2)
    assert out.error == pytest.approx(0.2)


def test_too_far_from_right_wall_steers_right():
    out = pd(-1).see(0.0, wall(1.2))
    assert out.steering_angle < 0
    assert out.steering_angle == pytest.approx(-0.2)
    assert out.error == pytest.approx(-0.2)


def test_too_close_to_right_wall_steers_left():
    out = pd(-1).see(0.0, wall(0.8))
    assert out.steering_angle > 0
    assert out.steering_angle == pytest.approx(0.2)


@pytest.mark.parametrize("side", [-1, 1])
def test_at_desired_distance_and_parallel_goes_straight(side):
    out = pd(side, kd=0.5).see(0.0, wall(1.0, 0.0))
    assert out.steering_angle == 0.0
    assert out.error == 0.0


@pytest.mark.parametrize("side", [-1, 1])
def test_proportional_gain_scales_output(side):
    small = pd(side, kp=0.5).see(0.0, wall(1.1)).steering_angle
    big = pd(side, kp=1.5).see(0.0, wall(1.1)).steering_angle
    assert big == pytest.approx(3 * small)
    assert small == pytest.approx(side * 0.05)


# ----------------------------------------------------------------- slope term


@pytest.mark.parametrize("side", [-1, 1])
def test_positive_slope_steers_left_on_either_side(side):
    out = pd(side, kp=0.0, kd=0.5).see(0.0, wall(1.0, 0.2))
    assert out.steering_angle == pytest.approx(0.1)


@pytest.mark.parametrize("side", [-1, 1])
def test_negative_slope_steers_right_on_either_side(side):
    out = pd(side, kp=0.0, kd=0.5).see(0.0, wall(1.0, -0.2))
    assert out.steering_angle == pytest.approx(-0.1)


@pytest.mark.parametrize("side", [-1, 1])
@pytest.mark.parametrize("distance,slope", [(1.1, 0.1), (0.9, -0.05), (1.05, -0.2), (0.95, 0.15)])
def test_full_law(side, distance, slope):
    kp, kd = 1.0, 0.5
    out = pd(side, kp=kp, kd=kd).see(0.0, wall(distance, slope))
    expected = -side * kp * (1.0 - distance) + kd * slope
    assert out.steering_angle == pytest.approx(expected, abs=1e-12)


# ------------------------------------------------------------------- clipping


@pytest.mark.parametrize("side", [-1, 1])
def test_clipped_at_max_steering_angle(side):
    far = pd(side).see(0.0, wall(5.0)).steering_angle
    close = pd(side).see(0.0, wall(0.01)).steering_angle
    assert far == pytest.approx(side * MAX_STEER, abs=0)
    assert close == pytest.approx(-side * MAX_STEER, abs=0)


def test_slope_term_is_clipped_too():
    assert pd(+1, kp=0.0, kd=10.0).see(0.0, wall(1.0, 1.0)).steering_angle == MAX_STEER
    assert pd(-1, kp=0.0, kd=10.0).see(0.0, wall(1.0, -1.0)).steering_angle == -MAX_STEER


def test_clip_uses_the_given_max():
    ctl = SeedOnOneWall(BASE.model_copy(update={"side": 1, "kp": 1.0, "kd": 0.0, "ki": 0.0}),
                        CAR.model_copy(update={"max_steering_angle": 0.1}))
    assert ctl.see(0.0, wall(BASE.desired_distance + 1.0)).steering_angle == 0.1


# ------------------------------------------------------------------ no wall


@pytest.mark.parametrize("side", [-1, 1])
def test_no_wall_goes_straight_at_velocity(side):
    ctl = pd(side, velocity=1.7)
    out = ctl.see(0.0, None)
    assert (out.speed, out.steering_angle, out.error) == (1.7, 0.0, None)


def test_speed_is_the_configured_velocity():
    for v in (0.5, 1.0, 2.0):
        assert pd(+1, velocity=v).see(0.0, wall(1.3, 0.1)).speed == v


# ------------------------------------------------------------------- integral


def test_integral_term_ignored_when_ki_is_zero():
    ctl = pd(+1, kp=1.0, ki=0.0)
    outs = [ctl.see(t, wall(1.2)).steering_angle for t in (0.0, 0.5, 1.0, 2.0)]
    assert outs == pytest.approx([0.2] * 4)


def test_integral_accumulates_error_times_dt():
    ki = 0.5
    ctl = pd(+1, kp=1.0, ki=ki)
    e = 1.0 - 1.1  # -0.1: too far from the left wall
    first = ctl.see(0.0, wall(1.1)).steering_angle
    assert first == pytest.approx(0.1)  # first sample: nothing integrated yet
    second = ctl.see(0.2, wall(1.1)).steering_angle
    assert second == pytest.approx(-(e + ki * e * 0.2))
    third = ctl.see(0.5, wall(1.1)).steering_angle
    assert third == pytest.approx(-(e + ki * e * 0.5))
    assert first < second < third  # persistent error pushes harder toward the wall
    assert ctl.integral == pytest.approx(e * 0.5)


def test_integral_sign_on_the_right_side():
    ki = 1.0
    ctl = pd(-1, kp=0.0, ki=ki)
    ctl.see(0.0, wall(1.1))
    out = ctl.see(0.1, wall(1.1))
    # too far from the right wall: the integral steers right (negative)
    assert out.steering_angle == pytest.approx(ki * (1.0 - 1.1) * 0.1)
    assert out.steering_angle < 0


def test_integral_uses_stamps_not_call_count():
    a, b = pd(+1, kp=0.0, ki=1.0), pd(+1, kp=0.0, ki=1.0)
    for t in (0.0, 0.1, 0.2, 0.3, 0.4):
        out_a = a.see(t, wall(1.2))
    b.see(0.0, wall(1.2))
    out_b = b.see(0.4, wall(1.2))
    assert out_a.steering_angle == pytest.approx(out_b.steering_angle)
    assert out_b.steering_angle == pytest.approx(0.2 * 0.4)


def test_integral_ignores_repeated_or_older_stamps():
    ctl = pd(+1, kp=0.0, ki=1.0)
    ctl.see(1.0, wall(1.2))
    ctl.see(1.0, wall(1.2))  # same stamp
    ctl.see(0.5, wall(1.2))  # older stamp
    assert ctl.integral == 0.0
    assert ctl.see(1.5, wall(1.2)).steering_angle > 0  # integrates again once time moves on


def test_no_wall_does_not_integrate_the_gap():
    ctl = pd(+1, kp=0.0, ki=1.0)
    ctl.see(0.0, wall(1.2))
    ctl.see(5.0, None)
    ctl.see(5.1, wall(1.2))
    assert ctl.integral == pytest.approx(-0.2 * 0.1)
