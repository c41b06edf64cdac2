"""Unit tests of the car's actuation with the packaged car (services/sim/vehicle.py
`Actuators`, `advance_arc`; services/sim/simulator.py): command delay,
acceleration and braking limits, steering rate, braking distance, reversing,
reset and per-step collision.

Run with -s to see the measured stopping distances."""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.params import CarParams, LidarParams, SimParams, load
from services.sim.geometry import Pose
from services.sim.grid import GridMap
from services.sim.simulator import Simulator
from services.sim.vehicle import Actuators, advance_arc
from services.sim.world import World

# The physics below holds one command for seconds, as a mux re-sending it would: the
# watchdog, which would brake after command_timeout, has tests of its own (test_watchdog.py).
HELD_S = 1e9
CAR = load(CarParams).model_copy(update={"command_timeout": HELD_S})
DT = load(SimParams).physics_dt
LIDAR = load(LidarParams).model_copy(update={"noise_std": 0.0})
A_MAX, B_MAX = CAR.max_acceleration, CAR.max_deceleration
RATE, DELAY = CAR.max_steering_rate, CAR.command_delay
FRONT = CAR.rear_axle_to_front
MAX_STEPS = 4000


def test_packaged_car_values():
    # the numbers the rest of this file relies on
    assert (A_MAX, B_MAX, RATE, DELAY, DT) == (3.5, 3.5, 3.2, 0.02, 0.005)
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


@pytest.mark.parametrize("v", [1.0, 2.0, 4.0])
def test_acceleration_from_rest(v):
    sim = empty_sim()
    sim.set_command(v, 0.0)
    speeds = []
    steps = run_until(sim, lambda s: speeds.append(s.truth.speed) or s.truth.speed == v)
    ramp_s = steps * DT - DELAY
    assert abs(ramp_s - v / A_MAX) <= DT
    # distance covered by the end of the step in which v is reached: v^2 / (2a),
    # plus at most the rest of that step at v
    expected = v * v / (2 * A_MAX)
    assert expected - 1e-9 <= sim.truth.distance <= expected + v * DT
    # the speed rises by exactly a*dt a step until it reaches v
    rises = np.diff([0.0, *speeds])
    ramping = rises[round(DELAY / DT):-1]
    np.testing.assert_allclose(ramping, A_MAX * DT, rtol=1e-9)
    assert 0 < rises[-1] <= A_MAX * DT + 1e-12
    # straight along x
    assert sim.truth.pose.y == 0.0 and sim.truth.pose.x == pytest.approx(sim.truth.distance)


def test_partial_ramp_within_a_step_is_integrated_exactly():
    act = Actuators(CAR.model_copy(update={"command_delay": 0.0}))
    act.speed = 0.99
    act.command(0.0, 1.0, 0.0)
    distance, _, v1 = act.step(0.0, DT)
    ramp = 0.01 / A_MAX
    assert v1 == 1.0
    assert distance == pytest.approx((0.99 + 1.0) / 2 * ramp + 1.0 * (DT - ramp), rel=1e-12)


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


def test_steering_reverses_at_the_rate_limit():
    sim = empty_sim()
    sim.set_command(0.0, 0.3)
    run_until(sim, lambda s: s.truth.steering == 0.3)
    sim.set_command(0.0, -0.3)
    start = sim.time
    steps = run_until(sim, lambda s: s.truth.steering == -0.3)
    assert abs(steps * DT - DELAY - 0.6 / RATE) <= DT
    assert sim.time > start


def test_steering_beyond_the_limit_stops_at_max_steering_angle():
    sim = empty_sim()
    sim.set_command(0.0, 1.0)
    run_until(sim, lambda s: s.truth.steering == CAR.max_steering_angle)
    sim.step(DT)
    assert sim.truth.steering == CAR.max_steering_angle


# ---------------------------------------------------------- braking distance


def test_braking_distance_formula():
    assert CAR.braking_distance(0.0) == 0.0
    assert CAR.braking_distance(2.0) == pytest.approx(2.0 * 0.02 + 4.0 / 7.0)
    assert CAR.braking_distance(-2.0) == CAR.braking_distance(2.0)
    assert CAR.braking_distance(2.0, delay=0.0) == pytest.approx(4.0 / 7.0)
    assert CAR.braking_distance(1.0, delay=0.1) == pytest.approx(0.1 + 1.0 / 7.0)
    slow = CAR.model_copy(update={"max_deceleration": 1.0, "command_delay": 0.05})
    assert slow.braking_distance(3.0) == pytest.approx(3.0 * 0.05 + 4.5)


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
          f"v*delay + v^2/(2 a_brake) = {expected:.4f} m, stopped {sim.time - stop_at:.3f} s after the command")
    assert abs(measured - expected) <= v * DT
    assert abs(steps * DT - (DELAY + v / B_MAX)) <= DT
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
    # subtracting the delay part leaves v^2 / (2 a): four times as far for twice the speed
    brake = {v: d - v * DELAY for v, d in measured.items()}
    assert brake[2.0] / brake[1.0] == pytest.approx(4.0, rel=0.05)
    assert brake[4.0] / brake[2.0] == pytest.approx(4.0, rel=0.05)


# ----------------------------------------------------------------- reversing


def test_reversing_decelerates_through_zero_at_max_deceleration():
    sim = empty_sim(Pose(0.0, 0.0, 0.0))
    cruise(sim, 1.0)
    sim.set_command(-1.0, 0.0)
    speeds, xs = [], []
    steps = run_until(sim, lambda s: (speeds.append(s.truth.speed), xs.append(s.truth.pose.x))
                      and s.truth.speed == -1.0)
    delay_steps = round(DELAY / DT)
    assert speeds[:delay_steps] == [1.0] * delay_steps
    drops = -np.diff([1.0, *speeds])[delay_steps:]
    np.testing.assert_allclose(drops[:-1], B_MAX * DT, rtol=1e-9)
    assert 0 < drops[-1] <= B_MAX * DT + 1e-12
    assert abs(steps * DT - DELAY - 2.0 / B_MAX) <= DT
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
    # the step that crosses zero is a reversing step, limited by max_deceleration as a whole
    crossing = sim.truth.speed
    assert -3.5 * DT - 1e-12 <= crossing <= 0.0
    # from then on the car speeds up backwards at max_acceleration
    speeds = []
    to_reverse = run_until(sim, lambda s: speeds.append(s.truth.speed) or s.truth.speed == -1.0)
    drops = -np.diff([crossing, *speeds])
    np.testing.assert_allclose(drops[:-1], 1.0 * DT, rtol=1e-9)
    assert abs(to_reverse * DT - (1.0 + crossing) / 1.0) <= DT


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
    yaw = 1.0 / radius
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
