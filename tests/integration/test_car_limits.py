"""Nothing between a follower and the wheels may outrun the car: the mux holds every command it
forwards to car.yaml's limits, whoever sent it. Here a follower of someone else's (this test, on
drive/nav_0 in the wall follower's place) asks for 99 m/s, as `param set velocity=99` once made
ours do; judged on the sim's ground truth."""
from __future__ import annotations

from racecar.stack.launch import SERVICES
from runtime.params import CarParams, load

TIMEOUT_S = 30.0
CAR = load(CarParams)
EPS = 1e-9


def test_a_rogue_follower_asking_99_m_s_gets_the_car_limit(stack_factory):
    services = tuple(s for s in SERVICES if s != "wall_follower")
    with stack_factory(services=services) as (_stack, mon):
        # Until the car is at the car's top speed, or safety steps in for the wall ahead.
        mon.drive_until("nav_0", 99.0, 0.0, lambda: any(s.speed > CAR.max_speed - 0.05 for s in mon.states)
                        or any(m.active == "safety" for m in mon.mux), TIMEOUT_S, "the car at full speed")
        states, statuses = list(mon.states), list(mon.mux)
    forwarded = [m for m in statuses if m.active == "nav_0"]
    assert forwarded, "the mux never forwarded navigation"
    assert all(m.output.speed == CAR.max_speed and m.clamped for m in forwarded), \
        {(m.output.speed, m.clamped) for m in forwarded}
    assert statuses[-1].clamped_total >= len(forwarded) > 0
    assert max(s.speed for s in states) <= CAR.max_speed + EPS
    assert not any(s.collided for s in states)
