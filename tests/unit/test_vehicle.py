"""Unit tests of services/sim/vehicle.py: the kinematic bicycle at the rear
axle, checked against the closed-form circular arc R = L / tan(delta)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from sim_reference import advance

from runtime.params import CarParams, load
from services.sim.geometry import Pose

CAR = load(CarParams)
L = CAR.wheelbase


def wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def arc(pose: Pose, speed: float, steering: float, wheelbase: float, t: float) -> Pose:
    """Closed form: the rear axle moves on a circle of radius R about the
    instantaneous centre, which lies R to the left of the car."""
    radius = wheelbase / math.tan(steering)
    cx, cy = pose.x - radius * math.sin(pose.yaw), pose.y + radius * math.cos(pose.yaw)
    yaw = pose.yaw + speed * t / radius
    return Pose(cx + radius * math.sin(yaw), cy - radius * math.cos(yaw), wrap(yaw))


def assert_pose(actual: Pose, expected: Pose, tol: float = 1e-9) -> None:
    assert actual.x == pytest.approx(expected.x, abs=tol)
    assert actual.y == pytest.approx(expected.y, abs=tol)
    assert wrap(actual.yaw - expected.yaw) == pytest.approx(0.0, abs=tol)


# ------------------------------------------------------------------ straight


def test_straight_line():
    out = advance(Pose(1.0, 2.0, 0.3), 2.0, 0.0, L, 0.5)
    assert_pose(out, Pose(1.0 + math.cos(0.3), 2.0 + math.sin(0.3), 0.3), 1e-12)
    assert out.yaw == pytest.approx(0.3, abs=1e-15)


def test_straight_reverse():
    out = advance(Pose(0.0, 0.0, math.pi / 2), -1.0, 0.0, L, 2.0)
    assert_pose(out, Pose(0.0, -2.0, math.pi / 2), 1e-12)


def test_zero_speed_does_not_move():
    start = Pose(1.0, -1.0, 0.7)
    assert_pose(advance(start, 0.0, 0.3, L, 1.0), start, 0.0)
    assert_pose(advance(start, 0.0, 0.0, L, 1.0), start, 0.0)


def test_tiny_steering_is_continuous_with_straight():
    start = Pose(0.0, 0.0, 0.4)
    straight = advance(start, 1.0, 0.0, L, 1.0)
    for steer in (1e-12, -1e-12, 1e-8, -1e-8):
        out = advance(start, 1.0, steer, L, 1.0)
        assert_pose(out, straight, 1e-6)


# ---------------------------------------------------------------------- arcs


def test_quarter_circle_left():
    steer = math.atan(L / 1.0)  # R = 1 m
    out = advance(Pose(0.0, 0.0, 0.0), 1.0, steer, L, math.pi / 2)
    assert_pose(out, Pose(1.0, 1.0, math.pi / 2), 1e-12)


def test_quarter_circle_right():
    steer = -math.atan(L / 1.0)
    out = advance(Pose(0.0, 0.0, 0.0), 1.0, steer, L, math.pi / 2)
    assert_pose(out, Pose(1.0, -1.0, -math.pi / 2), 1e-12)


def test_full_circle_returns_to_start():
    steer = math.atan(L / 2.0)  # R = 2 m
    start = Pose(3.0, -1.0, 1.0)
    out = advance(start, 1.0, steer, L, 2 * math.pi * 2.0)
    assert_pose(out, start, 1e-9)


def test_reverse_with_left_steering():
    # Backing up with the wheels turned left: the rear axle runs backwards on
    # the same circle (centre 1 m to the left), so yaw decreases.
    steer = math.atan(L / 1.0)
    out = advance(Pose(0.0, 0.0, 0.0), -1.0, steer, L, math.pi / 2)
    assert_pose(out, Pose(-1.0, 1.0, -math.pi / 2), 1e-12)


@pytest.mark.parametrize("steer", [0.34, -0.34, 0.1, -0.05, 0.2])
@pytest.mark.parametrize("speed", [1.0, 3.5, -1.0])
@pytest.mark.parametrize("yaw", [0.0, 1.2, -2.9, 3.0])
def test_matches_closed_form_arc(steer, speed, yaw):
    start = Pose(0.5, -0.25, yaw)
    for t in (0.005, 0.3, 2.0):
        out = advance(start, speed, steer, L, t)
        assert_pose(out, arc(start, speed, steer, L, t), 1e-9)


@pytest.mark.parametrize("steer", [0.34, -0.2])
def test_stays_on_circle_with_arc_length_chord(steer):
    radius = L / math.tan(steer)
    start = Pose(0.0, 0.0, 0.0)
    centre = (0.0, radius)
    for t in (0.1, 0.5, 1.0, 2.0):
        out = advance(start, 1.5, steer, L, t)
        assert math.hypot(out.x - centre[0], out.y - centre[1]) == pytest.approx(abs(radius), abs=1e-12)
        chord = math.hypot(out.x - start.x, out.y - start.y)
        assert chord == pytest.approx(2 * abs(radius) * abs(math.sin(1.5 * t / (2 * radius))), abs=1e-12)


def test_wheelbase_matters():
    a = advance(Pose(0, 0, 0), 1.0, 0.3, 0.3, 1.0)
    b = advance(Pose(0, 0, 0), 1.0, 0.3, 0.6, 1.0)
    assert a.yaw == pytest.approx(math.tan(0.3) / 0.3)
    assert b.yaw == pytest.approx(math.tan(0.3) / 0.6)


# ------------------------------------------------------------ exact integration


@pytest.mark.parametrize("steer", [0.0, 0.34, -0.17])
@pytest.mark.parametrize("speed", [2.0, -0.7])
def test_many_small_steps_equal_one_big_step(steer, speed):
    start = Pose(1.0, 2.0, -0.5)
    big = advance(start, speed, steer, L, 1.0)
    pose = start
    for _ in range(200):
        pose = advance(pose, speed, steer, L, 0.005)
    assert_pose(pose, big, 1e-9)


def test_split_steps_compose():
    start = Pose(0.0, 0.0, 0.0)
    mid = advance(start, 1.0, 0.25, L, 0.37)
    assert_pose(advance(mid, 1.0, 0.25, L, 0.63), advance(start, 1.0, 0.25, L, 1.0), 1e-12)


# ------------------------------------------------------------------ yaw wrap


def test_yaw_wraps_across_pi_turning_left():
    steer = math.atan(L)  # R = 1, so yaw advances by the distance driven
    out = advance(Pose(0.0, 0.0, 3.0), 1.0, steer, L, 0.5)
    assert out.yaw == pytest.approx(3.5 - 2 * math.pi, abs=1e-12)
    assert -math.pi < out.yaw <= math.pi


def test_yaw_wraps_across_minus_pi_turning_right():
    steer = -math.atan(L)
    out = advance(Pose(0.0, 0.0, -3.0), 1.0, steer, L, 0.5)
    assert out.yaw == pytest.approx(-3.5 + 2 * math.pi, abs=1e-12)
    assert -math.pi < out.yaw <= math.pi


def test_yaw_stays_wrapped_over_many_turns():
    rng = np.random.default_rng(3)
    pose = Pose(0.0, 0.0, 0.0)
    total = 0.0
    for _ in range(500):
        steer = float(rng.uniform(-0.34, 0.34))
        dt = float(rng.uniform(0.001, 0.5))
        pose = advance(pose, 4.0, steer, L, dt)
        total += 4.0 * dt * math.tan(steer) / L
        assert -math.pi <= pose.yaw <= math.pi
    assert wrap(pose.yaw - total) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("yaw", [4.0, -4.0, 7.0, 2 * math.pi + 0.3])
def test_straight_branch_also_wraps_yaw(yaw):
    """An unwrapped start yaw is wrapped by a straight step too, as by a curved one."""
    out = advance(Pose(0.0, 0.0, yaw), 1.0, 0.0, L, 0.1)
    assert -math.pi < out.yaw <= math.pi
    assert out.yaw == pytest.approx(wrap(yaw), abs=1e-12)
    assert out.x == pytest.approx(0.1 * math.cos(yaw), abs=1e-12)
    curved = advance(Pose(0.0, 0.0, yaw), 1.0, 0.2, L, 0.1)
    assert -math.pi < curved.yaw <= math.pi
