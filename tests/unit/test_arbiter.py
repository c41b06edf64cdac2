"""Unit tests of services/mux/arbiter.py with a fake clock (plain floats)."""
from __future__ import annotations

import pytest

from runtime.params import CarParams, MuxParams, load
from services.mux.arbiter import STOP, Arbiter, MuxInput, MuxLock, Selection, mux_inputs

PARAMS = load(MuxParams)


@pytest.fixture
def mux() -> Arbiter:
    return Arbiter(mux_inputs(PARAMS))  # no locks: these tests are about priorities and timeouts


def test_packaged_priority_and_timeout():
    assert [i.name for i in PARAMS.by_priority()] == ["teleop", "safety", "nav_0"]
    assert {i.timeout for i in PARAMS.inputs} == {0.2}


def test_nothing_offered_is_stop(mux):
    assert mux.select(0.0) == STOP
    assert STOP == Selection(None, 0.0, 0.0)


def test_single_input_is_forwarded(mux):
    mux.offer("nav_0", 1.5, 0.1, now=1.0)
    assert mux.select(1.05) == Selection("nav_0", 1.5, 0.1)


def test_safety_beats_nav(mux):
    mux.offer("nav_0", 1.5, 0.1, now=1.0)
    mux.offer("safety", 0.0, 0.0, now=1.0)
    assert mux.select(1.0) == Selection("safety", 0.0, 0.0)


def test_teleop_beats_safety_and_nav(mux):
    mux.offer("nav_0", 1.5, 0.1, now=1.0)
    mux.offer("safety", 0.0, 0.0, now=1.0)
    mux.offer("teleop", -0.5, -0.2, now=1.0)
    assert mux.select(1.0) == Selection("teleop", -0.5, -0.2)


def test_priority_not_arrival_order(mux):
    mux.offer("teleop", 0.3, 0.0, now=1.0)
    mux.offer("nav_0", 2.0, 0.0, now=1.1)  # newer but lower priority
    assert mux.select(1.1).source == "teleop"


def test_latest_message_of_a_source_replaces_the_previous(mux):
    mux.offer("nav_0", 1.0, 0.1, now=0.0)
    mux.offer("nav_0", 2.0, -0.1, now=0.1)
    assert mux.select(0.1) == Selection("nav_0", 2.0, -0.1)


@pytest.mark.parametrize("t0", [0.0, 0.5, 1.0])
def test_valid_at_exactly_timeout(mux, t0):
    mux.offer("nav_0", 1.0, 0.0, now=t0)
    now = t0 + 0.2
    assert now - t0 <= 0.2  # these t0 keep the float difference at or under 0.2
    assert mux.select(now).source == "nav_0"


def test_invalid_just_after_timeout(mux):
    mux.offer("nav_0", 1.0, 0.0, now=0.0)
    assert mux.select(0.2 + 1e-6) == STOP
    assert mux.select(0.25) == STOP


def test_lower_priority_wins_after_higher_times_out(mux):
    mux.offer("nav_0", 1.0, 0.05, now=0.0)
    mux.offer("safety", 0.0, 0.0, now=0.0)
    mux.offer("nav_0", 1.0, 0.05, now=0.1)
    mux.offer("nav_0", 1.0, 0.05, now=0.2)
    assert mux.select(0.2).source == "safety"
    mux.offer("nav_0", 1.0, 0.05, now=0.3)
    assert mux.select(0.3) == Selection("nav_0", 1.0, 0.05)


def test_teleop_timeout_falls_back_to_safety_then_nav(mux):
    mux.offer("teleop", 0.5, 0.3, now=0.0)
    mux.offer("safety", 0.0, 0.0, now=0.1)
    mux.offer("nav_0", 1.0, 0.0, now=0.25)
    assert mux.select(0.2).source == "teleop"
    assert mux.select(0.25).source == "safety"
    assert mux.select(0.35).source == "nav_0"
    assert mux.select(0.5) == STOP


def test_higher_priority_regains_control_when_it_speaks_again(mux):
    mux.offer("safety", 0.0, 0.0, now=0.0)
    mux.offer("nav_0", 1.0, 0.0, now=0.5)
    assert mux.select(0.5).source == "nav_0"
    mux.offer("safety", 0.0, 0.0, now=0.6)
    assert mux.select(0.6).source == "safety"


def test_stop_when_all_inputs_timed_out(mux):
    for source in [i.name for i in PARAMS.inputs]:
        mux.offer(source, 1.0, 0.1, now=0.0)
    assert mux.select(1.0) == STOP
    assert mux.select(1.0).source is None and mux.select(1.0).speed == 0.0


@pytest.mark.parametrize("bad", ["nav_1", "mux", "", "TELEOP"])
def test_unknown_source_raises(mux, bad):
    with pytest.raises(ValueError, match="unknown mux input"):
        mux.offer(bad, 1.0, 0.0, now=0.0)
    assert mux.select(0.0) == STOP  # nothing was recorded


def test_ages(mux):
    assert mux.ages(1.0) == {"teleop": None, "safety": None, "nav_0": None}
    mux.offer("nav_0", 1.0, 0.0, now=0.5)
    mux.offer("safety", 0.0, 0.0, now=0.75)
    ages = mux.ages(1.0)
    assert list(ages) == ["teleop", "safety", "nav_0"]
    assert ages["teleop"] is None
    assert ages["safety"] == pytest.approx(0.25)
    assert ages["nav_0"] == pytest.approx(0.5)


def test_custom_priority_and_timeout():
    mux = Arbiter([MuxInput("nav_0", "drive/nav_0", 2, 1.0), MuxInput("teleop", "drive/teleop", 1, 1.0)])
    mux.offer("teleop", 0.1, 0.0, now=0.0)
    mux.offer("nav_0", 2.0, 0.0, now=0.0)
    assert mux.select(0.9).source == "nav_0"
    with pytest.raises(ValueError):
        mux.offer("safety", 0.0, 0.0, now=0.0)


def test_priority_list_is_copied():
    prio = [MuxInput("teleop", "drive/teleop", 2, 0.2), MuxInput("nav_0", "drive/nav_0", 1, 0.2)]
    mux = Arbiter(prio)
    prio.append(MuxInput("safety", "drive/safety", 3, 0.2))
    with pytest.raises(ValueError):
        mux.offer("safety", 0.0, 0.0, now=0.0)


def test_each_input_has_its_own_timeout():
    mux = Arbiter([MuxInput("teleop", "drive/teleop", 2, 0.5), MuxInput("nav_0", "drive/nav_0", 1, 0.2)])
    mux.offer("teleop", 0.3, 0.0, now=0.0)
    mux.offer("nav_0", 1.0, 0.0, now=0.0)
    assert mux.select(0.4).source == "teleop"  # past nav_0's 0.2 s, within teleop's 0.5 s
    assert mux.select(0.55) == STOP


# -------------------------------------------------------------------- locks


@pytest.fixture
def locked() -> Arbiter:
    """The packaged mux: inputs and the safety heartbeat lock."""
    return Arbiter.from_params(PARAMS)


def test_packaged_lock_masks_navigation_below_safety():
    (lock,) = PARAMS.locks
    assert lock.key == "safety/status"
    priorities = {i.name: i.priority for i in PARAMS.inputs}
    assert priorities["nav_0"] < lock.priority <= priorities["safety"] < priorities["teleop"]


def test_navigation_is_masked_until_the_safety_heartbeat_is_heard(locked):
    locked.offer("nav_0", 1.5, 0.1, now=1.0)
    assert locked.select(1.0) == STOP  # safety never heard: navigation locked out
    locked.heard("safety_alive", 1.0)
    assert locked.select(1.0) == Selection("nav_0", 1.5, 0.1)
    assert locked.lock_reason(1.0) is None


def test_a_silent_safety_locks_navigation_out_after_the_lock_timeout(locked):
    timeout = PARAMS.locks[0].timeout
    locked.heard("safety_alive", 1.0)
    locked.offer("nav_0", 1.5, 0.1, now=1.0 + timeout)
    assert locked.select(1.0 + timeout).source == "nav_0"  # exactly the timeout: still running
    assert locked.select(1.0 + timeout + 0.001) == STOP
    reason = locked.lock_reason(1.0 + timeout + 0.001)
    assert "safety/status" in reason and "nav_0 masked" in reason
    locked.heard("safety_alive", 1.2)  # it runs again
    assert locked.select(1.2).source == "nav_0"


def test_teleop_crawls_while_safety_is_out(locked):
    locked.offer("teleop", 2.0, 0.3, now=1.0)
    slow = locked.select(1.0)
    assert (slow.source, slow.speed, slow.steering_angle, slow.limited) == ("teleop", PARAMS.crawl_speed, 0.3, True)
    locked.offer("teleop", -2.0, 0.0, now=1.05)
    assert locked.select(1.05).speed == -PARAMS.crawl_speed  # reversing too
    locked.offer("teleop", 0.2, 0.0, now=1.1)
    assert locked.select(1.1) == Selection("teleop", 0.2, 0.0, None, False)  # already slow: untouched
    locked.heard("safety_alive", 1.1)
    locked.offer("teleop", 2.0, 0.0, now=1.1)
    assert locked.select(1.1) == Selection("teleop", 2.0, 0.0)  # safety back: full speed


def test_a_lock_masks_only_inputs_below_it():
    mux = Arbiter([MuxInput("a", "a", 3, 0.2), MuxInput("b", "b", 2, 0.2), MuxInput("c", "c", 1, 0.2)],
                  [MuxLock("l", "l", 2, 0.1)], crawl_speed=1.0)
    mux.offer("b", 0.5, 0.0, now=0.0)
    mux.offer("c", 0.5, 0.0, now=0.0)
    assert mux.select(0.0).source == "b"  # at the lock's priority: not masked
    mux.offer("b", 0.5, 0.0, now=-1.0)  # b timed out: c would win, but it is masked
    assert mux.select(0.0) == STOP


def test_forget_drops_every_command_and_heartbeat(locked):
    """A restarted sim: what the mux heard on the old timeline is void."""
    locked.heard("safety_alive", 5.0)
    locked.offer("nav_0", 1.5, 0.1, now=5.0)
    assert locked.select(5.0).source == "nav_0"
    locked.forget()
    assert locked.select(5.0) == STOP
    assert locked.ages(5.0) == {"teleop": None, "safety": None, "nav_0": None}
    assert locked.lock_reason(5.0).startswith("safety_alive: nothing heard")


def test_every_forwarded_command_is_held_to_the_car_limits():
    """A follower (or an operator) asking for more than car.yaml allows gets the car's most, and says so."""
    car = load(CarParams)
    mux = Arbiter.from_params(PARAMS, car)
    mux.heard("safety_alive", 1.0)
    mux.offer("nav_0", 99.0, 1.0, now=1.0)
    assert mux.select(1.0) == Selection("nav_0", car.max_speed, car.max_steering_angle, None, False, True)
    mux.offer("nav_0", -89.4, -0.5, now=1.05)
    assert mux.select(1.05) == Selection("nav_0", -car.max_speed, -car.max_steering_angle, None, False, True)
    mux.offer("nav_0", car.max_speed, -car.max_steering_angle, now=1.1)
    assert not mux.select(1.1).clamped  # at the limits exactly: untouched
    assert mux.retuned(PARAMS).car == mux.car  # a run-time retune keeps them


def test_the_crawl_speed_applies_after_the_car_limits(locked):
    locked.car = load(CarParams)  # 4 m/s, 0.34 rad
    locked.offer("teleop", 9.0, 0.0, now=1.0)  # safety silent: teleop crawls, and asked too much besides
    assert locked.select(1.0) == Selection("teleop", PARAMS.crawl_speed, 0.0, None, True, True)
