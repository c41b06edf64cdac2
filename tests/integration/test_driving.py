"""The whole stack drives the simulated car: real processes over a Zenoh
router, judged on the sim's ground truth."""
from __future__ import annotations

import math
import signal

import pytest

from racecar.evaluation.metrics import summarize
from racecar.stack.launch import SERVICES
from runtime.params import CarParams, MuxParams, WallFollowerParams, load
from services.sim.courses import u_course

COURSE = u_course()
CAR = load(CarParams)
MUX = load(MuxParams)
DESIRED = load(WallFollowerParams).desired_distance
PASS_TIMEOUT_S = 120.0  # wall seconds for one pass at 1 m/s (about 32 sim s)
EVENT_TIMEOUT_S = 30.0


def return_corridor(side: int):
    """Predicate on a state: back in the other corridor, near its closed end
    (a full pass of the U). Walls of u_course: corridors 2.5 wide, divider 2.5..3.5."""
    lower_top, upper_bottom = 2.5, 3.5
    if side < 0:  # started in the lower corridor
        return lambda s: s.y > upper_bottom and s.x < 3.0
    return lambda s: s.y < lower_top and s.x < 3.0


@pytest.mark.parametrize("side,start", [(-1, "right"), (+1, "left")])
def test_follows_the_wall_for_a_full_pass(stack_factory, side, start):
    # In lockstep: a pass is judged on the car, not on the machine's load, and takes a third of the wall time.
    with stack_factory(args={"sim": ["--start", start, "--clock=lockstep"],
                             "wall_follower": ["--side", str(side)]}) as (stack, mon):
        done = return_corridor(side)
        mon.wait_for(lambda: any(done(s) for s in mon.states) or any(s.collided for s in mon.states),
                     PASS_TIMEOUT_S, "a full pass of the U-course")
        states = list(mon.states)
    summary = summarize(states, side, DESIRED)
    print(f"\nside {side:+d}: {summary}")
    assert not summary.collided
    assert summary.distance_m > 25.0
    assert summary.mean_abs_error_m is not None and summary.mean_abs_error_m <= 0.2


def bumper_to_cone(state, cone) -> float:
    fx = state.x + CAR.rear_axle_to_front * math.cos(state.yaw)
    fy = state.y + CAR.rear_axle_to_front * math.sin(state.yaw)
    return math.hypot(cone[0] - fx, cone[1] - fy) - cone[2]


def test_safety_stops_before_a_cone(stack_factory):
    """The seed's Table 2 protocol: the car driven straight at a cone at 1 m/s
    (here by a scripted nav_0 input in place of the wall follower)."""
    cone = (6.0, 1.0, 0.15)
    services = tuple(s for s in SERVICES if s != "wall_follower")
    with stack_factory(args={"sim": ["--obstacle", ",".join(map(str, cone))]}, services=services) as (stack, mon):
        stop = mon.drive_until(
            "nav_0", 1.0, 0.0,
            lambda: next((s for s in mon.states if s.stamp > 1.0 and s.speed == 0.0), None)
            or next((s for s in mon.states if s.collided), None),
            EVENT_TIMEOUT_S, "the car to stop")
        # Held: nav_0 keeps asking for 1 m/s, the car stays stopped for another sim second.
        mon.drive_until("nav_0", 1.0, 0.0, lambda: mon.states[-1].stamp > stop.stamp + 1.0,
                        EVENT_TIMEOUT_S, "one more sim second")
        states, mux = list(mon.states), list(mon.mux)
    assert not any(s.collided for s in states)
    assert max(s.speed for s in states) == pytest.approx(1.0)
    assert all(s.speed == 0.0 for s in states if s.stamp >= stop.stamp)
    assert mux[-1].active == "safety"
    gap = bumper_to_cone(states[-1], cone)
    print(f"\nstopped with the front bumper {gap:.3f} m from the cone surface")
    assert 0.0 < gap < 0.5


def test_wall_follower_with_a_cone_in_the_corridor_never_collides(stack_factory):
    """With the seed's wall follower the cone bends its wall fit and the car
    swerves; whatever it hits next, the safety controller stops it first."""
    cone = (6.0, 1.0, 0.15)
    with stack_factory(args={"sim": ["--obstacle", ",".join(map(str, cone))]}) as (stack, mon):
        mon.wait_for(lambda: any(s.stamp > 1.0 and s.speed == 0.0 for s in mon.states)
                     or any(s.collided for s in mon.states), EVENT_TIMEOUT_S, "the car to stop")
        mon.wait_for(lambda: mon.mux and mon.mux[-1].active == "safety", EVENT_TIMEOUT_S, "safety in control")
        states = list(mon.states)
    assert not any(s.collided for s in states)


def test_teleop_overrides_nav_and_safety_then_nav_resumes(stack_factory):
    cone = (4.0, 1.0, 0.15)
    with stack_factory(args={"sim": ["--obstacle", ",".join(map(str, cone))]}) as (stack, mon):
        mon.wait_for(lambda: mon.mux and mon.mux[-1].active == "safety" and mon.states[-1].speed == 0.0,
                     EVENT_TIMEOUT_S, "the safety controller holding the car")
        start = mon.latest_state().stamp
        # Reverse at 0.5 m/s for one sim second, then fall silent.
        mon.drive_until("teleop", -0.5, 0.0, lambda: mon.states[-1].stamp >= start + 1.0,
                        EVENT_TIMEOUT_S, "one sim second of teleop")
        last_sent = mon.states[-1].stamp  # stamp of the last teleop command sent
        resumed = mon.wait_for(
            lambda: next((m for m in mon.mux if m.stamp > last_sent and m.active == "nav_0"), None),
            EVENT_TIMEOUT_S, "control back to nav_0")
        states, mux = list(mon.states), list(mon.mux)
    takeover = [m for m in mux if m.active == "teleop"]
    assert takeover, "teleop never won the mux"
    first = takeover[0]
    assert first.input_age["safety"] is not None and first.input_age["safety"] <= 0.2, \
        "safety was not valid when teleop took over: the override was not tested"
    assert first.input_age["nav_0"] is not None and first.input_age["nav_0"] <= 0.2
    assert any(s.speed == pytest.approx(-0.5) for s in states), "the car did not obey teleop"
    silent_for = resumed.stamp - last_sent
    print(f"\nnav_0 resumed {silent_for:.3f} sim s after the last teleop command")
    assert 0.2 <= silent_for <= 0.3
    assert resumed.output.speed > 0.0  # nav_0 drives forward again
    assert not any(s.collided for s in states)


def test_killing_the_wall_follower_stops_the_car_and_a_restart_resumes(stack_factory):
    with stack_factory() as (stack, mon):
        mon.wait_for(lambda: mon.states and mon.states[-1].stamp > 2.0 and mon.states[-1].speed >= 0.99,
                     EVENT_TIMEOUT_S, "the car driving")
        killed_at = mon.latest_state().stamp
        stack.kill("wall_follower", signal.SIGKILL)
        stopped = mon.wait_for(lambda: next((s for s in mon.states if s.stamp > killed_at and s.speed == 0.0), None),
                               EVENT_TIMEOUT_S, "the car to stop")
        commanded = next(m for m in mon.mux if m.stamp > killed_at and m.active is None)
        print(f"\nstop commanded {commanded.stamp - killed_at:.3f} sim s and the car at rest "
              f"{stopped.stamp - killed_at:.3f} sim s after the kill")
        # The mux gives up on nav_0 0.2 s after its last message (plus one 10 ms clock tick);
        # then the car needs its command delay and the speed loop's braking time from 1 m/s to come to rest.
        assert commanded.stamp - killed_at <= MUX.input("nav_0").timeout + 0.05
        assert stopped.stamp - commanded.stamp <= CAR.command_delay + CAR.braking_time(1.0) + 0.05
        assert mon.mux[-1].active is None
        stack.restart("wall_follower")
        mon.wait_for(lambda: mon.states[-1].stamp > stopped.stamp and mon.states[-1].speed >= 0.99,
                     EVENT_TIMEOUT_S, "the car driving again after the restart")
        assert not any(s.collided for s in mon.states)
