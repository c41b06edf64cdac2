"""The follower's unit tests, no bus needed: `python -m pytest test_follower.py`."""
from __future__ import annotations

import json

import follower  # this directory's follower.py and wire.py
import pytest
import wire


def wall(distance: float, angle: float = 0.0) -> dict:
    """A side wall as the robust fit gives it (a LineFeature)."""
    return {"normal": [0.0, 1.0], "distance": distance, "angle": angle, "inliers": 50, "along_min": -1.0,
            "along_max": 3.0, "rms_residual": 0.01, "opening": None}


def params(**changes) -> dict:
    return {**follower.PARAMS, **changes}


def test_at_the_desired_distance_and_parallel_it_drives_straight_at_the_set_speed():
    speed, steering = follower.drive({"stamp": 1.0, "right_robust": wall(1.0)}, params(velocity=2.0))
    assert speed == 2.0 and steering == pytest.approx(0.0)


@pytest.mark.parametrize("side", [-1, 1])
def test_too_far_from_the_wall_it_steers_toward_it_and_too_close_away(side):
    name = "left_robust" if side > 0 else "right_robust"
    _, far = follower.drive({"stamp": 1.0, name: wall(1.3)}, params(side=side))
    _, close = follower.drive({"stamp": 1.0, name: wall(0.7)}, params(side=side))
    assert far * side > 0 and close * side < 0  # left positive: toward the left wall is > 0


def test_heading_into_the_wall_turns_it_parallel():
    # The right wall's line rises ahead (angle > 0): the car points at it; steer left.
    _, steering = follower.drive({"stamp": 1.0, "right_robust": wall(1.0, angle=0.2)}, params())
    assert steering > 0


def test_the_steering_is_held_to_the_car_s_limit():
    _, steering = follower.drive({"stamp": 1.0, "right_robust": wall(5.0)}, params())
    assert steering == -follower.MAX_STEERING


def ahead(distance: float, length: float) -> dict:
    """What is `distance` straight ahead: the lane's free length and the front fit, `length` long."""
    return {"free_ahead": distance, "front": {"normal": [1.0, 0.0], "distance": distance, "angle": 1.5708,
                                              "inliers": 100, "along_min": -length / 2, "along_max": length / 2,
                                              "rms_residual": 0.01}}


def test_a_wall_close_ahead_turns_it_away_from_the_followed_wall():
    _, right = follower.drive({"stamp": 1.0, "right_robust": wall(1.0), **ahead(1.5, 4.0)}, params(side=-1))
    _, left = follower.drive({"stamp": 1.0, "left_robust": wall(1.0), **ahead(1.5, 4.0)}, params(side=1))
    assert right == follower.MAX_STEERING and left == -follower.MAX_STEERING
    _, far_ahead = follower.drive({"stamp": 1.0, "right_robust": wall(1.0), **ahead(8.0, 4.0)}, params())
    assert far_ahead == pytest.approx(0.0)


def test_a_cone_ahead_is_no_corner_it_holds_its_line():
    _, steering = follower.drive({"stamp": 1.0, "right_robust": wall(1.0), **ahead(1.0, 0.1)}, params())
    assert steering == pytest.approx(0.0)


def test_no_wall_in_sight_holds_the_wheel_straight():
    assert follower.drive({"stamp": 1.0, "left_robust": None, "right_robust": None}, params()) == (1.0, 0.0)


def test_each_estimate_is_answered_with_its_stamp_and_counted():
    loop = wire.Loop(follower.drive, follower.PARAMS, follower.check)
    command = loop.on_estimate(json.dumps({"stamp": 2.5, "right_robust": wall(1.0)}).encode())
    assert command == {"stamp": 2.5, "speed": 1.0, "steering_angle": pytest.approx(0.0), "source": "nav_0"}
    assert loop.on_estimate(b"not json") is None
    loop.dropped(2)
    ack = loop.loop_ack()
    assert ack["service"] == "wall_follower" and ack["sent"] == {"drive/nav_0": 1}
    assert ack["consumed"] == {"perception/wall": 4}  # handled, refused and dropped: all consumed


def test_parameters_change_all_or_nothing():
    loop = wire.Loop(follower.drive, follower.PARAMS, follower.check)
    reply = loop.on_params(json.dumps({"side": 1, "velocity": 2.0, "desired_distance": 0.7}).encode())
    assert reply["ok"] and loop.params["side"] == 1 and loop.params["desired_distance"] == 0.7
    refused = loop.on_params(json.dumps({"velocity": 9.0, "side": -1}).encode())
    assert not refused["ok"] and "velocity" in refused["message"] and loop.params["side"] == 1
    assert not loop.on_params(b'{"gain": 3}')["ok"]
    assert loop.on_params(b"")["params"] == loop.params
