"""Unit tests of the car's actuation with the packaged car (services/sim/vehicle.py
`Actuators`, `speed_loop`, `advance_arc`; services/sim/simulator.py): command delay,
the speed loop (its ramp at the acceleration and braking limits, its first-order
decay below the knee, its one-ERPM settling), the servo's frames and steering
rate, braking distance and time, reversing, reset and per-step collision.

Run with -s to see the measured stopping distances."""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.params import CarParams, LidarParams, SimParams, load, load_car
from services.sim.geometry import Pose
from services.sim.grid import GridMap
from services.sim.simulator import Simulator
from services.sim.vehicle import Actuators, advance_arc
from services.sim.world import World

# The physics below holds one command for seconds, as a mux re-sending it would: the
# watchdog, which would brake after command_timeout, has tests of its own (test_watchdog.py).
HELD_S = 1e9
CAR = load(CarParams, overrides={"model": "kinematic"}).model_copy(update={"command_timeout": HELD_S})
DT = load(SimParams).physics_dt
LIDAR = load(LidarParams).model_copy(update={"noise_std": 0.0})
A_MAX, B_MAX = CAR.max_acceleration, CAR.max_deceleration
RATE, DELAY = CAR.max_steering_rate, CAR.command_delay
K_ACC, K_BRAKE, RESOLUTION = CAR.accelerating_gain, CAR.braking_gain, CAR.speed_resolution
KNEE = CAR.max_speed / CAR.speed_loop_gain  # the speed error below which the loop is not at its limit
FRAME = 1.0 / CAR.servo_frame_rate
FRONT = CAR.rear_axle_to_front
MAX_STEPS = 4000


def test_packaged_car_values():
    # the numbers the rest of this file relies on
    assert (A_MAX, B_MAX, RATE, DELAY, DT) == (3.5, 3.5, 3.2, 0.02, 0.005)
    assert (CAR.speed_loop_gain, CAR.speed_to_erpm_gain, CAR.servo_frame_rate) == (10.0, 4614.0, 50.0)
    assert KNEE == pytest.approx(A_MAX / K_ACC) == pytest.approx(B_MAX / K_BRAKE)
    assert CAR.max_speed >= 4.0


def empty_sim(start: Pose = Pose(0.0, 0.0, 0.0), car: CarParams = CAR, world: World | None = None) -> Simulator:
    return Simulator(world if world is not None else World(np.zeros((0, 4))), car, LIDAR, start)


def run_until(sim: Simulator, done, max_steps: int = MAX_STEPS) -> int:
    """Step until done(sim); returns the number of steps taken."""
    for n in range(1, max_steps + 1):
        sim.step(DT)
        if done(sim):
            return n
    raise AssertionError(f"not done after {max_steps} steps")


def cruise(sim: Simulator, v: float, extra_s: float = 0.1) -> None:
    sim.set_command(v, 0.0)
    run_until(sim, lambda s: s.truth.speed == v)
    for _ in range(round(extra_s / DT)):
        sim.step(DT)
    assert sim.truth.speed == v


# ------------------------------------------------------------ command delay


def test_no_effect_before_the_delay_full_effect_after():
    sim = empty_sim()
    sim.set_command(2.0, 0.2)
    delay_steps = round(DELAY / DT)
    for _ in range(delay_steps):
        sim.step(DT)
        assert sim.truth.speed == 0.0 and sim.truth.steering == 0.0
        assert sim.truth.pose == Pose(0.0, 0.0, 0.0)
    assert sim.time == pytest.approx(DELAY)
    assert sim.actuators.last_command == (2.0, 0.2)  # received, not yet in effect
    sim.step(DT)  # the first step starting at the delay
    assert sim.truth.speed == pytest.approx(A_MAX * DT)
    assert sim.truth.steering == pytest.approx(RATE * DT)
    assert sim.actuators.target == (2.0, 0.2)
    run_until(sim, lambda s: s.truth.speed == 2.0 and s.truth.steering == 0.2)


def test_delay_counts_from_the_time_the_command_arrives():
    act = Actuators(CAR)
    act.command(0.003, 1.0, 0.0)  # effective at 0.023
    for now in (0.0, 0.005, 0.01, 0.015, 0.02):
        act.step(now, DT)
        assert act.speed == 0.0
    act.step(0.025, DT)
    assert act.speed == pytest.approx(A_MAX * DT)


def test_commands_take_effect_in_order_each_after_its_delay():
    act = Actuators(CAR)
    act.command(0.0, 1.0, 0.1)
    act.command(0.01, -0.5, -0.1)
    act.step(0.015, DT)
    assert act.target == (0.0, 0.0)
    act.step(0.02, DT)
    assert act.target == (1.0, 0.1)
    act.step(0.025, DT)
    assert act.target == (1.0, 0.1)
    act.step(0.03, DT)
    assert act.target == (-0.5, -0.1)
    assert act.last_command == (-0.5, -0.1)


def test_commands_are_clamped_to_the_limits():
    sim = empty_sim()
    sim.set_command(100.0, -5.0)
    assert sim.actuators.last_command == (CAR.max_speed, -CAR.max_steering_angle)
    with pytest.raises(ValueError):
        sim.set_command(math.nan, 0.0)
    with pytest.raises(ValueError):
        sim.set_command(1.0, math.inf)


# -------------------------------------------------------------- acceleration


def settle_time(error: float, limit: float, gain: float) -> float:
    """Seconds for the speed loop to close `error`: the ramp at `limit` to the knee, then the decay
    to one ERPM."""
    ramp = max(0.0, abs(error) - KNEE) / limit
    return ramp + math.log(min(abs(error), KNEE) / RESOLUTION) / gain


def assert_loop_profile(speeds: list[float], start: float, target: float, limit: float, gain: float) -> None:
    """Each step changes the speed by the limit's limit * DT while the error is above the knee, then
    shrinks the error by exp(-gain DT) (a step that crosses the knee is in between), and the last
    step lands on the target."""
    errors = np.abs(target - np.array([start, *speeds]))
    assert errors[-1] == 0.0 and np.all(np.diff(errors) < 0)
    ramping = errors[1:-1] > KNEE
    steps = -np.diff(errors)[:-1]
    np.testing.assert_allclose(steps[ramping][:-1], limit * DT, rtol=1e-9)
    decaying = (errors[:-2] <= KNEE) & (errors[1:-1] > 0)
    np.testing.assert_allclose(errors[1:-1][decaying] / errors[:-2][decaying], math.exp(-gain * DT), rtol=1e-9)
    assert errors[-2] * math.exp(-gain * DT) <= RESOLUTION


@pytest.mark.parametrize("v", [1.0, 2.0, 4.0])
def test_acceleration_from_rest(v):
    sim = empty_sim()
    sim.set_command(v, 0.0)
    speeds = []
    steps = run_until(sim, lambda s: speeds.append(s.truth.speed) or s.truth.speed == v)
    delay_steps = round(DELAY / DT)
    assert speeds[:delay_steps] == [0.0] * delay_steps
    assert abs(steps * DT - DELAY - settle_time(v, A_MAX, K_ACC)) <= DT
    assert_loop_profile(speeds[delay_steps:], 0.0, v, A_MAX, K_ACC)
    # the distance is the profile's integral: the ramp's v_knee^2 / (2a), then the decay's
    # v t - error (1 - e^(-k t)) / k; the last step snaps the last ERPM
    ramp_s = (v - KNEE) / A_MAX
    decay_s = steps * DT - DELAY - ramp_s
    expected = (v - KNEE) ** 2 / (2 * A_MAX) + v * decay_s - KNEE * (1 - math.exp(-K_ACC * decay_s)) / K_ACC
    assert sim.truth.distance == pytest.approx(expected, abs=RESOLUTION * DT + 1e-12)
    # straight along x
    assert sim.truth.pose.y == 0.0 and sim.truth.pose.x == pytest.approx(sim.truth.distance)


def test_a_step_that_crosses_the_knee_is_integrated_exactly():
    act = Actuators(CAR.model_copy(update={"command_delay": 0.0}))
    v0 = act.speed = 1.0 - KNEE - 0.01  # 1 cm/s above the knee: the ramp ends inside the step
    act.command(0.0, 1.0, 0.0)
    distance, _, v1 = act.step(0.0, DT)
    ramp = 0.01 / A_MAX
    rest = DT - ramp
    decay = math.exp(-K_ACC * rest)
    assert v1 == pytest.approx(1.0 - KNEE * decay, rel=1e-12)
    assert distance == pytest.approx((v0 + 1.0 - KNEE) / 2 * ramp + 1.0 * rest - KNEE * (1 - decay) / K_ACC,
                                     rel=1e-12)


def test_the_loop_settles_within_one_erpm_and_holds():
    act = Actuators(CAR.model_copy(update={"command_delay": 0.0}))
    act.speed = 1.0 - 0.5 * RESOLUTION
    act.command(0.0, 1.0, 0.0)
    distance, _, v1 = act.step(0.0, DT)
    assert v1 == 1.0 and distance == 1.0 * DT
    assert act.step(DT, DT)[2] == 1.0


# ------------------------------------------------------------------ steering


@pytest.mark.parametrize("target", [0.3, -0.2, 0.34])
def test_steering_rate_limit(target):
    sim = empty_sim()
    sim.set_command(0.0, target)
    angles = []
    steps = run_until(sim, lambda s: angles.append(s.truth.steering) or s.truth.steering == target)
    changes = np.abs(np.diff([0.0, *angles]))
    assert changes.max() <= RATE * DT + 1e-12
    assert abs((steps * DT - DELAY) - abs(target) / RATE) <= DT
    for _ in range(10):
        sim.step(DT)
        assert sim.truth.steering == target


def test_steering_reverses_at_the_rate_limit_from_the_servos_next_frame():
    sim = empty_sim()
    sim.set_command(0.0, 0.3)
    run_until(sim, lambda s: s.truth.steering == 0.3)
    sim.step(DT)  # off the frame boundary: the servo must wait for the next frame
    sim.set_command(0.0, -0.3)
    start = sim.time
    effective = start + DELAY
    frame = math.ceil(effective / FRAME - 1e-9) * FRAME  # the first frame at or after the command takes effect
    assert frame > effective
    angles = []
    steps = run_until(sim, lambda s: angles.append((s.time, s.truth.steering)) or s.truth.steering == -0.3)
    assert all(a == 0.3 for t, a in angles if t <= frame + 1e-9)  # held until that frame
    assert abs(start + steps * DT - frame - 0.6 / RATE) <= DT


def test_the_servo_takes_the_command_in_effect_at_each_frame_only():
    act = Actuators(CAR.model_copy(update={"command_delay": 0.0, "max_steering_rate": 1e9}))
    steps_per_frame = round(FRAME / DT)
    seen = []
    for n in range(3 * steps_per_frame):
        act.command(n * DT, 0.0, 0.01 * n)  # a new steering every physics step
        seen.append(act.step(n * DT, DT)[1])
    # the wheels take the steering of the step each frame starts on, and hold it through the frame
    assert seen == [0.01 * (n - n % steps_per_frame) for n in range(3 * steps_per_frame)]


def test_steering_beyond_the_limit_stops_at_max_steering_angle():
    sim = empty_sim()
    sim.set_command(0.0, 1.0)
    run_until(sim, lambda s: s.truth.steering == CAR.max_steering_angle)
    sim.step(DT)
    assert sim.truth.steering == CAR.max_steering_angle


# ---------------------------------------------------------- braking distance


def integrated_braking(car: CarParams, v: float, dt: float = 1e-5) -> tuple[float, float]:
    """(distance, time) to rest by integrating dv/dt = -min(a_brake, k v) with a fine Euler step:
    the speed loop's braking, without its closed form."""
    distance = time = 0.0
    while v > car.speed_resolution:
        v_next = v - min(car.max_deceleration, car.braking_gain * v) * dt
        distance, time, v = distance + (v + v_next) / 2 * dt, time + dt, v_next
    return distance, time


@pytest.mark.parametrize("car", [CAR, load_car("f1tenth").car], ids=["mit_racecar", "f1tenth"])
@pytest.mark.parametrize("v", [0.2, 1.0, 2.0, 4.0])
def test_braking_distance_and_time_are_the_speed_loops(car, v):
    distance, time = integrated_braking(car, v)
    assert car.braking_distance(v, delay=0.0) == pytest.approx(distance, abs=1e-4)
    assert car.braking_time(v) == pytest.approx(time, abs=1e-4)
    assert car.braking_distance(-v, delay=0.0) == car.braking_distance(v, delay=0.0)
    assert car.braking_distance(v, delay=0.1) == pytest.approx(0.1 * v + distance, abs=1e-4)
    assert car.braking_distance(v) == pytest.approx(car.command_delay * v + distance, abs=1e-4)


def test_braking_distance_of_a_car_at_rest_is_zero():
    assert CAR.braking_distance(0.0) == 0.0 and CAR.braking_time(0.0) == 0.0


STOPPING: dict[float, float] = {}


@pytest.mark.parametrize("v", [1.0, 2.0, 4.0])
def test_braking_distance_in_the_sim(v):
    sim = empty_sim()
    cruise(sim, v)
    stop_at, start_distance = sim.time, sim.truth.distance
    sim.set_command(0.0, 0.0)
    steps = run_until(sim, lambda s: s.truth.speed == 0.0)
    measured = sim.truth.distance - start_distance
    expected = CAR.braking_distance(v)
    STOPPING[v] = measured
    print(f"\nstopping distance from {v:g} m/s: measured {measured:.4f} m, "
          f"v*delay + braking = {expected:.4f} m, stopped {sim.time - stop_at:.3f} s after the command")
    assert abs(measured - expected) <= v * DT
    assert abs(steps * DT - (DELAY + CAR.braking_time(v))) <= DT
    # it stays stopped, where it stopped
    x = sim.truth.pose.x
    for _ in range(20):
        sim.step(DT)
    assert sim.truth.speed == 0.0 and sim.truth.pose.x == x


def test_braking_distances_grow_with_speed_squared():
    measured = {}
    for v in (1.0, 2.0, 4.0):
        sim = empty_sim()
        cruise(sim, v, extra_s=0.0)
        d0 = sim.truth.distance
        sim.set_command(0.0, 0.0)
        run_until(sim, lambda s: s.truth.speed == 0.0)
        measured[v] = sim.truth.distance - d0
    print("\nstopping distances (m): " + ", ".join(f"{v:g} m/s: {d:.4f}" for v, d in measured.items()))
    assert measured[1.0] < measured[2.0] < measured[4.0]
    # subtracting the delay part leaves the ramp's v^2 / (2 a) above the knee and the same decay below it,
    # so two speeds' distances differ by (v^2 - w^2) / (2 a)
    brake = {v: d - v * DELAY for v, d in measured.items()}
    assert brake[2.0] - brake[1.0] == pytest.approx(3.0 / (2 * B_MAX), rel=0.05)
    assert brake[4.0] - brake[2.0] == pytest.approx(12.0 / (2 * B_MAX), rel=0.05)


# ----------------------------------------------------------------- reversing


def test_reversing_brakes_through_zero_at_max_deceleration():
    sim = empty_sim(Pose(0.0, 0.0, 0.0))
    cruise(sim, 1.0)
    sim.set_command(-1.0, 0.0)
    speeds, xs = [], []
    steps = run_until(sim, lambda s: (speeds.append(s.truth.speed), xs.append(s.truth.pose.x))
                      and s.truth.speed == -1.0)
    delay_steps = round(DELAY / DT)
    assert speeds[:delay_steps] == [1.0] * delay_steps
    # down through zero at the braking limit (each step that starts moving forward is a braking step),
    # then speeding up backwards: at the acceleration limit (the same figure here) to the knee, then the decay
    drops = -np.diff([1.0, *speeds])[delay_steps:]
    forward = np.array([1.0, *speeds])[delay_steps:-1] > 0
    np.testing.assert_allclose(drops[forward], B_MAX * DT, rtol=1e-9)
    backward = speeds[delay_steps:][int(forward.sum()):]
    assert_loop_profile(backward[1:], backward[0], -1.0, A_MAX, K_ACC)
    assert abs(steps * DT - DELAY - 1.0 / B_MAX - settle_time(1.0, A_MAX, K_ACC)) <= 2 * DT
    # it passes through zero and then moves backwards
    assert min(speeds) == -1.0 and any(abs(s) < B_MAX * DT for s in speeds)
    turn = int(np.argmax(xs))
    assert xs[-1] < xs[turn]
    assert sim.truth.pose.yaw == 0.0  # reversing, not turning round


def test_reverse_ramp_uses_deceleration_to_zero_then_acceleration():
    car = CAR.model_copy(update={"max_acceleration": 1.0, "max_deceleration": 3.5})
    sim = empty_sim(car=car)
    cruise(sim, 1.0)
    sim.set_command(-1.0, 0.0)
    to_zero = run_until(sim, lambda s: s.truth.speed <= 0.0)
    assert abs(to_zero * DT - DELAY - 1.0 / 3.5) <= DT
    # the step that crosses zero is a braking step, limited by max_deceleration as a whole
    crossing = sim.truth.speed
    assert -3.5 * DT - 1e-12 <= crossing <= 0.0
    # from then on the car speeds up backwards at max_acceleration to the knee, then the loop's decay
    speeds = []
    to_reverse = run_until(sim, lambda s: speeds.append(s.truth.speed) or s.truth.speed == -1.0)
    assert_loop_profile(speeds, crossing, -1.0, 1.0, car.accelerating_gain)
    assert abs(to_reverse * DT - settle_time(-1.0 - crossing, 1.0, car.accelerating_gain)) <= DT


# ---------------------------------------------------------------- advance_arc


def test_advance_arc_straight_and_curved():
    p = Pose(1.0, 2.0, 0.5)
    q = advance_arc(p, 3.0, 0.0)
    assert (q.x, q.y, q.yaw) == pytest.approx((1.0 + 3 * math.cos(0.5), 2.0 + 3 * math.sin(0.5), 0.5))
    # a quarter circle of radius 2 to the left from heading +x
    q = advance_arc(Pose(0.0, 0.0, 0.0), math.pi, 0.5)
    assert (q.x, q.y, q.yaw) == pytest.approx((2.0, 2.0, math.pi / 2))
    # to the right
    q = advance_arc(Pose(0.0, 0.0, 0.0), math.pi, -0.5)
    assert (q.x, q.y, q.yaw) == pytest.approx((2.0, -2.0, -math.pi / 2))
    # a full circle comes back; yaw stays wrapped
    q = advance_arc(Pose(0.0, 0.0, 3.0), 2 * math.pi, 1.0)
    assert (q.x, q.y) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert -math.pi < q.yaw <= math.pi and q.yaw == pytest.approx(3.0)


def test_advance_arc_composes_and_reverses():
    p, k = Pose(0.3, -0.7, 2.0), 1.7
    a = advance_arc(advance_arc(p, 0.4, k), 0.9, k)
    b = advance_arc(p, 1.3, k)
    assert (a.x, a.y, a.yaw) == pytest.approx((b.x, b.y, b.yaw), abs=1e-12)
    back = advance_arc(advance_arc(p, 0.8, k), -0.8, k)
    assert (back.x, back.y, back.yaw) == pytest.approx((p.x, p.y, p.yaw), abs=1e-12)


def test_sim_turns_on_the_bicycle_arc():
    car = CAR.model_copy(update={"command_delay": 0.0, "max_steering_rate": 1e9, "max_acceleration": 1e9})
    sim = empty_sim(car=car)
    sim.set_command(1.0, 0.3)
    for _ in range(200):
        sim.step(DT)
    radius = car.wheelbase / math.tan(0.3)
    yaw = sim.truth.distance / radius  # the speed loop's first instants short of 1 m
    assert sim.truth.pose.yaw == pytest.approx(yaw, rel=1e-9)
    assert sim.truth.pose.x == pytest.approx(radius * math.sin(yaw), rel=1e-9)
    assert sim.truth.pose.y == pytest.approx(radius * (1 - math.cos(yaw)), rel=1e-9)
    assert sim.time == 1.0  # 200 steps of 5 ms, kept exact


# --------------------------------------------------------------------- reset


def box(w: float, h: float) -> np.ndarray:
    return np.array([[0, 0, w, 0], [w, 0, w, h], [w, h, 0, h], [0, h, 0, 0]], dtype=float)


def test_reset_places_the_car_at_rest_and_clears_a_collision():
    sim = empty_sim(Pose(1.0, 1.5, 0.0), world=World(box(4.0, 3.0)))
    sim.set_command(2.0, 0.0)
    run_until(sim, lambda s: s.truth.collided)
    assert sim.truth.collision_point is not None
    sim.set_command(2.0, 0.1)  # still pending at the reset
    sim.reset(Pose(2.0, 1.0, math.pi / 2))
    t = sim.truth
    assert t.pose == Pose(2.0, 1.0, math.pi / 2)
    assert (t.speed, t.steering, t.collided, t.collision_point, t.distance) == (0.0, 0.0, False, None, 0.0)
    assert sim.actuators.last_command == (0.0, 0.0)
    for _ in range(20):  # the pending command was dropped with the reset
        sim.step(DT)
    assert sim.truth.speed == 0.0 and sim.truth.pose == Pose(2.0, 1.0, math.pi / 2)
    sim.set_command(0.5, 0.0)  # and a new one drives it
    run_until(sim, lambda s: s.truth.speed == 0.5)
    assert sim.truth.pose.y > 1.0


@pytest.mark.parametrize("pose", [Pose(3.8, 1.5, 0.0), Pose(2.0, 0.05, 0.0), Pose(1.0, 1.5, math.nan)])
def test_reset_refuses_an_overlapping_pose(pose):
    sim = empty_sim(Pose(1.0, 1.5, 0.0), world=World(box(4.0, 3.0)))
    before = sim.truth
    with pytest.raises(ValueError):
        sim.reset(pose)
    assert sim.truth is before and sim.truth.pose == Pose(1.0, 1.5, 0.0)


def test_reset_refuses_a_pose_on_an_obstacle():
    world = World(box(4.0, 3.0), [(2.0, 1.5, 0.2)])
    sim = empty_sim(Pose(0.5, 0.5, 0.0), world=world)
    with pytest.raises(ValueError, match="overlaps"):
        sim.reset(Pose(1.8, 1.5, 0.0))


def test_start_pose_is_checked():
    with pytest.raises(ValueError):
        empty_sim(Pose(3.8, 1.5, 0.0), world=World(box(4.0, 3.0)))


# ----------------------------------------------------------------- collision


def test_collision_every_step_no_tunnelling_at_4_m_s():
    wall_x = 6.0
    world = World(np.array([[wall_x, -1.0, wall_x, 1.0]]))  # a thin wall across the path
    sim = empty_sim(world=world)
    sim.set_command(4.0, 0.0)
    fronts = []
    run_until(sim, lambda s: fronts.append(s.truth.pose.x + FRONT) or s.truth.collided)
    t = sim.truth
    assert max(fronts) <= wall_x
    assert t.speed == 0.0
    assert wall_x - t.pose.x - FRONT < 4.0 * DT + 1e-9, "stopped within one step's travel of the wall"
    assert t.collision_point == pytest.approx((wall_x, 0.0), abs=CAR.width / 2 + 1e-9)
    assert t.collision_point[0] == pytest.approx(wall_x)
    pose, time = t.pose, sim.time
    for _ in range(10):  # a crashed car stays where it hit
        sim.set_command(4.0, 0.0)
        sim.step(DT)
    assert sim.truth.pose == pose and sim.truth.collided and sim.time > time


def test_collision_with_a_one_cell_grid_wall_at_4_m_s():
    res = 0.05
    occupied = np.zeros((60, 240), dtype=bool)
    occupied[:, 200] = True  # one cell thick at x in [10.0, 10.05)
    grid = GridMap(occupied, res, Pose(0.0, -1.5, 0.0))
    sim = empty_sim(Pose(2.0, 0.0, 0.0), world=World(grid))
    sim.set_command(4.0, 0.0)
    fronts = []
    run_until(sim, lambda s: fronts.append(s.truth.pose.x + FRONT) or s.truth.collided)
    assert max(fronts) < 10.0
    assert 10.0 - (sim.truth.pose.x + FRONT) < 4.0 * DT + res
    assert 10.0 <= sim.truth.collision_point[0] < 10.05


def test_collision_with_a_small_obstacle():
    world = World(np.zeros((0, 4)), [(3.0, 0.0, 0.02)])
    sim = empty_sim(world=world)
    sim.set_command(4.0, 0.0)
    run_until(sim, lambda s: s.truth.collided)
    assert 3.0 - 0.02 - (sim.truth.pose.x + FRONT) < 4.0 * DT + 1e-9
    assert sim.truth.pose.x + FRONT <= 3.0 - 0.02


def test_min_clearance_is_tracked_and_taken():
    world = World(np.zeros((0, 4)), [(3.0, 0.5, 0.1)])
    sim = empty_sim(world=world)
    assert sim.take_min_clearance() is None
    sim.set_command(1.0, 0.0)
    for _ in range(100):
        sim.step(DT)
    first = sim.take_min_clearance()
    assert first is not None and sim.take_min_clearance() is None
    sim.step(DT)
    x = sim.truth.pose.x
    expected = math.hypot(max(0.0, 3.0 - (x + FRONT)), 0.5 - CAR.width / 2) - 0.1
    assert sim.take_min_clearance() == pytest.approx(expected, abs=1e-9)


def test_every_stop_is_kept_in_order_beside_the_last():
    """The sim's own log of its stops (SimStatus.recent_rests): a fault's stop is still there after
    the car has moved and stopped again, where came_to_rest holds only the last."""
    sim = empty_sim()
    stops = []
    for _ in range(3):
        cruise(sim, 1.0)
        sim.set_command(0.0, 0.0)
        run_until(sim, lambda s: s.truth.speed == 0.0)
        stops.append((sim.time, sim.truth.distance))
    assert list(sim.truth.rests) == [pytest.approx(stop) for stop in stops]
    assert sim.truth.came_to_rest == pytest.approx(stops[-1])
    assert stops[0][0] < stops[1][0] < stops[2][0]
