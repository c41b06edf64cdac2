"""The single-track model (services/sim/dynamics.py) against the published equations: CommonRoad's
vehicle_dynamics_st in its linear range, integrated by scipy at a tight tolerance (the reference),
the linear bicycle's steady-state yaw rate, the kinematic limit at low speed, and the friction limit.

Run with -s to see the measured integration errors."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from runtime.params import CarParams, SimParams, load
from services.sim import dynamics
from services.sim.dynamics import BodyState, G
from services.sim.geometry import Pose
from services.sim.simulator import Simulator
from services.sim.world import World

CAR = load(CarParams)
P = CAR.single_track
DT = load(SimParams).physics_dt
WHEELBASE = P.cog_to_front_axle + P.cog_to_rear_axle


def commonroad_st(v: float, steering: float, accel: float = 0.0):
    """CommonRoad's vehicle_dynamics_st right-hand side for (x, y, yaw, beta, yaw rate), as its
    documentation writes it (no friction limit: its tires are linear), for the reference integration."""
    p, lf, lr, h = P, P.cog_to_front_axle, P.cog_to_rear_axle, P.cog_height
    gf, gr = G * lr - accel * h, G * lf + accel * h

    def f(_t, s):
        _, _, yaw, beta, r = s
        r_dot = (-p.friction * p.mass / (v * p.yaw_inertia * WHEELBASE)
                 * (lf ** 2 * p.cornering_front * gf + lr ** 2 * p.cornering_rear * gr) * r
                 + p.friction * p.mass / (p.yaw_inertia * WHEELBASE)
                 * (lr * p.cornering_rear * gr - lf * p.cornering_front * gf) * beta
                 + p.friction * p.mass / (p.yaw_inertia * WHEELBASE) * lf * p.cornering_front * gf * steering)
        beta_dot = ((p.friction / (v ** 2 * WHEELBASE) * (p.cornering_rear * gr * lr - p.cornering_front * gf * lf)
                     - 1) * r
                    - p.friction / (v * WHEELBASE) * (p.cornering_rear * gr + p.cornering_front * gf) * beta
                    + p.friction / (v * WHEELBASE) * p.cornering_front * gf * steering)
        return [v * math.cos(yaw + beta), v * math.sin(yaw + beta), r, beta_dot, r_dot]
    return f


def integrate(v: float, steering: float, seconds: float, dt: float = DT) -> BodyState:
    s = BodyState(0.0, 0.0, 0.0)
    for _ in range(round(seconds / dt)):
        s = dynamics.rk4(P, s, v, v, steering, dt)
    return s


def reference(v: float, steering: float, seconds: float) -> np.ndarray:
    return solve_ivp(commonroad_st(v, steering), (0.0, seconds), [0.0] * 5, method="DOP853",
                     rtol=1e-12, atol=1e-12).y[:, -1]


def lateral_demand(v: float, steering: float) -> float:
    understeer = (1 / P.cornering_front - 1 / P.cornering_rear) / (P.friction * G)  # s^2/m, K_us
    return v * v * steering / (WHEELBASE + understeer * v * v)


# Inside the friction limit all the way: in steady state, and in the step onto the steering (whose
# front slip angle is the whole steering angle at first: delta C_Sf < 1 keeps that axle unsaturated).
LINEAR = [(v, d) for v in (1.0, 2.0, 4.0, 6.0) for d in (0.02, 0.05, 0.1, 0.2)
          if lateral_demand(v, d) < 0.5 * P.friction * G and d * P.cornering_front < 1.0]


@pytest.mark.parametrize("v, steering", LINEAR)
def test_rk4_at_the_physics_rate_agrees_with_the_reference_integration(v, steering):
    seconds = 1.0
    ours, ref = integrate(v, steering, seconds), reference(v, steering, seconds)
    position_error = math.hypot(ours.x - ref[0], ours.y - ref[1])
    print(f"\nv {v} m/s, steering {steering} rad, {seconds} s: position error {position_error:.2e} m, "
          f"yaw rate error {abs(ours.yaw_rate - ref[4]):.2e} rad/s")
    assert position_error < 1e-6
    assert abs(ours.yaw_rate - ref[4]) < 1e-6 and abs(ours.slip_angle - ref[3]) < 1e-6


def test_the_error_falls_as_the_fourth_power_of_the_step():
    v, steering, seconds = 4.0, 0.05, 0.5
    ref = reference(v, steering, seconds)
    errors = [math.hypot(s.x - ref[0], s.y - ref[1]) for s in (integrate(v, steering, seconds, dt)
                                                              for dt in (0.02, 0.01))]
    order = math.log2(errors[0] / errors[1])
    print(f"\nRK4 position error at 20 ms {errors[0]:.2e} m, at 10 ms {errors[1]:.2e} m: order {order:.2f}")
    assert 3.5 < order < 4.5


@pytest.mark.parametrize("v", [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
def test_steady_state_yaw_rate_is_the_linear_bicycle_s(v):
    """r = v delta / (L + K_us v^2), K_us = (1/C_Sf - 1/C_Sr) / (mu g) for these normalised stiffnesses."""
    steering = 0.02
    settled = integrate(v, steering, 3.0)
    expected = lateral_demand(v, steering) / v
    assert settled.yaw_rate == pytest.approx(expected, rel=1e-6)
    kinematic = v * steering / WHEELBASE
    assert settled.yaw_rate < kinematic  # understeer: C_Sf < C_Sr


def test_below_the_switch_speed_the_car_turns_on_the_kinematic_circle():
    sim = Simulator(World([[-50.0, 20.0, 50.0, 20.0]]), CAR.model_copy(update={"model": "single_track",
                                                                             "command_timeout": 1e9}),
                    load_lidar(), Pose(0.0, 0.0, 0.0))
    steering, speed = 0.3, 0.3  # below kinematic_below: no tire model
    radius = CAR.wheelbase / math.tan(steering)  # the rear axle's circle

    def centre() -> tuple[float, float]:
        pose = sim.truth.pose
        return pose.x - radius * math.sin(pose.yaw), pose.y + radius * math.cos(pose.yaw)
    sim.set_command(speed, steering)
    for _ in range(round(2.0 / DT)):  # past the command delay, the servo's ramp and the motor's
        sim.step(DT)
    first = centre()
    for _ in range(round(5.0 / DT)):
        sim.step(DT)
    t = sim.truth
    assert t.slip_angle == pytest.approx(dynamics.kinematic_slip(P, steering)) and not t.sliding
    assert math.dist(first, centre()) < 1e-9  # the same circle all along


def load_lidar():
    from runtime.params import LidarParams
    return load(LidarParams)


def test_past_mu_g_the_car_slides_wide_instead_of_turning_tighter():
    v, steering = 4.0, CAR.max_steering_angle  # asks for over 20 m/s^2 of lateral acceleration
    assert lateral_demand(v, steering) > 1.4 * P.friction * G
    s = BodyState(0.0, 0.0, 0.0)
    peak, slid = 0.0, False
    for _ in range(round(2.0 / DT)):
        s, motion = dynamics.step(P, s, v, v, steering, DT)
        peak, slid = max(peak, abs(motion.lateral_acceleration)), slid or motion.sliding
    assert slid and peak <= P.friction * G * (1 + 1e-9)
    # It turns on a wider circle than its wheels point: v^2 / a_y >= v^2 / (mu g), past the kinematic radius.
    assert v / abs(s.yaw_rate) > CAR.wheelbase / math.tan(steering)


def test_the_packaged_car_is_single_track_and_the_kinematic_one_stays_selectable():
    """The single-track car is the packaged default; `model: kinematic` in a car file is the bicycle
    without slip, as it always drove."""
    assert CAR.model == "single_track"
    kinematic = load(CarParams, overrides={"model": "kinematic", "command_timeout": 1e9})
    sim = Simulator(World([[-50.0, -1.0, 50.0, -1.0]]), kinematic, load_lidar(), Pose(0.0, 0.0, 0.0))
    sim.set_command(2.0, 0.1)
    for _ in range(200):
        sim.step(DT)
    assert sim.body is None and sim.truth.slip_angle == 0.0
    assert sim.truth.yaw_rate == pytest.approx(sim.truth.speed * math.tan(sim.truth.steering) / CAR.wheelbase)


def test_a_single_track_car_file_must_carry_its_parameters_and_fit_its_wheelbase():
    with pytest.raises(ValueError, match="needs the single_track section"):
        CarParams.model_validate({**CAR.model_dump(), "model": "single_track", "single_track": None})
    with pytest.raises(ValueError, match="not the wheelbase"):
        CarParams.model_validate({**CAR.model_dump(), "model": "single_track", "wheelbase": 0.4})
    kinematic = {**CAR.model_dump(), "model": "kinematic", "wheelbase": 0.4}
    assert CarParams.model_validate(kinematic).wheelbase == 0.4  # kinematic: its axles unused
