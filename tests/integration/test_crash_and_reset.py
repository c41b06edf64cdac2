"""A crash is recorded, and sim/reset puts the car back on the track, where
the stack drives it again (the fault matrix's cases never crash, so this one
is forced: teleop outranks the safety controller and drives into the wall)."""
from __future__ import annotations

from runtime import keys
from schemas import Pose2D
from services.sim.courses import u_course

EVENT_TIMEOUT_S = 30.0
START = u_course().starts["right"]


def test_a_crashed_car_is_reset_and_driven_again(stack_factory):
    with stack_factory() as (stack, mon):
        crash = mon.drive_until("teleop", 1.5, -0.34, lambda: next((s for s in mon.states if s.collided), None),
                                EVENT_TIMEOUT_S, "teleop to drive the car into the right wall")
        assert crash.collision_point is not None
        # The crashed car stays where it hit, at rest, until it is reset.
        later = mon.wait_for(lambda: mon.states[-1].stamp > crash.stamp + 0.5 and mon.states[-1], EVENT_TIMEOUT_S,
                             "half a second after the crash")
        assert later.collided and later.speed == 0.0 and (later.x, later.y) == (crash.x, crash.y)
        reply = mon.sim_control(keys.SIM_RESET, Pose2D(x=START.x, y=START.y, yaw=START.yaw))
        assert reply.ok, reply.message
        # teleop went silent; after its 0.2 s timeout the wall follower drives the car on.
        # (The car sat stuck against the wall, so the follower may first finish the multi-point turn it
        # began there, at its 0.5 m/s; then it drives on at speed.)
        moving = mon.wait_for(lambda: next((s for s in mon.states if s.stamp > reply.stamp and not s.collided
                                            and s.distance_driven > 1.0 and s.speed > 0.5), None),
                              EVENT_TIMEOUT_S, "the wall follower to drive the reset car on at speed")
        assert moving.speed > 0.5
        assert mon.mux[-1].active == "nav_0"
        assert not any(s.collided for s in mon.states if s.stamp > reply.stamp)
