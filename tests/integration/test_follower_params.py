"""The wall follower's parameters change at run time over Zenoh and take
effect on the next scan, as MIT's wall follower tests change them mid-run."""
from __future__ import annotations

from runtime import keys
from schemas import FollowerParamsUpdate, ParamsReply

TIMEOUT_S = 30.0
BAND_M = 0.05  # the truth must settle this close to the new desired distance
HOLD = 20  # ground-truth samples (0.5 s) in a row inside the band


def settled(mon, side: int, desired: float, after: float) -> bool:
    recent = [s for s in mon.states if s.stamp > after][-HOLD:]
    if len(recent) < HOLD:
        return False
    distances = [s.wall_distance(side) for s in recent]
    return all(d is not None and abs(d - desired) <= BAND_M for d in distances)


def test_side_and_desired_distance_change_mid_run(stack_factory):
    with stack_factory(args={"wall_follower": ["--side", "-1", "--velocity", "1.0"]}) as (stack, mon):
        mon.wait_for(lambda: mon.states and mon.states[-1].x > 3.5, TIMEOUT_S, "the car under way")
        current = mon.query(keys.FOLLOWER_PARAMS, None, ParamsReply)
        assert current.ok and current.params["side"] == -1 and current.params["desired_distance"] == 1.0

        changed_at = mon.latest_state().stamp
        reply = mon.query(keys.FOLLOWER_PARAMS, FollowerParamsUpdate(desired_distance=0.8), ParamsReply)
        assert reply.ok and reply.params["desired_distance"] == 0.8
        mon.wait_for(lambda: settled(mon, -1, 0.8, changed_at), TIMEOUT_S, "0.8 m from the right wall")
        first = mon.latest_state()

        changed_at = first.stamp
        reply = mon.query(keys.FOLLOWER_PARAMS, FollowerParamsUpdate(side=1), ParamsReply)
        assert reply.ok and reply.params["side"] == 1
        mon.wait_for(lambda: settled(mon, +1, 0.8, changed_at), TIMEOUT_S, "0.8 m from the left wall")
        second = mon.latest_state()

        refused = mon.query(keys.FOLLOWER_PARAMS, FollowerParamsUpdate(pursuit={"lookahead_min": -1.0}),
                            ParamsReply)
        assert not refused.ok and "pursuit.lookahead_min" in refused.message
        assert refused.params["side"] == 1  # unchanged
        states = list(mon.states)
    print(f"\nright wall at 0.8 m after {first.stamp:.2f} s (x = {first.x:.1f}); "
          f"left wall at 0.8 m after {second.stamp:.2f} s (x = {second.x:.1f})")
    assert second.x < 12.0, "the changes should settle before the first corner"
    assert not any(s.collided for s in states)
